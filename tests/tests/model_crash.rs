//! A crash of a model process never moves the platform wrongly: SIGKILL the MCA while the
//! platform is active; the watchdog parks it, the PLC simulator sees no violation, and the
//! supervisor reports the dead process and fails the run.

use std::time::Duration;

use efds_system_tests::{child_pid, read_json, TestRig};

#[test]
fn killing_the_mca_mid_drive_parks_the_platform_without_a_violation() {
    let rig = TestRig::new("crash", "");
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "30",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    let mca = child_pid(supervisor.id(), "mca", Duration::from_secs(20)).expect("mca started");
    // Soft start lasts 3 s: kill at about 5 s, while active.
    std::thread::sleep(Duration::from_secs(5));
    let killed = std::process::Command::new("kill")
        .args(["-KILL", &mca.to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(1),
        "a dead process fails the run\n{stderr}"
    );

    let report = read_json(&report_path);
    let reason = report["stop_reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains("mca") && reason.contains("signal 9"),
        "{reason}"
    );
    let plc = &report["plc"];
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}");
    assert_eq!(plc["final_state"], "parked", "{plc}");
    for stroke in plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default()
    {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!((stroke - 0.175).abs() < 1e-4, "final stroke {stroke}");
    }
    assert_eq!(report["parked"], true);
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    let mca_entry = processes
        .iter()
        .find(|p| p["name"] == "mca")
        .expect("mca in report");
    assert_eq!(mca_entry["exit"], "signal 9");
    // It stopped well before the 30 s duration: parked, then stopped.
    let run_s = report["duration_s"].as_f64().unwrap_or(f64::NAN);
    assert!(run_s < 15.0, "ran {run_s} s");
}
