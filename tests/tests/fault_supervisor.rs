//! The supervisor's death and stall, over real processes (issue "Safety, round 2" §8), and
//! who may set up and speak on the pipeline's services (§7).
//!
//! - SIGKILL of the supervisor mid-drive: every stage notices (its own parent-death signal,
//!   armed after exec, and its parent pid checked against the race); the model stages leave
//!   at once, the watchdog parks its path to the middle and only then leaves, plc-udp tells
//!   the PLC to park when the watchdog's setpoints stop and leaves; nothing is left running
//!   and the next supervisor starts cleanly on the same prefix. The PLC here is a plc-sim the
//!   test runs itself, so that it outlives the supervisor and judges the whole stream.
//! - SIGSTOP of the supervisor mid-drive: the watchdog hears no supervisor heartbeat for
//!   `watchdog.supervisor_timeout_ms` and parks (`supervisor-lost`); after SIGCONT nothing
//!   moves by itself.
//! - A service created first by another process with other QoS stops the supervisor before
//!   any stage starts, naming the service.

mod link_support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, Ipc};
use efds_system_tests::{binaries_dir, child_pid, read_json, TestRig};
use iceoryx2::prelude::*;
use link_support::{assert_plc_parked_safely, load_config, print_matrix_row, signal};
use serde_json::json;
use shared_types::{ApprovedSetpoint, Carried, StageHeartbeat, StageId};

const STAGES: [&str; 6] = ["input", "vehicle", "mca", "ik", "watchdog", "plc-udp"];

fn alive(pid: u32) -> bool {
    // A zombie (exited, not yet reaped by init) counts as gone.
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|stat| {
            let state = stat.rsplit(')').next().unwrap_or("").trim_start();
            !state.starts_with('Z') && !state.starts_with('X')
        })
        .unwrap_or(false)
}

/// Start plc-sim as the test's own PLC; returns it and its report path.
fn start_plc_sim(rig: &TestRig) -> (std::process::Child, std::path::PathBuf) {
    let report = rig.path("plc-sim.json");
    let child = Command::new(binaries_dir().join("plc-sim"))
        .arg("--config")
        .arg(&rig.config)
        .arg("--report")
        .arg(&report)
        .stdout(Stdio::null())
        .spawn()
        .expect("plc-sim starts");
    std::thread::sleep(Duration::from_millis(300));
    (child, report)
}

fn stop_plc_sim(mut child: std::process::Child, report: &Path) -> serde_json::Value {
    signal(child.id(), "INT");
    let _ = child.wait();
    read_json(report)
}

/// The watchdog's status as `efds-operator status` prints it.
fn watchdog_status(rig: &TestRig) -> serde_json::Value {
    let output = rig.operator(&["status", "--timeout", "1"]);
    serde_json::from_str(String::from_utf8_lossy(&output.stdout).trim())
        .unwrap_or(serde_json::Value::Null)
}

/// SIGKILL of the supervisor while the platform moves: the watchdog parks to the middle
/// before it leaves (the PLC's last parking starts at the middle: the watchdog's path
/// brought it there, plc-udp's park on silence only confirms it), every stage is gone
/// within a few seconds, zero violations at the PLC, and a new supervisor starts on the
/// same prefix.
#[test]
fn killing_the_supervisor_mid_drive_parks_then_every_stage_leaves() {
    let rig = TestRig::with_external_plc(
        "sup-kill",
        "[supervisor]\nauto_start = false\n\n[watchdog]\nsoft_start_s = 1.0\n",
    );
    let config = load_config(&rig.config);
    let (plc_sim, plc_report) = start_plc_sim(&rig);
    // A failing assertion must not leave plc-sim, or the supervisor and its stages driving,
    // behind (the guards act only while the test unwinds).
    let plc_sim_guard = ContinueAndKillOnPanic(plc_sim.id());
    let supervisor = rig.spawn_supervisor(&["--quiet"]);
    let supervisor_guard = ContinueAndKillOnPanic(supervisor.id());
    let mut pids = Vec::new();
    for stage in STAGES {
        let pid = child_pid(supervisor.id(), stage, Duration::from_secs(20))
            .unwrap_or_else(|| panic!("{stage} started"));
        pids.push((stage, pid));
    }
    rig.start_until_active(20.0);
    // Drive for a while so that the platform is away from the middle.
    std::thread::sleep(Duration::from_millis(1500));
    let before = watchdog_status(&rig);
    let killed = Instant::now();
    signal(supervisor.id(), "KILL");
    let mut gone_after = Vec::new();
    for (stage, pid) in &pids {
        while alive(*pid) && killed.elapsed() < Duration::from_secs(15) {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(
            !alive(*pid),
            "{stage} (pid {pid}) still runs 15 s after the supervisor's SIGKILL"
        );
        gone_after.push(format!("{stage} {:.2} s", killed.elapsed().as_secs_f64()));
    }
    eprintln!("[{:.1} s] every stage gone", killed.elapsed().as_secs_f64());
    // Reap the supervisor (the test is its parent); its pid is free for reuse after this.
    drop(supervisor_guard);
    let output = supervisor.wait_with_output().expect("supervisor reaped");
    let stderr = String::from_utf8_lossy(&output.stderr).to_string();
    eprintln!("stages gone after: {}", gone_after.join(", "));
    eprintln!("watchdog before the kill: {}", before["watchdog"]);
    eprintln!(
        "[{:.1} s] supervisor reaped",
        killed.elapsed().as_secs_f64()
    );
    // The next supervisor finds the dead nodes, cleans them and creates every service anew.
    let again = rig.supervisor(&["--duration", "1", "--quiet"]);
    let again_err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again_err.contains("cannot set up the pipeline's services"),
        "the next supervisor could not start: {again_err}"
    );
    assert!(
        again.status.success(),
        "the next supervisor's run was not clean: {again_err}"
    );
    eprintln!(
        "[{:.1} s] the next supervisor ran",
        killed.elapsed().as_secs_f64()
    );
    drop(plc_sim_guard);
    let plc = stop_plc_sim(plc_sim, &plc_report);
    let report = json!({ "plc": plc });
    let parking = assert_plc_parked_safely(&config, &report, "park-command");
    print_matrix_row("supervisor SIGKILL mid-drive", &report, Some(parking));
    // The watchdog's path was at the middle before plc-udp's park (the PLC parked from
    // within its parked tolerance), and the watchdog and plc-udp said why they left.
    // (Within 0.5 mm: the watchdog's path counts as arrived within 0.1 mm, and the PLC's
    // actuators lag its setpoints; while driving they were several mm away.)
    assert!(
        parking.offset_m <= 5e-4,
        "the PLC started its own park {:.2} mm from the middle: the watchdog had not parked first",
        parking.offset_m * 1e3
    );
    assert!(
        stderr.contains("watchdog: parked") && stderr.contains("supervisor's death"),
        "{stderr}"
    );
    assert!(
        stderr.contains("plc-udp: the supervisor and the watchdog are gone"),
        "{stderr}"
    );
    // It was really driving when the supervisor died.
    assert_eq!(before["watchdog"]["state"], "active", "{before}");
}

/// SIGSTOP of the supervisor while the platform moves: the watchdog parks on the silence
/// (`supervisor-lost`) within its timeout plus the park; nothing moves by itself after
/// SIGCONT; the run then stops cleanly with zero violations.
#[test]
fn stopping_the_supervisor_mid_drive_parks_the_platform() {
    // A machine stall longer than the PLC's communication timeout while the supervisor
    // is stopped makes the PLC park by itself first (the watchdog then latches
    // `plc-fault`, a safe outcome, but not the one this case is about): then the case
    // runs once more on a new rig.
    for attempt in 1..=2 {
        if stop_the_supervisor_mid_drive() {
            return;
        }
        eprintln!("attempt {attempt} spoiled by a machine stall (PLC timed out first)");
    }
    panic!("both attempts were spoiled by a machine stall: the PLC timed out before the supervisor's silence was noticed");
}

/// Sends SIGCONT and SIGKILL to the supervisor when the test panics with it stopped.
struct ContinueAndKillOnPanic(u32);

impl Drop for ContinueAndKillOnPanic {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // Not `signal`: an assertion here would abort the unwinding test.
            for sig in ["-CONT", "-KILL"] {
                let _ = std::process::Command::new("kill")
                    .args([sig, &self.0.to_string()])
                    .status();
            }
        }
    }
}

/// One run of the case above; false when a machine stall spoiled it (see there).
fn stop_the_supervisor_mid_drive() -> bool {
    let rig = TestRig::new("sup-stop", "[watchdog]\nsoft_start_s = 1.0\n");
    let config = load_config(&rig.config);
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    // A failing assertion must not leave the supervisor stopped and its stages driving.
    let _guard = ContinueAndKillOnPanic(supervisor.id());
    child_pid(supervisor.id(), "input", Duration::from_secs(20)).expect("input started");
    let active = rig.until_active(20.0);
    assert_eq!(
        active["watchdog"]["state"], "active",
        "never active: {active}"
    );
    std::thread::sleep(Duration::from_millis(1000));
    let watch = rig.spawn_watch(10.0);
    let stopped_ns = efds_system_tests::monotonic_ns();
    signal(supervisor.id(), "STOP");
    let watched = efds_system_tests::finish_watch(watch);
    let fault = &watched["fault"];
    eprintln!("watch: {watched}");
    if fault["state"] == "fault" && fault["reason"] == "plc-fault" {
        signal(supervisor.id(), "CONT");
        signal(supervisor.id(), "INT");
        let _ = supervisor.wait_with_output();
        // Only a PLC that really timed out spoils the case; nothing unsafe either way.
        let report = read_json(&report_path);
        assert!(
            report["plc"]["comm_timeouts"].as_u64().unwrap_or(0) >= 1,
            "plc-fault without a PLC communication timeout: {report}"
        );
        assert_eq!(
            report["plc"]["violations"].as_u64(),
            Some(0),
            "{}",
            report["plc"]
        );
        return false;
    }
    assert_eq!(fault["state"], "parking", "{watched}");
    assert_eq!(fault["reason"], "supervisor-lost", "{watched}");
    // Noticed by the silence: after the timeout counted from the supervisor's last beat
    // (at most one 20 ms supervisor period, plus a stall, before the SIGSTOP), and not
    // much later (generous: a stall of the watchdog itself restarts the count).
    let timeout_s = config.watchdog.supervisor_timeout_ms * 1e-3;
    let detected_s = watched["t_fault_ns"]
        .as_u64()
        .map(|t| t.saturating_sub(stopped_ns) as f64 * 1e-9)
        .expect("a transition time");
    assert!(
        (timeout_s - 0.2..=timeout_s + 1.0).contains(&detected_s),
        "parked {detected_s:.3} s after SIGSTOP, timeout {timeout_s} s"
    );
    let status = watchdog_status(&rig);
    assert_eq!(status["watchdog"]["state"], "parked", "{status}");
    // Still stopped a second later, and after SIGCONT: nothing starts by itself.
    std::thread::sleep(Duration::from_millis(1000));
    signal(supervisor.id(), "CONT");
    std::thread::sleep(Duration::from_millis(1500));
    let after = watchdog_status(&rig);
    assert_eq!(after["watchdog"]["state"], "parked", "{after}");
    signal(supervisor.id(), "INT");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    eprintln!("{}", String::from_utf8_lossy(&output.stderr));
    print_matrix_row("supervisor SIGSTOP mid-drive", &report, None);
    eprintln!(
        "MATRIX | supervisor SIGSTOP | detected after {detected_s:.3} s, time to park {} s",
        watched["time_to_park_s"]
    );
    assert_eq!(
        report["plc"]["violations"].as_u64(),
        Some(0),
        "{}",
        report["plc"]
    );
    assert_eq!(report["parked"], true, "{report}");
    true
}

/// A process that created `approved_setpoint` with four publisher slots (and holds a
/// publisher on it) before the supervisor starts: the supervisor refuses to run, names the
/// service, and starts no stage.
#[test]
fn a_service_created_first_with_other_qos_stops_the_supervisor_before_any_stage() {
    let rig = TestRig::new("sup-qos", "");
    quiet_iceoryx2_logging();
    let node = create_node("sup-qos-intruder").expect("node");
    let spec = <ApprovedSetpoint as Carried>::SERVICE;
    let name = ServiceName::new(&spec.full_name(&rig.prefix)).expect("name");
    let service = node
        .service_builder(&name)
        .publish_subscribe::<ApprovedSetpoint>()
        .max_publishers(4)
        .max_subscribers(spec.max_subscribers)
        .history_size(spec.history_size)
        .subscriber_max_buffer_size(spec.subscriber_max_buffer_size)
        .enable_safe_overflow(true)
        .max_nodes(efds_runtime::ports::MAX_NODES)
        .create()
        .expect("the intruder creates the service");
    let _publisher = service.publisher_builder().create().expect("publisher");
    let output = rig.supervisor(&["--duration", "2", "--quiet"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "the supervisor ran: {stderr}");
    assert!(
        stderr.contains(&spec.full_name(&rig.prefix)) && stderr.contains("max_publishers = 4"),
        "the error names the service and the setting: {stderr}"
    );
    assert!(
        !stderr.contains("watchdog:") && !stderr.contains("plc-udp:"),
        "a stage started: {stderr}"
    );
    drop(_publisher);
    drop(service);
    let _: &Node<Ipc> = &node;
}

/// Heartbeats that claim to be a stage but come from another pid are ignored and counted:
/// a foreign process cannot keep a dead stage looking alive.
#[test]
fn heartbeats_from_another_pid_are_ignored_and_counted() {
    let rig = TestRig::new("sup-beats", "");
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "4",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    child_pid(supervisor.id(), "plc-udp", Duration::from_secs(20)).expect("started");
    std::thread::sleep(Duration::from_millis(1500));
    quiet_iceoryx2_logging();
    let node = create_node("sup-beats-intruder").expect("node");
    let service =
        efds_runtime::ports::SampleService::<StageHeartbeat>::open_or_create(&node, &rig.prefix)
            .expect("heartbeat service");
    let mut publisher = service.publisher().expect("a heartbeat publisher");
    for _ in 0..20 {
        publisher
            .publish(StageHeartbeat {
                stage: StageId::Ik.code(),
                pid: std::process::id(),
                ready: 1,
                ..StageHeartbeat::default()
            })
            .expect("publish");
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    let ignored = report["foreign_heartbeats"].as_u64().unwrap_or(0);
    assert!(
        ignored >= 1,
        "no foreign heartbeat counted: {report}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(ignored <= 20, "{ignored}");
    assert_eq!(report["plc"]["violations"].as_u64(), Some(0));
    let ik = report["processes"]
        .as_array()
        .and_then(|p| p.iter().find(|p| p["name"] == "ik").cloned())
        .unwrap_or_default();
    assert_ne!(
        ik["pid"].as_u64(),
        Some(u64::from(std::process::id())),
        "{ik}"
    );
}
