//! Helpers for tests over real EFDS processes: the built binaries, a private config per
//! test (unique service prefix and UDP ports, so tests run in parallel), and running the
//! supervisor.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;

/// The directory with the workspace's binaries, built once per test process with the
/// same profile as the running test (`cargo test --profile ci` tests `ci` binaries,
/// `--release` release ones).
///
/// The build asks for the test targets too (`--bins --tests`): that makes cargo resolve
/// features exactly as the enclosing `cargo test` did (dev-dependencies enable features
/// of shared crates), so every library the test build compiled is reused and only the
/// binaries are linked. A plain `--bins` build would compile a second copy of every crate
/// whose features differ.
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
        let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
            Some("debug") | None => "dev".to_string(),
            Some(name) => name.to_string(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--workspace", "--bins", "--tests", "--quiet"])
            .args(["--profile", &profile])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status();
        assert!(
            status.as_ref().is_ok_and(|s| s.success()),
            "building the workspace binaries (profile {profile}) failed: {status:?}"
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
    /// One rig at a time per test binary: a drive is seven processes at 1 kHz with the
    /// 1 ms chain at SCHED_FIFO on one CPU, and two drives on this 2-core machine starve
    /// each other into stale-input faults that are the test's load, not the code's.
    _one_rig_at_a_time: std::sync::MutexGuard<'static, ()>,
}

impl TestRig {
    /// A config with a unique prefix and ports, plus `extra` TOML appended (sections the
    /// test wants to change; it must not repeat `[pipeline]` or `[plc]`).
    pub fn new(tag: &str, extra: &str) -> Self {
        Self::build(tag, "", "", extra)
    }

    /// [`Self::new`] for a rig whose model services admit the fault-injection tests'
    /// second publisher (`[pipeline] fault_injection_publishers = true`).
    pub fn with_fault_injection(tag: &str, extra: &str) -> Self {
        Self::build(tag, "fault_injection_publishers = true\n", "", extra)
    }

    /// [`Self::new`] for a rig whose PLC the test runs itself (`[plc] simulated = false`:
    /// the supervisor starts no plc-sim), e.g. so that the PLC outlives the supervisor.
    /// `extra` must then say `[supervisor] auto_start = false`.
    pub fn with_external_plc(tag: &str, extra: &str) -> Self {
        Self::build(tag, "", "simulated = false\n", extra)
    }

    fn build(tag: &str, pipeline: &str, plc: &str, extra: &str) -> Self {
        static ONE_RIG: std::sync::Mutex<()> = std::sync::Mutex::new(());
        // A test that failed while holding the rig poisons the lock; the next still runs.
        let one_rig_at_a_time = ONE_RIG.lock().unwrap_or_else(|e| e.into_inner());
        let prefix = unique_name(tag);
        let dir = std::env::temp_dir().join(&prefix);
        std::fs::create_dir_all(&dir).unwrap_or_default();
        let plc_port = free_udp_port();
        let host_port = free_udp_port();
        let config = dir.join("config.toml");
        let text = format!(
            "[pipeline]\nservice_prefix = \"{prefix}\"\n{pipeline}\n[plc]\n{plc}plc_address = \"127.0.0.1:{plc_port}\"\nhost_address = \"127.0.0.1:{host_port}\"\n\n{extra}\n"
        );
        std::fs::write(&config, text).unwrap_or_default();
        Self {
            dir,
            config,
            prefix,
            plc_port,
            host_port,
            _one_rig_at_a_time: one_rig_at_a_time,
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

/// How many times [`TestRig::start_until_active`] starts again after a machine stall.
pub const STALL_RETRIES: u32 = 3;

/// Whether `status` (`efds-operator status`) shows what a machine stall longer than the
/// PLC's communication timeout leaves: the watchdog latched in `plc-fault` while the PLC
/// parks or is parked by itself.
pub fn stalled_out(status: &serde_json::Value) -> bool {
    status["watchdog"]["state"] == "fault"
        && status["watchdog"]["reason"] == "plc-fault"
        && matches!(
            status["plc_link"]["plc_state"].as_str(),
            Some("parking" | "parked")
        )
}

/// Whether a supervisor's final report shows what a machine stall longer than the PLC's
/// communication timeout leaves: plc-sim itself counted the comm timeout and the watchdog's
/// last transition was `plc-fault` (the safe answer to a PLC that parked by itself).
pub fn report_stalled_out(report: &serde_json::Value) -> bool {
    report["plc"]["comm_timeouts"].as_u64().unwrap_or(0) >= 1
        && report["watchdog"]["last_transition_reason"] == "plc-fault"
}

/// Whether a supervisor's final report carries the evidence of a machine stall the run
/// could not ride out: the vehicle's own timer woke more than 50 ms late and the watchdog's
/// last transition was the safe answer to it (`plc-fault`: the PLC parked on its comm
/// timeout; `stale-input`: the chain's samples came too late). Such a run must be safe but
/// cannot be clean.
pub fn report_shows_a_stall(report: &serde_json::Value) -> bool {
    let vehicle = report["processes"]
        .as_array()
        .and_then(|p| p.iter().find(|p| p["name"] == "vehicle").cloned())
        .unwrap_or_default();
    let stalled = vehicle["timer_lateness_max_us"].as_f64().unwrap_or(0.0) > 50_000.0
        && matches!(
            report["watchdog"]["last_transition_reason"].as_str(),
            Some("plc-fault" | "stale-input")
        );
    if stalled {
        eprintln!("note: the machine stalled (vehicle {vehicle}); checking safety only");
    }
    stalled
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

/// Monotonic time, ns: the clock every EFDS process stamps its samples with.
pub use efds_runtime::clock::monotonic_ns;

/// At most two supervisor drives at a time in one test binary: each is seven processes
/// at 1 kHz, and this machine has two cores shared with everything else.
pub fn drive_slot() -> DriveSlot {
    use std::sync::{Condvar, Mutex};
    static SLOTS: (Mutex<u32>, Condvar) = (Mutex::new(0), Condvar::new());
    let (lock, cvar) = &SLOTS;
    let mut busy = lock.lock().unwrap_or_else(|e| e.into_inner());
    while *busy >= 2 {
        busy = cvar.wait(busy).unwrap_or_else(|e| e.into_inner());
    }
    *busy += 1;
    DriveSlot {
        release: || {
            let (lock, cvar) = &SLOTS;
            let mut busy = lock.lock().unwrap_or_else(|e| e.into_inner());
            *busy -= 1;
            cvar.notify_one();
        },
    }
}

/// Held while a drive runs; released when dropped.
pub struct DriveSlot {
    release: fn(),
}

impl Drop for DriveSlot {
    fn drop(&mut self) {
        (self.release)();
    }
}

impl TestRig {
    /// The rig's config as the processes see it.
    pub fn load_config(&self) -> efds_config::Config {
        efds_config::Config::load(&self.config)
            .unwrap_or_else(|err| panic!("the test config is invalid: {err}"))
    }

    /// Run `efds-operator --config <rig> <args>`; returns its output.
    pub fn operator(&self, args: &[&str]) -> Output {
        Command::new(binaries_dir().join("efds-operator"))
            .arg("--config")
            .arg(&self.config)
            .args(args)
            .output()
            .unwrap_or_else(|err| panic!("cannot run efds-operator: {err}"))
    }

    /// Send an operator command and wait for the watchdog to reach `state`; panics with
    /// the operator's output if it does not.
    pub fn operator_until(&self, command: &str, state: &str, timeout_s: f64) -> serde_json::Value {
        let timeout = timeout_s.to_string();
        let output = self.operator(&[command, "--wait", state, "--timeout", &timeout]);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(
            output.status.success(),
            "efds-operator {command} --wait {state}: {stdout}\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null)
    }

    /// `efds-operator status`: the watchdog's and the PLC link's state.
    pub fn status(&self) -> serde_json::Value {
        let output = self.operator(&["status", "--timeout", "1"]);
        serde_json::from_slice(&output.stdout).unwrap_or(serde_json::Value::Null)
    }

    /// `start`, waiting for `active`. On this VM a stall of the whole machine longer than
    /// the PLC's 100 ms communication timeout now and then happens during a soft start:
    /// the PLC parks by itself and the watchdog latches `plc-fault` (see
    /// [`stalled_out`]). That is a safe outcome (docs/safety.md), not the one a test
    /// is about: then the fault's park is waited for, the watchdog reset and the start
    /// repeated, at most [`STALL_RETRIES`] times, each said on stderr. Any other failure
    /// to reach active panics at once.
    pub fn start_until_active(&self, timeout_s: f64) -> serde_json::Value {
        // A start sent while the watchdog's process still sets up its ports is never seen
        // (efds-operator publishes at once; seen once right after the stages were
        // spawned): first wait until the watchdog reports, i.e. runs its loop.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        while !self.status()["watchdog"]["state"].is_string() {
            assert!(
                std::time::Instant::now() < deadline,
                "the watchdog did not report within 20 s"
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let timeout = timeout_s.to_string();
        for attempt in 0..=STALL_RETRIES {
            let output = self.operator(&["start", "--wait", "active", "--timeout", &timeout]);
            let stdout = String::from_utf8_lossy(&output.stdout);
            if output.status.success() {
                return serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null);
            }
            let status = self.status();
            assert!(
                attempt < STALL_RETRIES && stalled_out(&status),
                "efds-operator start --wait active (attempt {}): {stdout}\n{}\nstatus: {status}",
                attempt + 1,
                String::from_utf8_lossy(&output.stderr)
            );
            self.recover_from_stall(&status);
        }
        unreachable!("the last attempt returns or panics")
    }

    /// Wait for the supervisor's own start (`auto_start`) to reach `active`, answering a
    /// machine stall on the way as [`Self::start_until_active`] does; returns the last
    /// status (the caller asserts the state).
    pub fn until_active(&self, timeout_s: f64) -> serde_json::Value {
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs_f64(timeout_s);
        loop {
            let status = self.status();
            if status["watchdog"]["state"] == "active" {
                return status;
            }
            if stalled_out(&status) {
                self.recover_from_stall(&status);
                return self.start_until_active(timeout_s);
            }
            if std::time::Instant::now() >= deadline {
                return status;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }

    /// After [`stalled_out`]: say so, wait for the fault's park, reset to parked.
    pub fn recover_from_stall(&self, status: &serde_json::Value) {
        eprintln!(
            "a machine stall made the PLC time out (watchdog plc-fault, PLC {}): safe; waiting for the park, resetting and starting again",
            status["plc_link"]["plc_state"]
        );
        self.wait_fault_park(20.0);
        self.operator_until("reset", "parked", 10.0);
    }

    /// Wait until the watchdog's fault path has brought the platform to the middle: the PLC
    /// reports parked and the watchdog's own park path time has stopped counting (it counts
    /// until its path is at the middle) while commands kept arriving. A reset before that is
    /// answered by `stopped` where the path is (a reset never moves anything, docs/safety.md),
    /// and `reset --wait parked` then waits in vain: how long the fault's park takes (0.05 m/s
    /// from wherever the fault came) is not the case's point.
    pub fn wait_fault_park(&self, timeout_s: f64) {
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs_f64(timeout_s);
        let mut previous: Option<(u64, f64)> = None;
        loop {
            let output = self.operator(&["status"]);
            let status: serde_json::Value =
                serde_json::from_slice(&output.stdout).unwrap_or(serde_json::Value::Null);
            let watchdog = &status["watchdog"];
            // Only a fault parks by itself; any other state is the caller's to judge.
            if watchdog["state"].as_str() != Some("fault") {
                return;
            }
            let plc_parked = status["plc_link"]["plc_state"].as_str() == Some("parked");
            let now = (
                watchdog["commands_received"].as_u64().unwrap_or(0),
                watchdog["park_path_time_s"].as_f64().unwrap_or(f64::NAN),
            );
            if let Some((commands, path_s)) = previous {
                if plc_parked && now.0 > commands && now.1 == path_s {
                    return;
                }
            }
            previous = Some(now);
            assert!(
                std::time::Instant::now() < deadline,
                "the fault's park did not reach the middle within {timeout_s} s: {status}"
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }

    /// Start `efds-operator watch` (fault and park timing); give it time to subscribe.
    pub fn spawn_watch(&self, timeout_s: f64) -> std::process::Child {
        let child = Command::new(binaries_dir().join("efds-operator"))
            .arg("--config")
            .arg(&self.config)
            .args(["watch", "--timeout", &timeout_s.to_string()])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap_or_else(|err| panic!("cannot run efds-operator watch: {err}"));
        std::thread::sleep(std::time::Duration::from_millis(300));
        child
    }

    /// Run the buggy upstream; returns its JSON line.
    /// With `stop_pid`, it replaces that process (SIGSTOP during the injection).
    pub fn fault_publisher(
        &self,
        service: &str,
        fault: &str,
        count: u32,
        stop_pid: Option<u32>,
    ) -> serde_json::Value {
        let mut command = Command::new(binaries_dir().join("fault-publisher"));
        command
            .arg("--config")
            .arg(&self.config)
            .args(["--service", service, "--fault", fault])
            .args(["--count", &count.to_string()]);
        if let Some(pid) = stop_pid {
            command.args(["--stop-pid", &pid.to_string()]);
        }
        let output = command
            .output()
            .unwrap_or_else(|err| panic!("cannot run fault-publisher: {err}"));
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(
            output.status.success(),
            "fault-publisher {service} {fault}: {stdout}\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null)
    }
}

/// The JSON line `efds-operator watch` printed (whether or not it saw a park).
pub fn finish_watch(child: std::process::Child) -> serde_json::Value {
    let output = child
        .wait_with_output()
        .unwrap_or_else(|err| panic!("efds-operator watch: {err}"));
    let stdout = String::from_utf8_lossy(&output.stdout);
    serde_json::from_str(stdout.trim()).unwrap_or_else(|err| {
        panic!(
            "efds-operator watch printed no JSON ({err}): {stdout}\n{}",
            String::from_utf8_lossy(&output.stderr)
        )
    })
}

/// Send a signal to a process.
pub fn signal(pid: u32, signal: &str) {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status();
    assert!(
        status.as_ref().is_ok_and(|s| s.success()),
        "kill -{signal} {pid}: {status:?}"
    );
}

/// Margin on the park-time bound, s: the watchdog path's final exponential approach to
/// within 0.1 mm (20 ms time constant, ~0.15 s from a few mm), the PLC's 20 ms lag and
/// its own last 0.1 mm at the parking speed, its 10 ms status period, and scheduling on
/// a loaded two-core machine.
pub const PARK_MARGIN_S: f64 = 0.5;

/// The longest time the watchdog's limits allow for parking from `distance_m` from the
/// middle moving at `speed_m_s`: brake at half the acceleration limit (the follower's
/// braking-distance cap plans with half) from the speed to the parking speed the other
/// way, four jerk-limited acceleration ramps, the distance plus the braking overshoot at
/// the parking speed, plus [`PARK_MARGIN_S`].
pub fn park_time_bound_s(config: &efds_config::Config, distance_m: f64, speed_m_s: f64) -> f64 {
    let w = &config.watchdog;
    let a = 0.5 * w.max_stroke_acceleration_m_s2;
    let vp = w.parking_speed_m_s;
    let ramps_s = 4.0 * w.max_stroke_acceleration_m_s2 / w.max_stroke_jerk_m_s3;
    let brake_s = (speed_m_s.abs() + vp) / a;
    let overshoot_m = speed_m_s * speed_m_s / (2.0 * a);
    brake_s + ramps_s + (distance_m + overshoot_m) / vp + PARK_MARGIN_S
}
