//! The four-post rig end to end: `supervisor` with `config/rigs/post4.toml` runs the whole
//! chain (the IK stage through the car's inverse comfort model) on plc-sim's simulated rig
//! (four hydraulic posts with the car on them), the independent judge sees no violation,
//! the car's body moved on the posts, and the rig parks at mid-stroke.

use efds_system_tests::{read_json, report_shows_a_stall, TestRig};

#[test]
fn the_four_post_rig_runs_end_to_end_without_a_violation() {
    let rig_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/rigs/post4.toml");
    let text = std::fs::read_to_string(rig_file).expect("config/rigs/post4.toml");
    let rig = TestRig::new("post4", &text);
    let report_path = rig.path("report.json");
    let output = rig.supervisor(&[
        "--duration",
        "15",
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
        assert_eq!(
            report["watchdog"]["final_state"], "parked",
            "{}",
            report["watchdog"]
        );
        // Every command the IK stage sent passed the watchdog: the pose it reports is the
        // one its posts make, the posts within their stroke and speed.
        let faults = report["watchdog"]["faults"]
            .as_object()
            .cloned()
            .unwrap_or_default();
        for (kind, count) in &faults {
            assert_eq!(count.as_u64(), Some(0), "watchdog fault {kind}: {faults:?}");
        }
    }

    // The independent judge saw four posts and not a single violation, by its own
    // four-post kinematics for tilt and tilt rate.
    let plc = &report["plc"];
    assert_eq!(plc["actuator_count"], 4, "{plc}");
    assert!(
        plc["datagrams_received"].as_u64().unwrap_or(0) >= 10_000,
        "{plc}"
    );
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}");
    // The posts parked at mid-stroke (within the rig file's parked tolerance).
    let tolerance_m = rig.load_config().plc_sim.parked_tolerance_m;
    assert_eq!(plc["final_state"], "parked", "{plc}");
    let strokes = plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(strokes.len(), 4, "{plc}");
    for stroke in strokes {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!(
            (stroke - 0.125).abs() <= tolerance_m,
            "final stroke {stroke}"
        );
    }
    assert_eq!(report["parked"], true);
    // The car on the posts moved (the default drive brakes and steers: the MCA pitches
    // the body by degrees), and no post went beyond its 0.21 m/s or its stroke.
    let moved = &plc["post4_rig"];
    let pitch_deg = moved["max_body_pitch_rad"]
        .as_f64()
        .unwrap_or(0.0)
        .to_degrees();
    assert!(pitch_deg > 0.2, "the car hardly moved: {moved}");
    assert!(pitch_deg < 5.0, "{moved}");
    let post_speed = moved["max_post_speed_m_s"].as_f64().unwrap_or(f64::NAN);
    assert!(post_speed < 0.21, "{moved}");
    let offset = moved["max_post_offset_m"].as_f64().unwrap_or(f64::NAN);
    assert!(offset < 0.125, "{moved}");
}
