//! The conditions of a run and what follows from them: the private config every mode
//! uses (rate, service prefix, UDP ports, placement), free ports, the competing load.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{bail, Context};
use efds_config::{Config, PolicyName, ProcessPlacement};

/// The built-in base config (equal to `Config::default()`, a test of services/config says).
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../config/default.toml");

/// The processes of the 1 ms chain whose placement every mode copies, in chain order.
pub const CHAIN: [&str; 5] = ["vehicle", "mca", "ik", "watchdog", "plc_udp"];

/// What the user asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// Tick rate, Hz.
    pub rate_hz: u32,
    /// Length of each mode's measurement, s.
    pub duration_s: f64,
    /// Keep the config's SCHED_FIFO priorities (false: every process SCHED_OTHER).
    pub fifo: bool,
    /// Keep the config's CPU pinning (false: every process unpinned).
    pub pin: bool,
    /// Busy SCHED_OTHER threads competing during every mode.
    pub cpu_load: usize,
    /// Check every payload (headers, CRC, ranges).
    pub payload_check: bool,
    /// The CPU wake-up latency asked for on `/dev/cpu_dma_latency` for every mode, µs
    /// (negative: none).
    pub cpu_dma_latency_us: i32,
    /// The limit in force while the modes ran, µs, when the request was held (None:
    /// not asked for, refused, or unreadable).
    pub cpu_dma_latency_held_us: Option<i32>,
}

impl Conditions {
    /// The tick period, ns.
    pub fn period_ns(&self) -> u64 {
        1_000_000_000 / u64::from(self.rate_hz.max(1))
    }

    /// The tick period, µs, as the config wants it: the rate must give whole µs within
    /// the config's 250 to 10000 µs (100 to 4000 Hz).
    pub fn tick_period_us(&self) -> anyhow::Result<u32> {
        let rate = self.rate_hz;
        if rate == 0 || 1_000_000 % rate != 0 || !(100..=4000).contains(&rate) {
            bail!(
                "--rate-hz {rate} is not allowed: expected 100 to 4000 Hz with a whole number of µs per tick (e.g. 1000, 2000, 4000)"
            );
        }
        Ok(1_000_000 / rate)
    }

    /// The measurement length.
    pub fn duration(&self) -> anyhow::Result<Duration> {
        let secs = self.duration_s;
        if !(secs.is_finite() && secs > 0.0 && secs <= 86_400.0) {
            bail!("--duration {secs} is not allowed: expected 0 < seconds <= 86400");
        }
        Ok(Duration::from_secs_f64(secs))
    }

    /// A placement of the config with pinning and FIFO switched as asked.
    pub fn placement(&self, base: &ProcessPlacement) -> ProcessPlacement {
        let fifo = self.fifo && base.policy == PolicyName::Fifo;
        ProcessPlacement {
            cpu: if self.pin { base.cpu } else { -1 },
            policy: if fifo {
                PolicyName::Fifo
            } else {
                PolicyName::Other
            },
            priority: if fifo { base.priority } else { 0 },
        }
    }
}

/// A UDP port on loopback that was free a moment ago.
pub fn free_udp_port() -> anyhow::Result<u16> {
    let socket = UdpSocket::bind("127.0.0.1:0").context("cannot find a free UDP port")?;
    Ok(socket.local_addr()?.port())
}

/// The private config of one run: the base TOML with the rate, prefix, ports and
/// placement replaced. Returns the TOML text and the parsed, validated config.
pub fn private_config(
    base_toml: &str,
    conditions: &Conditions,
    prefix: &str,
    plc_port: u16,
    host_port: u16,
) -> anyhow::Result<(String, Config)> {
    let mut table: toml::Table = base_toml.parse().context("cannot parse the base config")?;
    let base = Config::from_toml_str(base_toml, Path::new("<base config>"))
        .map_err(|err| anyhow::anyhow!("{err}"))?;
    let set = |table: &mut toml::Table, section: &str, key: &str, value: toml::Value| {
        let entry = table
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(section) = entry {
            section.insert(key.to_string(), value);
        }
    };
    set(
        &mut table,
        "pipeline",
        "tick_period_us",
        toml::Value::Integer(i64::from(conditions.tick_period_us()?)),
    );
    set(
        &mut table,
        "pipeline",
        "service_prefix",
        toml::Value::String(prefix.to_string()),
    );
    set(
        &mut table,
        "plc",
        "plc_address",
        toml::Value::String(format!("127.0.0.1:{plc_port}")),
    );
    set(
        &mut table,
        "plc",
        "host_address",
        toml::Value::String(format!("127.0.0.1:{host_port}")),
    );
    set(
        &mut table,
        "plc",
        "format",
        toml::Value::String("v1".into()),
    );
    let placements = base.placement.clone();
    let mut placement_table = toml::Table::new();
    for (name, placement) in [
        ("supervisor", &placements.supervisor),
        ("input", &placements.input),
        ("vehicle", &placements.vehicle),
        ("mca", &placements.mca),
        ("ik", &placements.ik),
        ("watchdog", &placements.watchdog),
        ("plc_udp", &placements.plc_udp),
        ("plc_sim", &placements.plc_sim),
    ] {
        let placed = conditions.placement(placement);
        let mut entry = toml::Table::new();
        entry.insert("cpu".into(), toml::Value::Integer(i64::from(placed.cpu)));
        let policy = match placed.policy {
            PolicyName::Fifo => "fifo",
            PolicyName::Other => "other",
        };
        entry.insert("policy".into(), toml::Value::String(policy.into()));
        entry.insert(
            "priority".into(),
            toml::Value::Integer(i64::from(placed.priority)),
        );
        placement_table.insert(name.into(), toml::Value::Table(entry));
    }
    table.insert("placement".into(), toml::Value::Table(placement_table));
    let text = toml::to_string(&table).context("cannot write the private config")?;
    let config = Config::from_toml_str(&text, Path::new("<private config>"))
        .map_err(|err| anyhow::anyhow!("{err}"))?;
    Ok((text, config))
}

/// The placement of a chain process in a config.
pub fn chain_placement(config: &Config, process: &str) -> anyhow::Result<ProcessPlacement> {
    config
        .placement
        .for_process(process)
        .cloned()
        .with_context(|| format!("no [placement.{process}] in the config"))
}

/// Where the pipeline's binaries are: `--bin-dir`, else beside this executable.
pub fn binaries_dir(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(dir) = explicit {
        return Ok(dir.to_path_buf());
    }
    let exe = std::env::current_exe().context("cannot find this executable")?;
    exe.parent()
        .map(Path::to_path_buf)
        .context("this executable has no directory")
}

/// Busy threads (SCHED_OTHER, unpinned) competing with the run until dropped.
pub struct CpuLoad {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl CpuLoad {
    /// Start `count` busy threads. They compute, not sleep: competing is their purpose;
    /// being SCHED_OTHER they never starve a SCHED_FIFO stage.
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
}

impl Drop for CpuLoad {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn conditions(rate_hz: u32) -> Conditions {
        Conditions {
            rate_hz,
            duration_s: 1.0,
            fifo: false,
            pin: false,
            cpu_load: 0,
            payload_check: true,
            cpu_dma_latency_us: -1,
            cpu_dma_latency_held_us: None,
        }
    }

    #[test]
    fn rates_map_to_whole_microsecond_periods() {
        assert_eq!(conditions(1000).tick_period_us().unwrap(), 1000);
        assert_eq!(conditions(4000).tick_period_us().unwrap(), 250);
        assert_eq!(conditions(4000).period_ns(), 250_000);
        let err = conditions(3000).tick_period_us().unwrap_err().to_string();
        assert!(err.contains("--rate-hz 3000"), "{err}");
        assert!(conditions(8000).tick_period_us().is_err());
    }

    #[test]
    fn the_private_config_carries_rate_prefix_ports_and_placement() {
        let (text, config) = private_config(
            DEFAULT_CONFIG_TOML,
            &conditions(2000),
            "bench-x",
            40001,
            40002,
        )
        .unwrap();
        assert_eq!(config.pipeline.tick_period_us, 500);
        assert_eq!(config.pipeline.service_prefix, "bench-x");
        assert_eq!(config.plc.plc_address, "127.0.0.1:40001");
        assert_eq!(config.plc.host_address, "127.0.0.1:40002");
        // --no-pin --no-fifo: every process unpinned, SCHED_OTHER.
        assert_eq!(config.placement.vehicle.cpu, -1);
        assert_eq!(config.placement.watchdog.policy, PolicyName::Other);
        // Everything else as the base: the vehicle model's mass, for one.
        assert_eq!(config.vehicle, Config::default().vehicle);
        assert!(text.contains("tick_period_us = 500"));
        let pinned = Conditions {
            pin: true,
            fifo: true,
            ..conditions(1000)
        };
        let (_, config) = private_config(DEFAULT_CONFIG_TOML, &pinned, "b", 1, 2).unwrap();
        assert_eq!(config.placement, Config::default().placement);
    }
}
