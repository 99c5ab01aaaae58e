//! Fault injection at the PLC itself (plc-sim's test events): its own e-stop button
//! while the platform is active and while it is parked, and a drive fault. The host must
//! never release either by itself; only an operator reset does, carried on the wire as
//! its own mode, and a reset moves nothing: motion needs a park (to the middle) and a
//! start. plc-sim judges the whole stream (e-stop-exit, mode-jump, speed, acceleration,
//! tilt, tilt-rate) and must count zero violations.

use std::time::Duration;

use efds_system_tests::{read_json, report_stalled_out, signal, TestRig};
use serde_json::Value;

fn status(rig: &TestRig) -> Value {
    let output = rig.operator(&["status"]);
    serde_json::from_slice(&output.stdout).unwrap_or(Value::Null)
}

/// Wait up to `timeout_s` for the watchdog to report `state`; returns the last status.
fn wait_for_state(rig: &TestRig, state: &str, timeout_s: f64) -> Value {
    let deadline = std::time::Instant::now() + Duration::from_secs_f64(timeout_s);
    loop {
        let now = status(rig);
        if now["watchdog"]["state"] == state || std::time::Instant::now() > deadline {
            return now;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// One drive: the PLC event at `event_key` = `at_s`, optionally with the platform
/// started first; then hold for 1 s (the host must keep the e-stop or fault), reset
/// (nothing may move), park, start, and an ordered stop.
fn plc_event_drive(tag: &str, event_key: &str, at_s: f64, started: bool, expected: &str) {
    let extra = format!(
        "[watchdog]\nsoft_start_s = 1.0\n\n[supervisor]\nauto_start = {started}\n\n[plc_sim]\n{event_key} = {at_s}\n"
    );
    let rig = TestRig::new(tag, &extra);
    let report_path = rig.path("report.json");
    let mut supervisor = rig.spawn_supervisor(&[
        "--duration",
        "60",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    // The event: the watchdog follows the PLC into e-stop (or fault) and stays there.
    let at_event = wait_for_state(&rig, expected, at_s + 15.0);
    assert_eq!(at_event["watchdog"]["state"], expected, "{at_event}");
    let reason = if expected == "e-stop" {
        "plc-e-stop"
    } else {
        "plc-fault"
    };
    assert_eq!(at_event["watchdog"]["reason"], reason, "{at_event}");
    std::thread::sleep(Duration::from_secs(1));
    let held = status(&rig);
    assert_eq!(
        held["watchdog"]["state"], expected,
        "the host released it: {held}"
    );
    let plc_state = if expected == "e-stop" {
        "e-stop"
    } else {
        "fault"
    };
    assert_eq!(held["plc_link"]["plc_state"], plc_state, "{held}");
    let strokes_before = held["plc_link"]["actual_stroke_m"].clone();
    // A start is refused while in e-stop or fault.
    rig.operator(&["start"]);
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(status(&rig)["watchdog"]["state"], expected);
    // The operator's reset: the PLC leaves it, nothing moves.
    rig.operator(&["reset"]);
    std::thread::sleep(Duration::from_millis(500));
    let after_reset = status(&rig);
    let state = after_reset["watchdog"]["state"].as_str().unwrap_or("?");
    assert!(
        state == "stopped" || state == "parked",
        "after the reset: {after_reset}"
    );
    let plc_after = after_reset["plc_link"]["plc_state"].as_str().unwrap_or("?");
    assert!(
        plc_after == "off" || plc_after == "parked",
        "the PLC after the reset: {after_reset}"
    );
    for (before, after) in strokes_before
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .zip(
            after_reset["plc_link"]["actual_stroke_m"]
                .as_array()
                .cloned()
                .unwrap_or_default(),
        )
    {
        let moved = (before.as_f64().unwrap_or(0.0) - after.as_f64().unwrap_or(1.0)).abs();
        assert!(
            moved < 1e-5,
            "a reset moved the platform by {moved} m: {after_reset}"
        );
    }
    // Park to the middle, then start: motion again.
    if state == "stopped" {
        rig.operator_until("park", "parked", 20.0);
    }
    rig.start_until_active(20.0);
    std::thread::sleep(Duration::from_millis(500));
    signal(supervisor.id(), "TERM");
    let exit = supervisor.wait().expect("supervisor ends");
    let report = read_json(&report_path);
    let plc = &report["plc"];
    eprintln!(
        "matrix: PLC {event_key} ({}) | watchdog {expected} ({reason}), held 1 s, reset -> {state} (PLC {plc_after}), park, start | plc-sim {} datagrams, {} violations {} | exit {:?}",
        if started { "active" } else { "parked" },
        plc["datagrams_received"],
        plc["violations"],
        plc["violations_by_kind"],
        exit.code()
    );
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}");
    assert_eq!(plc["final_state"], "parked", "{plc}");
    assert_eq!(report["parked"], true, "{report}");
    if !exit.success() && report_stalled_out(&report) {
        // A stall of the VM longer than the PLC's 100 ms comm timeout after the recovery:
        // the PLC parked by itself and the watchdog faulted plc-fault, with zero
        // violations and parked (asserted above): the other safe outcome.
        eprintln!(
            "{tag}: a machine stall timed the PLC out after the recovery ({} comm timeouts); the watchdog answered plc-fault, 0 violations: accepted",
            plc["comm_timeouts"]
        );
    } else {
        assert!(
            exit.success(),
            "an ordered stop after recovery is clean: {report}"
        );
    }
}

#[test]
fn a_plc_e_stop_while_active_stays_until_an_operator_reset_and_then_nothing_moves() {
    plc_event_drive("plc-estop-active", "estop_at_s", 5.0, true, "e-stop");
}

#[test]
fn a_plc_e_stop_while_parked_is_not_released_by_the_hosts_park_stream() {
    plc_event_drive("plc-estop-parked", "estop_at_s", 3.0, false, "e-stop");
}

#[test]
fn a_plc_drive_fault_is_never_driven_and_only_a_reset_clears_it() {
    plc_event_drive("plc-drive-fault", "drive_fault_at_s", 5.0, true, "fault");
}
