//! `[supervisor] on_model_exit = "park-and-restart"`: a dead model process is parked
//! for, reported, restarted; motion resumes through a soft start only on an operator
//! command, never by itself.

use std::time::Duration;

use efds_system_tests::{child_pid, read_json, signal, TestRig};
use serde_json::Value;

fn watchdog_state(rig: &TestRig) -> Value {
    let status = rig.operator(&["status"]);
    let status: Value = serde_json::from_slice(&status.stdout).unwrap_or(Value::Null);
    status["watchdog"]["state"].clone()
}

/// The pid of `name` once it differs from `old`.
fn new_pid(supervisor: u32, name: &str, old: u32) -> u32 {
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while std::time::Instant::now() < deadline {
        if let Some(pid) = child_pid(supervisor, name, Duration::from_millis(200)) {
            if pid != old {
                return pid;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("{name} was not restarted within 20 s");
}

#[test]
fn a_dead_model_process_is_restarted_and_motion_resumes_only_on_an_operator_start() {
    let _slot = efds_system_tests::drive_slot();
    let rig = TestRig::new(
        "restart",
        "[watchdog]\nsoft_start_s = 1.0\n\n[supervisor]\non_model_exit = \"park-and-restart\"\n",
    );
    let report_path = rig.path("report.json");
    let mut supervisor = rig.spawn_supervisor(&[
        "--duration",
        "120",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    let mut killed = Vec::new();
    // The vehicle restarts its ticks from 1: the watchdog must accept the new count
    // after the operator's reset/start. The IK is an event-driven relay.
    for process in ["vehicle", "ik"] {
        let pid = child_pid(supervisor.id(), process, Duration::from_secs(20)).expect("started");
        rig.start_until_active(20.0);
        std::thread::sleep(Duration::from_millis(300));
        signal(pid, "KILL");
        let restarted = new_pid(supervisor.id(), process, pid);
        killed.push((process, pid, restarted));
        // Parked (or in the latched stale fault, parked at the middle) and it stays so:
        // the supervisor never starts motion by itself after a restart.
        for _ in 0..3 {
            let state = watchdog_state(&rig);
            assert!(
                state == "parked" || state == "fault",
                "{process} restarted: watchdog {state}"
            );
            std::thread::sleep(Duration::from_millis(500));
        }
        // The operator resumes: reset (if faulted), start, soft start, active.
        if watchdog_state(&rig) == "fault" {
            rig.operator_until("reset", "parked", 10.0);
        }
        let active = rig.start_until_active(20.0);
        eprintln!("{process}: active again after the restart: {active}");
    }
    signal(supervisor.id(), "TERM");
    let status = supervisor.wait().expect("supervisor ends");
    let report = read_json(&report_path);
    // A run that needed restarts is not clean, however well it recovered.
    assert_eq!(status.code(), Some(1), "{report}");
    assert_eq!(report["stop_reason"], "SIGINT/SIGTERM");
    let restarts = report["restarts"].as_array().cloned().unwrap_or_default();
    assert_eq!(restarts.len(), 2, "{report}");
    for (entry, (process, old, new)) in restarts.iter().zip(&killed) {
        assert_eq!(entry["name"], *process, "{entry}");
        assert_eq!(entry["old_pid"].as_u64(), Some(u64::from(*old)), "{entry}");
        assert_eq!(entry["new_pid"].as_u64(), Some(u64::from(*new)), "{entry}");
        assert_eq!(entry["exit"], "signal 9", "{entry}");
        assert_eq!(entry["parked"], true, "{entry}");
    }
    let plc = &report["plc"];
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}");
    assert_eq!(plc["final_state"], "parked", "{plc}");
    assert_eq!(report["parked"], true);
    assert_eq!(report["watchdog"]["final_state"], "parked");
    // The restarted processes ran to the end and stopped cleanly.
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    for (process, _, new) in &killed {
        let entry = processes
            .iter()
            .find(|p| p["name"] == *process)
            .expect("in report");
        assert_eq!(entry["pid"].as_u64(), Some(u64::from(*new)));
        assert_eq!(entry["exit"], "ok", "{entry}");
    }
    eprintln!(
        "matrix: park-and-restart | restarts {} | plc-sim {} datagrams, {} violations | watchdog final {} | stop: {}",
        serde_json::to_string(&restarts).unwrap_or_default(),
        plc["datagrams_received"],
        plc["violations"],
        report["watchdog"]["final_state"],
        report["stop_reason"]
    );
}
