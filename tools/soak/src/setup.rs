//! The run's private config (own service prefix, own UDP ports) and the competing load.

use std::net::UdpSocket;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use anyhow::{bail, Context};
use efds_config::Config;

/// The built-in defaults, the base config without `--config`.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/default.toml");

/// A free UDP port on loopback (bound and released: a tiny race, as in the tests).
pub fn free_udp_port() -> anyhow::Result<u16> {
    let socket = UdpSocket::bind("127.0.0.1:0").context("cannot find a free UDP port")?;
    Ok(socket.local_addr()?.port())
}

/// The base config with `[pipeline] service_prefix` and `[plc] plc_address` /
/// `host_address` replaced, so that the run shares nothing with another pipeline on the
/// machine; its text and the parsed config. The base must simulate the PLC (plc-sim
/// measures the end-to-end latency) and start by itself (`supervisor.auto_start`).
pub fn private_config(
    base_toml: &str,
    origin: &Path,
    prefix: &str,
    plc_port: u16,
    host_port: u16,
) -> anyhow::Result<(String, Config)> {
    let base = Config::from_toml_str(base_toml, origin).map_err(|err| anyhow::anyhow!("{err}"))?;
    if !base.plc.simulated {
        bail!(
            "config key `plc.simulated` = false in {} is not allowed for a soak: expected true (plc-sim measures the end-to-end latency and judges the stream)",
            origin.display()
        );
    }
    if !base.supervisor.auto_start {
        bail!(
            "config key `supervisor.auto_start` = false in {} is not allowed for a soak: expected true (nobody presses start)",
            origin.display()
        );
    }
    let mut table: toml::Table = base_toml
        .parse()
        .with_context(|| format!("cannot parse {}", origin.display()))?;
    let mut set = |section: &str, key: &str, value: String| {
        let entry = table
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(section) = entry {
            section.insert(key.to_string(), toml::Value::String(value));
        }
    };
    set("pipeline", "service_prefix", prefix.to_string());
    set("plc", "plc_address", format!("127.0.0.1:{plc_port}"));
    set("plc", "host_address", format!("127.0.0.1:{host_port}"));
    let text = toml::to_string(&table).context("cannot write the private config")?;
    let config = Config::from_toml_str(&text, Path::new("<soak config>"))
        .map_err(|err| anyhow::anyhow!("{err}"))?;
    Ok((text, config))
}

/// Busy SCHED_OTHER threads competing with the pipeline while they live.
pub struct CpuLoad {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl CpuLoad {
    /// Start `count` busy threads (unpinned, the soak's own SCHED_OTHER policy).
    pub fn start(count: usize) -> anyhow::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::with_capacity(count);
        for index in 0..count {
            let stop = Arc::clone(&stop);
            let thread = std::thread::Builder::new()
                .name(format!("cpu-load-{index}"))
                .spawn(move || {
                    let mut x = 0x9E37_79B9_7F4A_7C15_u64;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x ^= x << 13;
                            x ^= x >> 7;
                            x ^= x << 17;
                        }
                        std::hint::black_box(x);
                    }
                })
                .context("cannot start a load thread")?;
            threads.push(thread);
        }
        Ok(Self { stop, threads })
    }

    /// Stop and join the threads.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

impl Drop for CpuLoad {
    fn drop(&mut self) {
        self.halt();
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn the_private_config_keeps_the_base_and_replaces_prefix_and_ports() {
        let (text, config) = private_config(
            DEFAULT_CONFIG_TOML,
            Path::new("default.toml"),
            "soak-x",
            4001,
            4002,
        )
        .unwrap();
        assert_eq!(config.pipeline.service_prefix, "soak-x");
        assert_eq!(config.plc.plc_address, "127.0.0.1:4001");
        assert_eq!(config.plc.host_address, "127.0.0.1:4002");
        let mut expected = Config::default();
        expected.pipeline.service_prefix = "soak-x".into();
        expected.plc.plc_address = "127.0.0.1:4001".into();
        expected.plc.host_address = "127.0.0.1:4002".into();
        assert_eq!(config, expected);
        assert!(text.contains("soak-x"));
        // An empty base is the defaults too.
        let (_, empty) = private_config("", Path::new("empty.toml"), "p", 1, 2).unwrap();
        assert_eq!(empty.vehicle, Config::default().vehicle);
    }

    #[test]
    fn a_real_plc_or_a_manual_start_is_refused_by_key() {
        let err = private_config("[plc]\nsimulated = false\n", Path::new("x.toml"), "p", 1, 2)
            .unwrap_err()
            .to_string();
        assert!(err.contains("plc.simulated"), "{err}");
        let err = private_config(
            "[supervisor]\nauto_start = false\n",
            Path::new("x.toml"),
            "p",
            1,
            2,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("supervisor.auto_start"), "{err}");
    }

    #[test]
    fn the_load_threads_start_and_stop() {
        let load = CpuLoad::start(2).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        load.stop();
    }
}
