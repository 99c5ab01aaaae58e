//! Helpers for tests over real EFDS processes: the built binaries, a private config per
//! test (unique service prefix and UDP ports, so tests run in parallel), and running the
//! supervisor.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;

/// The directory with the workspace's binaries, built once per test process with the
/// same profile as the running test (so `cargo test --release` tests release binaries).
pub fn binaries_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let exe = std::env::current_exe().unwrap_or_default();
        // target/<profile>/deps/<test> → target/<profile>
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut command = Command::new(cargo);
        command
            .args(["build", "--workspace", "--bins", "--quiet"])
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        if release {
            command.arg("--release");
        }
        let status = command.status();
        assert!(
            status.as_ref().is_ok_and(|s| s.success()),
            "building the workspace binaries failed: {status:?}"
        );
        profile_dir
    })
}

/// A free UDP port on loopback (bound and released: a tiny race, fine for tests).
pub fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .unwrap_or(0)
}

/// A unique name for this test run.
pub fn unique_name(tag: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    format!(
        "efds-test-{}-{}-{}",
        tag,
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// A test's private directory and config file.
pub struct TestRig {
    /// The directory (removed when dropped).
    pub dir: PathBuf,
    /// The config file.
    pub config: PathBuf,
    /// The service prefix.
    pub prefix: String,
    /// The simulated PLC's port.
    pub plc_port: u16,
    /// plc-udp's status port.
    pub host_port: u16,
}

impl TestRig {
    /// A config with a unique prefix and ports, plus `extra` TOML appended (sections the
    /// test wants to change; it must not repeat `[pipeline]` or `[plc]`).
    pub fn new(tag: &str, extra: &str) -> Self {
        let prefix = unique_name(tag);
        let dir = std::env::temp_dir().join(&prefix);
        std::fs::create_dir_all(&dir).unwrap_or_default();
        let plc_port = free_udp_port();
        let host_port = free_udp_port();
        let config = dir.join("config.toml");
        let text = format!(
            "[pipeline]\nservice_prefix = \"{prefix}\"\n\n[plc]\nplc_address = \"127.0.0.1:{plc_port}\"\nhost_address = \"127.0.0.1:{host_port}\"\n\n{extra}\n"
        );
        std::fs::write(&config, text).unwrap_or_default();
        Self {
            dir,
            config,
            prefix,
            plc_port,
            host_port,
        }
    }

    /// Run the supervisor with this config and extra arguments; returns its output.
    pub fn supervisor(&self, args: &[&str]) -> Output {
        Command::new(binaries_dir().join("supervisor"))
            .arg("--config")
            .arg(&self.config)
            .args(args)
            .output()
            .unwrap_or_else(|err| panic!("cannot run the supervisor: {err}"))
    }

    /// Start the supervisor with this config and extra arguments, output captured.
    pub fn spawn_supervisor(&self, args: &[&str]) -> std::process::Child {
        Command::new(binaries_dir().join("supervisor"))
            .arg("--config")
            .arg(&self.config)
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap_or_else(|err| panic!("cannot run the supervisor: {err}"))
    }

    /// Path of a file in the test's directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

impl Drop for TestRig {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Read a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|err| panic!("cannot read {}: {err}", path.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|err| panic!("{} is not JSON: {err}", path.display()))
}

/// The pid of the child process `name` of process `parent`, waiting up to `timeout` for it.
pub fn child_pid(parent: u32, name: &str, timeout: std::time::Duration) -> Option<u32> {
    let deadline = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < deadline {
        let output = Command::new("pgrep")
            .args(["-P", &parent.to_string(), "-x", name])
            .output()
            .ok()?;
        if let Some(pid) = String::from_utf8_lossy(&output.stdout)
            .lines()
            .next()
            .and_then(|line| line.trim().parse().ok())
        {
            return Some(pid);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    None
}
