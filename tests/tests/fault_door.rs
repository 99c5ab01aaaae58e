//! The last door, over real processes: the watchdog or plc-udp killed mid-drive (the PLC
//! parks: told by plc-udp, or on its own comm timeout), and a second process that tries to
//! publish approved setpoints beside the watchdog (or actuator commands beside the IK).

mod link_support;

use std::time::Duration;

use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use efds_system_tests::{child_pid, read_json, TestRig};
use link_support::{
    assert_plc_parked_safely, load_config, print_matrix_row, signal, REACTION_MARGIN_S,
};
use shared_types::{ActuatorCommand, ApprovedSetpoint};

/// Start a supervisor for 30 s, wait for `victim` and the drive to be active (soft start
/// 3 s: 5 s after input started), SIGKILL it, and return the output and the report.
fn kill_mid_drive(rig: &TestRig, victim: &str) -> (std::process::Output, serde_json::Value) {
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "30",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    let pid = child_pid(supervisor.id(), victim, Duration::from_secs(20)).expect("victim started");
    child_pid(supervisor.id(), "input", Duration::from_secs(20)).expect("input started");
    std::thread::sleep(Duration::from_secs(5));
    signal(pid, "KILL");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    (output, read_json(&report_path))
}

fn assert_killed(report: &serde_json::Value, victim: &str) {
    let reason = report["stop_reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains(victim) && reason.contains("signal 9"),
        "{reason}"
    );
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    let entry = processes.iter().find(|p| p["name"] == victim).unwrap();
    assert_eq!(entry["exit"], "signal 9");
}

/// The watchdog killed: approved setpoints stop, plc-udp tells the PLC to park within its
/// silence limit (before the PLC's own comm timeout), and the PLC parks at the middle.
#[test]
fn killing_the_watchdog_makes_plc_udp_park_the_plc() {
    let rig = TestRig::new("door-watchdog", "");
    let config = load_config(&rig.config);
    let (output, report) = kill_mid_drive(&rig, "watchdog");
    eprintln!("plc-sim {}", report["plc"]);
    assert_killed(&report, "watchdog");
    print_matrix_row("watchdog SIGKILL", &report, None);
    // A machine stall longer than the PLC's comm timeout before the kill makes the PLC
    // park by itself while the watchdog still drives (which then faults, plc-fault): the
    // case's precondition is gone, and the safe outcome is that earlier park. Only then
    // is a comm-timeout park accepted; a watchdog killed while driving normally must be
    // answered by plc-udp's park.
    let spoiled = report["watchdog"]["last_transition_reason"] == "plc-fault"
        && report["plc"]["comm_timeouts"].as_u64() >= Some(1);
    if spoiled {
        eprintln!(
            "a machine stall timed the PLC out before the kill: its own park is the safe answer"
        );
        assert_plc_parked_safely(&config, &report, "comm-timeout");
        assert_eq!(output.status.code(), Some(1));
        return;
    }
    let parking = assert_plc_parked_safely(&config, &report, "park-command");
    print_matrix_row("watchdog SIGKILL", &report, Some(parking));
    let silence_s = f64::from(config.plc.park_after_silence_ms) * 1e-3;
    assert!(
        (silence_s - 0.002..=silence_s + REACTION_MARGIN_S).contains(&parking.reaction_s),
        "park {} s after the last setpoint, silence limit {silence_s} s",
        parking.reaction_s
    );
    assert_eq!(report["plc"]["comm_timeouts"].as_u64(), Some(0));
    assert_eq!(report["parked"], true);
    assert_eq!(output.status.code(), Some(1));
}

/// plc-udp killed: nothing reaches the PLC any more; it parks by itself on its comm
/// timeout. No one can confirm that to the supervisor, which reports not parked.
#[test]
fn killing_plc_udp_makes_the_plc_park_on_its_timeout() {
    let rig = TestRig::new("door-plc-udp", "[supervisor]\npark_timeout_s = 5.0\n");
    let config = load_config(&rig.config);
    let (output, report) = kill_mid_drive(&rig, "plc-udp");
    eprintln!("plc-sim {}\nwatchdog {}", report["plc"], report["watchdog"]);
    assert_killed(&report, "plc-udp");
    print_matrix_row("plc-udp SIGKILL", &report, None);
    let parking = assert_plc_parked_safely(&config, &report, "comm-timeout");
    print_matrix_row("plc-udp SIGKILL", &report, Some(parking));
    let timeout_s = f64::from(config.plc_sim.comm_timeout_ms) * 1e-3;
    assert!(
        (parking.reaction_s - timeout_s).abs() <= 0.0015,
        "parked {} s after the last datagram, timeout {timeout_s} s",
        parking.reaction_s
    );
    assert_eq!(report["plc"]["comm_timeouts"].as_u64(), Some(1));
    assert_eq!(report["parked"], false, "nobody could confirm parked");
    assert_eq!(output.status.code(), Some(1));
}

/// Safety has one door: while the watchdog runs, another process opens the approved
/// setpoint service (and receives the watchdog's setpoints from it), but cannot create a
/// publisher on it; the drive goes on undisturbed.
#[test]
fn a_second_process_cannot_publish_approved_setpoints() {
    let rig = TestRig::new("door-one-publisher", "");
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "5",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    child_pid(supervisor.id(), "input", Duration::from_secs(20)).expect("input started");
    std::thread::sleep(Duration::from_secs(1));
    quiet_iceoryx2_logging();
    let node = create_node(&format!("rogue-{}", std::process::id())).expect("node");
    let service =
        SampleService::<ApprovedSetpoint>::open_or_create(&node, &rig.prefix).expect("service");
    let subscriber = service.subscriber().expect("a monitor may subscribe");
    let mut received = 0;
    for _ in 0..200 {
        subscriber.wait(Duration::from_millis(5)).expect("wait");
        while let Ok(Some(sample)) = subscriber.receive() {
            assert_eq!(sample.actuator_count, 3);
            received += 1;
        }
        if received >= 10 {
            break;
        }
    }
    assert!(
        received >= 10,
        "the watchdog's setpoints reach this process"
    );
    let refused = service.publisher();
    let message = match &refused {
        Ok(_) => panic!("a second publisher of approved setpoints was created"),
        Err(err) => err.to_string(),
    };
    eprintln!("refused: {message}");
    assert!(message.contains("publisher"), "{message}");
    drop(refused);
    // On a production rig the IK's actuator commands admit one publisher too: no second
    // upstream beside the IK (the fault-injection tests need a test rig for theirs).
    let commands = SampleService::<ActuatorCommand>::open_or_create(&node, &rig.prefix)
        .expect("a monitor may open the actuator commands");
    match commands.publisher() {
        Ok(_) => panic!("a second publisher of actuator commands was created"),
        Err(err) => eprintln!("refused on actuator_command: {err}"),
    }
    drop(commands);
    drop(subscriber);
    drop(service);
    drop(node);
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    print_matrix_row("second approved-setpoint publisher", &report, None);
    assert_eq!(report["plc"]["violations"].as_u64(), Some(0));
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
