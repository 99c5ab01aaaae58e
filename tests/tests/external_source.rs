//! `[vehicle] source = "external"` over real processes: python/examples/vehicle_model.py
//! publishes `VehicleMotion` at 1 kHz through iceoryx2's Python binding, the vehicle stage
//! relays it, and the platform follows; killing the Python process makes the watchdog
//! park (`stale`) with zero violations at plc-sim.
//!
//! Skipped, with a message, when `python3` (or `$EFDS_PYTHON`) cannot `import iceoryx2`
//! (`pip install iceoryx2==0.10.0`; .ci/run installs it).

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use efds_system_tests::{
    child_pid, drive_slot, finish_watch, monotonic_ns, park_time_bound_s, read_json, signal,
    TestRig,
};
use shared_types::{PlatformPose, VehicleMotion};

/// No auto start (the external process must publish first), a short soft start.
const EXTRA: &str = "[vehicle]\nsource = \"external\"\n\n[supervisor]\nauto_start = false\n\n[watchdog]\nsoft_start_s = 1.0\n";

/// The relay's stale limit plus the watchdog's `park_after_stale_ms` (defaults), s.
const DETECT_LIMIT_S: f64 = 0.020 + 0.050;

/// Scheduling allowance on top of that (a loaded two-core machine), s.
const DETECT_MARGIN_S: f64 = 0.2;

/// A Python 3 that can import iceoryx2, or why not.
fn python_with_iceoryx2() -> Result<String, String> {
    let python = std::env::var("EFDS_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&python)
        .args(["-c", "import iceoryx2"])
        .output()
    {
        Ok(output) if output.status.success() => Ok(python),
        Ok(output) => Err(format!(
            "`{python} -c 'import iceoryx2'` failed (pip install iceoryx2==0.10.0): {}",
            String::from_utf8_lossy(&output.stderr).trim()
        )),
        Err(err) => Err(format!("cannot run `{python}`: {err}")),
    }
}

/// What the test saw of the relayed motion and the MCA's answer.
#[derive(Debug, Default)]
struct Seen {
    motions: u64,
    ticks_not_increasing: u64,
    last_tick: u64,
    standstill_seen: bool,
    /// Time of the first relayed sample with f_x < −2.5 m/s² (braking), monotonic ns.
    braking_since_ns: Option<u64>,
    /// The MCA pitch when the relayed motion began to brake, rad.
    pitch_at_braking_start_rad: Option<f64>,
    /// The largest MCA pitch while the relayed motion was braking, rad.
    pitch_max_braking_rad: f64,
    /// The largest MCA roll while the relayed motion was turning left, rad.
    roll_max_turning_rad: f64,
    /// The smallest MCA pitch while the relayed motion was accelerating, rad.
    pitch_min_accelerating_rad: f64,
    last: Option<VehicleMotion>,
}

#[test]
fn an_external_python_vehicle_drives_the_platform_and_its_death_parks_it() {
    let python = match python_with_iceoryx2() {
        Ok(python) => python,
        Err(why) => {
            eprintln!("skipped: {why}");
            return;
        }
    };
    let _slot = drive_slot();
    let rig = TestRig::new("external", EXTRA);
    let config = rig.load_config();
    let report_path = rig.path("report.json");
    let report_arg = report_path.to_string_lossy().into_owned();
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate is in the workspace");
    let supervisor =
        rig.spawn_supervisor(&["--duration", "90", "--quiet", "--report", &report_arg]);
    child_pid(supervisor.id(), "vehicle", Duration::from_secs(20)).expect("vehicle started");

    // The test's own view: the relayed motion and the MCA's pose, polled.
    quiet_iceoryx2_logging();
    let node = create_node(&format!("external-test-{}", std::process::id())).unwrap();
    let motions =
        SampleService::<VehicleMotion>::open_waiting(&node, &rig.prefix, Duration::from_secs(20))
            .unwrap()
            .passive_subscriber()
            .unwrap();
    let poses =
        SampleService::<PlatformPose>::open_waiting(&node, &rig.prefix, Duration::from_secs(20))
            .unwrap()
            .passive_subscriber()
            .unwrap();

    let mut model = Command::new(&python)
        .arg(repo.join("python/examples/vehicle_model.py"))
        .args(["--prefix", &rig.prefix, "--duration", "60", "--quiet"])
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the Python vehicle model starts");

    let mut seen = Seen::default();
    let poll = |seen: &mut Seen| {
        while let Some(motion) = motions.receive().unwrap() {
            seen.motions += 1;
            if motion.header.tick <= seen.last_tick {
                seen.ticks_not_increasing += 1;
            }
            seen.last_tick = motion.header.tick;
            seen.standstill_seen |= motion.standstill == 1;
            if motion.specific_force_head_m_s2[0] < -2.5 && seen.braking_since_ns.is_none() {
                seen.braking_since_ns = Some(monotonic_ns());
            }
            seen.last = Some(motion);
        }
        while let Some(pose) = poses.receive().unwrap() {
            let Some(motion) = seen.last else { continue };
            let f = motion.specific_force_head_m_s2;
            if f[0] < -2.5 {
                let pitch = pose.pose.pitch_rad;
                seen.pitch_at_braking_start_rad.get_or_insert(pitch);
                seen.pitch_max_braking_rad = seen.pitch_max_braking_rad.max(pitch);
            }
            if f[0] > 1.5 {
                seen.pitch_min_accelerating_rad =
                    seen.pitch_min_accelerating_rad.min(pose.pose.pitch_rad);
            }
            if f[1] > 1.5 {
                seen.roll_max_turning_rad = seen.roll_max_turning_rad.max(pose.pose.roll_rad);
            }
        }
    };

    // The relay runs as soon as the Python process publishes (its 2 s stand-still).
    let deadline = Instant::now() + Duration::from_secs(20);
    while seen.motions < 100 {
        assert!(
            Instant::now() < deadline,
            "no relayed motion within 20 s ({} samples)",
            seen.motions
        );
        std::thread::sleep(Duration::from_millis(2));
        poll(&mut seen);
    }
    assert!(seen.standstill_seen, "the manoeuvre starts standing still");
    let first = seen.last.expect("a motion");
    assert!(
        (first.specific_force_head_m_s2[2] - 9.81).abs() < 0.05,
        "{first:?}"
    );
    rig.start_until_active(20.0);

    // Follow the manoeuvre until it has been braking for 1.5 s (Python time ~12.8 s): the
    // tilt coordination is low-passed and rate-limited, and the pitch the acceleration left
    // washes out slowly, so the pitch turns positive about 1 s into the braking (replay
    // --motion of the same manoeuvre: −0.006 rad at its start, +0.010 rad 1.5 s later).
    let deadline = Instant::now() + Duration::from_secs(40);
    while seen
        .braking_since_ns
        .is_none_or(|t| monotonic_ns().saturating_sub(t) < 1_500_000_000)
    {
        assert!(
            Instant::now() < deadline,
            "the relayed motion never braked: {seen:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
        poll(&mut seen);
    }
    eprintln!("external: seen {seen:?}");
    // The platform follows the Python car: nose down under braking, right side down in
    // the left turn (docs/motion-cueing.md, sign), nose up while accelerating.
    let pitch_rise_rad =
        seen.pitch_max_braking_rad - seen.pitch_at_braking_start_rad.unwrap_or(f64::NAN);
    assert!(pitch_rise_rad > 0.005, "{seen:?}");
    assert!(seen.pitch_max_braking_rad > 0.002, "{seen:?}");
    assert!(seen.roll_max_turning_rad > 0.005, "{seen:?}");
    assert!(seen.pitch_min_accelerating_rad < -0.005, "{seen:?}");
    assert_eq!(seen.ticks_not_increasing, 0, "{seen:?}");

    // Kill the Python process while the platform is pitched: the relay goes silent, the
    // watchdog faults on the stale chain and parks.
    let watch = rig.spawn_watch(15.0);
    let t_kill_ns = monotonic_ns();
    signal(model.id(), "KILL");
    let _ = model.wait();
    let watch = finish_watch(watch);
    std::thread::sleep(Duration::from_millis(200));
    signal(supervisor.id(), "INT");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut model_stderr = String::new();
    if let Some(mut err) = model.stderr.take() {
        let _ = err.read_to_string(&mut model_stderr);
    }
    eprintln!("external: watch {watch}");
    let report = read_json(&report_path);

    // Safe in every outcome: no violation, parked at the middle.
    let plc = &report["plc"];
    assert_eq!(plc["violations"].as_u64(), Some(0), "{plc}\n{stderr}");
    assert_eq!(plc["final_state"], "parked", "{plc}");
    for stroke in plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default()
    {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!((stroke - 0.175).abs() < 1e-4, "final stroke {stroke}");
    }
    assert_eq!(report["parked"], true, "{report}");
    let received = plc["datagrams_received"].as_u64().unwrap_or(0);
    assert!(received >= 5000, "plc-sim received {received} datagrams");
    let commands = report["watchdog"]["commands_received"]
        .as_u64()
        .unwrap_or(0);
    assert!(commands >= 5000, "watchdog received {commands} commands");

    // A machine stall longer than the PLC's comm timeout answers first with plc-fault
    // (accepted only with plc-sim's own count of the timeout, as in fault_model.rs).
    let fault = &watch["fault"];
    let stalled = fault["reason"] == "plc-fault" && plc["comm_timeouts"].as_u64() >= Some(1);
    if stalled {
        eprintln!("external: a machine stall timed the PLC out first: plc-fault");
    } else {
        assert_eq!(fault["state"], "fault", "{watch}\n{stderr}");
        assert_eq!(fault["fault_limit"], "stale", "{watch}");
        assert_eq!(fault["reason"], "stale-input", "{watch}");
        let t_fault_ns = watch["t_fault_ns"].as_u64().unwrap_or(0);
        let detect_s = t_fault_ns.saturating_sub(t_kill_ns) as f64 * 1e-9;
        assert!(
            t_fault_ns >= t_kill_ns && detect_s <= DETECT_LIMIT_S + DETECT_MARGIN_S,
            "fault {detect_s} s after the kill (limit {DETECT_LIMIT_S} s + {DETECT_MARGIN_S} s): {watch}"
        );
        let distance_m = watch["distance_at_fault_m"].as_f64().unwrap_or(f64::NAN);
        let speed_m_s = watch["speed_at_fault_m_s"].as_f64().unwrap_or(f64::NAN);
        let path_s = watch["path_time_to_park_s"].as_f64().unwrap_or(f64::NAN);
        let bound_s = park_time_bound_s(&config, distance_m, speed_m_s);
        assert!(
            path_s <= bound_s,
            "parked in {path_s} s of path time from {distance_m} m; bound {bound_s} s: {watch}"
        );
        eprintln!(
            "external: killed the Python vehicle: fault (stale) {:.1} ms later, from {:.1} mm, parked in {path_s:.3} s path time (bound {bound_s:.3} s)",
            detect_s * 1e3,
            distance_m * 1e3
        );
    }
    // The run is not clean (the latched fault) but stopped in order, every process ok.
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert_eq!(report["stop_reason"], "SIGINT/SIGTERM", "{report}");
    for process in report["processes"].as_array().cloned().unwrap_or_default() {
        assert_eq!(process["exit"], "ok", "{process}");
    }
    // The relay said why it stopped.
    assert!(
        stderr.contains("vehicle: relaying the external motion"),
        "{stderr}"
    );
    assert!(
        stderr.contains("nothing relayed, the watchdog will park"),
        "{stderr}"
    );
    assert!(
        model_stderr.contains("vehicle_model: publishing efds::VehicleMotion.v3"),
        "{model_stderr}"
    );
}
