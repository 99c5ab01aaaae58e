//! The whole pipeline over real processes: supervisor, six stages and plc-sim.

use efds_system_tests::{read_json, report_shows_a_stall, TestRig};

#[test]
fn supervisor_runs_the_pipeline_parks_and_reports() {
    let rig = TestRig::new("e2e", "");
    let report_path = rig.path("report.json");
    let output = rig.supervisor(&[
        "--duration",
        "6",
        "--report",
        report_path.to_str().unwrap_or_default(),
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let report = read_json(&report_path);
    // This shared VM sometimes stalls as a whole for 100 ms and more; then the PLC
    // simulator parks on its communication timeout and the watchdog latches a fault (by
    // design). Such a run must still be safe (checked below) but cannot be clean: it is
    // accepted only with the evidence of the stall in the vehicle's own timer.
    let machine_stalled = report_shows_a_stall(&report);
    if !machine_stalled {
        assert!(
            output.status.success(),
            "supervisor failed\nstdout:\n{stdout}\nstderr:\n{stderr}"
        );
    }

    // Every stage ran as its own process, and every process ended cleanly.
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    let names: Vec<&str> = processes
        .iter()
        .filter_map(|p| p["name"].as_str())
        .collect();
    for name in [
        "input",
        "vehicle",
        "mca",
        "ik",
        "watchdog",
        "plc-udp",
        "plc-sim",
        "supervisor",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    let mut pids: Vec<u64> = processes.iter().filter_map(|p| p["pid"].as_u64()).collect();
    pids.sort_unstable();
    pids.dedup();
    assert_eq!(pids.len(), processes.len(), "each process has its own pid");
    for process in &processes {
        assert_eq!(process["exit"], "ok", "{process}");
    }

    // The vehicle clock ran at 1 kHz (6 s of run plus start-up: at least 5500 ticks).
    let ticks = report["ticks"].as_u64().unwrap_or(0);
    assert!(ticks >= 5500, "ticks {ticks}");

    // The independent judge saw a datagram stream without a single violation, and the
    // platform parked at the middle.
    let plc = &report["plc"];
    let received = plc["datagrams_received"].as_u64().unwrap_or(0);
    assert!(received >= 5000, "plc-sim received {received} datagrams");
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}");
    assert_eq!(plc["final_state"], "parked", "{plc}");
    let strokes = plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(strokes.len(), 3, "{plc}");
    for stroke in strokes {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!((stroke - 0.175).abs() < 1e-4, "final stroke {stroke}");
    }
    if !machine_stalled {
        assert_eq!(
            report["watchdog"]["final_state"], "parked",
            "{}",
            report["watchdog"]
        );
        assert_eq!(report["plc_link"]["setpoints_rejected"].as_u64(), Some(0));
    }
    assert_eq!(report["parked"], true);

    // The platform really moved while active: the watchdog accepted commands.
    let commands = report["watchdog"]["commands_received"]
        .as_u64()
        .unwrap_or(0);
    assert!(commands >= 5000, "watchdog received {commands} commands");
}
