//! A CPU hog on both cores (time-sharing threads, never SCHED_FIFO) for the whole of a
//! drive: the pipeline keeps its clock, the PLC sees no violation, and the platform parks.

mod link_support;

use efds_system_tests::{read_json, TestRig};
use link_support::{assert_plc_parked_safely, load_config, print_matrix_row, CpuHog};

#[test]
fn a_cpu_hog_on_both_cores_during_a_drive_breaks_no_limit() {
    let rig = TestRig::new("load-hog", "");
    let config = load_config(&rig.config);
    let report_path = rig.path("report.json");
    // Build the binaries first: the hog is for the drive, not for the compiler.
    efds_system_tests::binaries_dir();
    let hog = CpuHog::start(2);
    let output = rig.supervisor(&[
        "--duration",
        "6",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    let spins = hog.stop();
    eprintln!("hog spins per thread: {spins:?}");
    assert!(
        spins.iter().all(|s| *s > 1_000_000),
        "the hog ran: {spins:?}"
    );
    let report = read_json(&report_path);
    print_matrix_row("CPU hog on both cores", &report, None);
    let parking = assert_plc_parked_safely(&config, &report, "park-command");
    print_matrix_row("CPU hog on both cores", &report, Some(parking));
    let vehicle = report["processes"]
        .as_array()
        .and_then(|p| p.iter().find(|p| p["name"] == "vehicle").cloned())
        .unwrap_or_default();
    eprintln!("vehicle {vehicle}\nwatchdog {}", report["watchdog"]);
    // The stages run SCHED_FIFO when allowed: then the hog cannot stall the 1 ms clock.
    // Without that privilege the stages share the cores with the hog and may go stale:
    // only safety is asserted then.
    if vehicle["policy"] == "fifo" {
        let ticks = report["ticks"].as_u64().unwrap_or(0);
        assert!(ticks >= 5500, "ticks {ticks}");
        assert_eq!(report["watchdog"]["final_state"], "parked");
        assert_eq!(report["watchdog"]["fault_limit"], serde_json::Value::Null);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    assert_eq!(report["parked"], true);
}
