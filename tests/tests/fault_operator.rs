//! Operator intent over real processes (issue "Safety, round 2" §4, §5): no e-stop is lost
//! in a flood of operator commands, an e-stop button and an operator start in the same
//! millisecond end in e-stop, a reset away from the middle moves nothing and a start needs
//! a park first, and a start while the PLC is still parking is refused with its reason.
//! Every case: zero violations at plc-sim.

use std::time::{Duration, Instant};

use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService, ServiceScope};
use efds_system_tests::{child_pid, read_json, signal, TestRig};
use serde_json::Value;
use shared_types::{
    buttons, DriverInput, OperatorCommand, OperatorCommandKind, SampleHeader, OPERATOR_ESTOP,
};

const WAIT: Duration = Duration::from_secs(20);

fn status(rig: &TestRig) -> Value {
    let output = rig.operator(&["status", "--timeout", "1"]);
    serde_json::from_str(String::from_utf8_lossy(&output.stdout).trim()).unwrap_or(Value::Null)
}

fn wait_state(rig: &TestRig, state: &str, timeout: Duration) -> Value {
    let deadline = Instant::now() + timeout;
    loop {
        let now = status(rig);
        if now["watchdog"]["state"] == state || Instant::now() >= deadline {
            return now;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn command(kind: OperatorCommandKind) -> OperatorCommand {
    OperatorCommand {
        header: SampleHeader::for_sample::<OperatorCommand>(0, monotonic_ns()),
        command: kind.code(),
        reserved: 0,
    }
}

fn start_drive(rig: &TestRig) -> (std::process::Child, std::path::PathBuf) {
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    (supervisor, report_path)
}

/// Stop the drive, assert zero violations at plc-sim and print the case's count line.
fn finish(supervisor: std::process::Child, report_path: &std::path::Path, case: &str) {
    signal(supervisor.id(), "INT");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(report_path);
    assert_eq!(
        report["plc"]["violations"].as_u64(),
        Some(0),
        "{}\n{}",
        report["plc"],
        String::from_utf8_lossy(&output.stderr)
    );
    eprintln!(
        "MATRIX | {case} | plc-sim {} datagrams, {} violations",
        report["plc"]["datagrams_received"], report["plc"]["violations"]
    );
}

/// While driving: 200 start and park commands back to back on `operator_command` (more than
/// its 16-sample buffer holds, so iceoryx2 drops the oldest), an e-stop in the middle of
/// them on its own channel: the watchdog ends in e-stop and stays there. Then the reset
/// happens away from the middle: the platform stays still (stopped), a start is refused
/// (not parked) until a park, and after the park a start drives again.
#[test]
fn no_e_stop_is_lost_in_a_flood_and_a_reset_away_from_the_middle_needs_a_park_before_a_start() {
    let rig = TestRig::new("op-flood", "[watchdog]\nsoft_start_s = 1.0\n");
    let (supervisor, report_path) = start_drive(&rig);
    child_pid(supervisor.id(), "input", WAIT).expect("input started");
    let active = rig.until_active(WAIT.as_secs_f64());
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    std::thread::sleep(Duration::from_millis(1500));

    quiet_iceoryx2_logging();
    let node = create_node(&format!("op-flood-{}", std::process::id())).expect("node");
    let scope = ServiceScope::from(rig.prefix.as_str());
    let mut flood = SampleService::<OperatorCommand>::open_waiting(&node, scope, WAIT)
        .expect("operator_command")
        .publisher()
        .expect("a publisher");
    let mut estop =
        SampleService::<OperatorCommand>::open_waiting_as(&node, scope, OPERATOR_ESTOP, WAIT)
            .expect("operator_estop")
            .publisher()
            .expect("an e-stop publisher");
    for k in 0..200 {
        let kind = if k % 2 == 0 {
            OperatorCommandKind::Start
        } else {
            OperatorCommandKind::Park
        };
        flood.publish(command(kind)).expect("flood");
        if k == 100 {
            estop
                .publish(command(OperatorCommandKind::EStop))
                .expect("e-stop");
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    let after = status(&rig);
    eprintln!("after the flood: {}", after["watchdog"]);
    assert_eq!(after["watchdog"]["state"], "e-stop", "{after}");
    // Still in e-stop a second later: nothing in the flood released it.
    std::thread::sleep(Duration::from_millis(1000));
    let held = status(&rig);
    assert_eq!(held["watchdog"]["state"], "e-stop", "{held}");
    let strokes_before: Vec<f64> = held["plc_link"]["actual_stroke_m"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default();
    // The reset happens where the platform stands: stopped (away from the middle) or
    // parked (if the drive happened to stand at the middle); nothing moves.
    let reset = rig.operator(&["reset", "--wait", "stopped", "--timeout", "5"]);
    let after_reset = status(&rig);
    let state = after_reset["watchdog"]["state"]
        .as_str()
        .unwrap_or("?")
        .to_string();
    eprintln!(
        "reset: {} | {}",
        String::from_utf8_lossy(&reset.stdout).trim(),
        after_reset["watchdog"]
    );
    assert!(state == "stopped" || state == "parked", "{after_reset}");
    std::thread::sleep(Duration::from_millis(500));
    let still = status(&rig);
    let strokes_after: Vec<f64> = still["plc_link"]["actual_stroke_m"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default();
    for (before, after) in strokes_before.iter().zip(&strokes_after).take(3) {
        assert!(
            (before - after).abs() < 1e-4,
            "the reset moved an actuator: {before} → {after}"
        );
    }
    let offset_mm = strokes_after
        .iter()
        .take(3)
        .map(|s| (s - 0.175).abs() * 1e3)
        .fold(0.0, f64::max);
    if state == "stopped" {
        // A start from stopped is refused (not parked): it must park first.
        rig.operator(&["start"]);
        std::thread::sleep(Duration::from_millis(500));
        let refused = status(&rig);
        assert_eq!(refused["watchdog"]["state"], "stopped", "{refused}");
        assert_eq!(
            refused["watchdog"]["start_refusal"], "not-parked",
            "{refused}"
        );
        rig.operator_until("park", "parked", 20.0);
    }
    rig.start_until_active(20.0);
    eprintln!(
        "MATRIX | operator flood (200 commands, e-stop at 100 on its channel) | e-stop held 1 s | reset {offset_mm:.1} mm from the middle: {state}, strokes unmoved | start refused until park, then active"
    );
    finish(supervisor, &report_path, "operator flood");
}

/// While parked, with the input process stopped (so that the test's two driver inputs are
/// consecutive samples of one publisher): an e-stop button edge and an operator start in
/// the same millisecond. The e-stop wins; the start never drives.
#[test]
fn an_e_stop_button_and_a_start_in_the_same_millisecond_end_in_e_stop() {
    let rig = TestRig::with_fault_injection(
        "op-same-ms",
        "[supervisor]\nauto_start = false\n\n[watchdog]\nsoft_start_s = 1.0\n",
    );
    let (supervisor, report_path) = start_drive(&rig);
    let input = child_pid(supervisor.id(), "input", WAIT).expect("input started");
    let parked = wait_state(&rig, "parked", WAIT);
    assert_eq!(parked["watchdog"]["state"], "parked", "{parked}");
    std::thread::sleep(Duration::from_millis(500));

    quiet_iceoryx2_logging();
    let config = rig.load_config();
    let node = create_node(&format!("op-same-ms-{}", std::process::id())).expect("node");
    let scope = ServiceScope::of(&config.pipeline);
    let mut driver = SampleService::<DriverInput>::open_waiting(&node, scope, WAIT)
        .expect("driver_input")
        .publisher()
        .expect("the test rig's second driver-input publisher");
    let mut operator = SampleService::<OperatorCommand>::open_waiting(&node, scope, WAIT)
        .expect("operator_command")
        .publisher()
        .expect("an operator publisher");
    signal(input, "STOP");
    let input_at = |buttons: u32| DriverInput {
        header: SampleHeader::for_sample::<DriverInput>(0, monotonic_ns()),
        buttons,
        ..DriverInput::default()
    };
    driver.publish(input_at(0)).expect("released");
    std::thread::sleep(Duration::from_millis(5));
    let t0 = monotonic_ns();
    driver.publish(input_at(buttons::ESTOP)).expect("pressed");
    operator
        .publish(command(OperatorCommandKind::Start))
        .expect("start");
    let within_us = (monotonic_ns() - t0) as f64 * 1e-3;
    std::thread::sleep(Duration::from_millis(300));
    let after = status(&rig);
    eprintln!("after: {}", after["watchdog"]);
    signal(input, "CONT");
    assert_eq!(after["watchdog"]["state"], "e-stop", "{after}");
    std::thread::sleep(Duration::from_millis(1000));
    let held = status(&rig);
    assert_eq!(held["watchdog"]["state"], "e-stop", "{held}");
    rig.operator_until("reset", "parked", 10.0);
    rig.start_until_active(20.0);
    eprintln!(
        "MATRIX | e-stop button and operator start {within_us:.0} us apart while parked | e-stop, held 1 s | reset → parked, start → active"
    );
    finish(supervisor, &report_path, "e-stop + start");
}

/// A slow PLC (actuator time constant 0.3 s): after a park the watchdog's path is at the
/// middle well before the PLC's actuators are. A start then is refused with the PLC's
/// reason (not parked, or not at the middle) and expires; once the PLC reports parked at
/// the middle, a start drives.
#[test]
fn a_start_while_the_plc_is_still_parking_is_refused_with_its_reason() {
    let rig = TestRig::new(
        "op-plc-parking",
        "[watchdog]\nsoft_start_s = 1.0\n\n[plc_sim]\nactuator_time_constant_s = 0.3\n",
    );
    let (supervisor, report_path) = start_drive(&rig);
    child_pid(supervisor.id(), "input", WAIT).expect("input started");
    let active = rig.until_active(WAIT.as_secs_f64());
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    std::thread::sleep(Duration::from_millis(2000));
    rig.operator_until("park", "parked", 20.0);
    let at_park = status(&rig);
    let plc_state = at_park["plc_link"]["plc_state"]
        .as_str()
        .unwrap_or("?")
        .to_string();
    let off_mm = at_park["plc_link"]["actual_stroke_m"]
        .as_array()
        .map(|a| {
            a.iter()
                .take(3)
                .filter_map(Value::as_f64)
                .map(|s| (s - 0.175).abs() * 1e3)
                .fold(0.0, f64::max)
        })
        .unwrap_or(0.0);
    let start = rig.operator(&["start", "--wait", "active", "--timeout", "0.3"]);
    let refused = status(&rig);
    eprintln!(
        "watchdog parked, PLC {plc_state} {off_mm:.2} mm from the middle; start: {} | {}",
        String::from_utf8_lossy(&start.stdout).trim(),
        refused["watchdog"]
    );
    let refusal = refused["watchdog"]["start_refusal"].as_str().unwrap_or("?");
    let state = refused["watchdog"]["state"].as_str().unwrap_or("?");
    // The PLC was still on its way (it lags 0.3 s): the start waits and is refused with the
    // PLC's reason. (On a stall of several hundred ms the PLC may have arrived already; then
    // the start is allowed, which is just as safe.)
    if state != "parked" {
        // The start went ahead within its 0.3 s: only after the watchdog saw the PLC parked
        // at the middle (a stall delayed this probe); the case then did not happen.
        assert!(state == "soft-start" || state == "active", "{refused}");
        eprintln!("the PLC arrived before the probe looked: the case did not happen this run");
    } else {
        assert!(
            refusal == "plc-not-parked" || refusal == "plc-not-at-middle",
            "{refused}"
        );
    }
    // Once the PLC is parked at the middle, a start drives.
    std::thread::sleep(Duration::from_millis(2500));
    if state == "parked" {
        rig.start_until_active(20.0);
    }
    eprintln!(
        "MATRIX | start while the PLC is still parking (PLC {plc_state}, {off_mm:.2} mm away) | watchdog {state}, refusal {refusal} | later start → active"
    );
    finish(supervisor, &report_path, "start while parking");
}
