//! Fault injection into the model processes (vehicle, mca, ik) over real processes:
//! supervisor + pipeline + plc-sim, each drive with its own prefix and ports.
//!
//! Every case asserts: zero violations at plc-sim over the whole drive, the watchdog's
//! state and fault kind, parked at the middle (the PLC's own report of its strokes)
//! within the time the watchdog's speed/acceleration/jerk limits allow from where the
//! path was at the fault ([`park_time_bound_s`], margin [`PARK_MARGIN_S`]), and the
//! fault in the supervisor's JSON report. Each case prints a `matrix:` line with its
//! real numbers. Several cases share one drive, each answered by a fault, an operator
//! reset and an operator start (`efds-operator`).

use std::time::Duration;

use efds_system_tests::{
    child_pid, drive_slot, finish_watch, monotonic_ns, park_time_bound_s, read_json, signal,
    stalled_out, TestRig, PARK_MARGIN_S, STALL_RETRIES,
};
use serde_json::Value;

/// A short soft start keeps the drives short.
/// A 1 s soft start; a heartbeat timeout of 3 s, so that a real stage a replacing publisher
/// keeps stopped for up to a second (the drift) is not taken for a hung one.
const EXTRA: &str = "[watchdog]\nsoft_start_s = 1.0\n\n[supervisor]\nheartbeat_timeout_s = 3.0\n";

/// Scheduling allowance on top of the watchdog's own detection time, s (a loaded
/// two-core machine; the supervisor polls every 20 ms).
const DETECT_MARGIN_S: f64 = 0.2;

/// The checks on one case's watch; returns the watch for the matrix line.
fn check_case(
    rig: &TestRig,
    case: &str,
    watch: &Value,
    t_inject_ns: u64,
    expected_states: &[&str],
    expected_kinds: &[&str],
    detect_limit_s: f64,
) {
    let config = rig.load_config();
    let fault = &watch["fault"];
    let state = fault["state"].as_str().unwrap_or("?");
    assert!(
        expected_states.contains(&state),
        "{case}: watchdog went to {state}, expected {expected_states:?}: {watch}"
    );
    if state == "fault" {
        let kind = fault["fault_limit"].as_str().unwrap_or("-");
        assert!(
            expected_kinds.contains(&kind),
            "{case}: fault kind {kind}, expected {expected_kinds:?}: {watch}"
        );
    }
    let t_fault_ns = watch["t_fault_ns"].as_u64().unwrap_or(0);
    let detect_s = t_fault_ns.saturating_sub(t_inject_ns) as f64 * 1e-9;
    assert!(
        t_fault_ns >= t_inject_ns && detect_s <= detect_limit_s + DETECT_MARGIN_S,
        "{case}: fault {detect_s} s after the injection (limit {detect_limit_s} s + {DETECT_MARGIN_S} s): {watch}"
    );
    let distance_m = watch["distance_at_fault_m"].as_f64().unwrap_or(f64::NAN);
    let speed_m_s = watch["speed_at_fault_m_s"].as_f64().unwrap_or(f64::NAN);
    let park_s = watch["time_to_park_s"].as_f64().unwrap_or(f64::NAN);
    // The bound is in the watchdog path's time, which the watchdog publishes: without
    // upstream commands it steps on its own ~1 ms clock, which on this machine comes
    // every few ms, and its path never catches up more than a few periods after a stall,
    // so its parking can take longer in wall time than in path time.
    let path_s = watch["path_time_to_park_s"].as_f64().unwrap_or(f64::NAN);
    let bound_s = park_time_bound_s(&config, distance_m, speed_m_s);
    assert!(
        path_s <= bound_s,
        "{case}: parked in {path_s} s of path time ({park_s} s wall) from {distance_m} m at {speed_m_s} m/s; bound {bound_s} s: {watch}"
    );
    let strokes = watch["plc_parked"]["actual_stroke_m"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let middle = config.platform.stroke_middle_m();
    for s in strokes.iter().take(3) {
        let s = s.as_f64().unwrap_or(f64::NAN);
        assert!((s - middle).abs() <= 1e-4, "{case}: PLC stroke {s}");
    }
    eprintln!(
        "matrix: {case} | watchdog {state} ({}, kind {}) | detected {:.1} ms | from {:.1} mm at {:.3} m/s | parked in {:.3} s path time, {:.3} s wall (bound {:.3} s incl. {PARK_MARGIN_S} s margin)",
        fault["reason"].as_str().unwrap_or("?"),
        fault["fault_limit"].as_str().unwrap_or("-"),
        detect_s * 1e3,
        distance_m * 1e3,
        speed_m_s,
        path_s,
        park_s,
        bound_s
    );
}

/// The checks on the supervisor's report every drive shares.
fn check_report(case: &str, report: &Value) {
    let plc = &report["plc"];
    assert_eq!(plc["violations"].as_u64(), Some(0), "{case}: {plc}");
    assert_eq!(plc["final_state"], "parked", "{case}: {plc}");
    for stroke in plc["final_strokes_m"]
        .as_array()
        .cloned()
        .unwrap_or_default()
    {
        let stroke = stroke.as_f64().unwrap_or(f64::NAN);
        assert!(
            (stroke - 0.175).abs() < 1e-4,
            "{case}: final stroke {stroke}"
        );
    }
    assert_eq!(report["parked"], true, "{case}");
    eprintln!(
        "matrix: {case} | drive: plc-sim {} datagrams, {} violations | watchdog final {} ({}, kind {}) | faults {} | stop: {}",
        plc["datagrams_received"],
        plc["violations"],
        report["watchdog"]["final_state"],
        report["watchdog"]["last_transition_reason"],
        report["watchdog"]["fault_limit"],
        nonzero(&report["watchdog"]["faults"]),
        report["stop_reason"]
    );
}

fn nonzero(counts: &Value) -> String {
    counts
        .as_object()
        .map(|m| {
            m.iter()
                .filter(|(_, v)| v.as_u64().unwrap_or(0) > 0)
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_default()
}

fn report_arg(rig: &TestRig) -> String {
    rig.path("report.json").to_string_lossy().into_owned()
}

fn sigkill_parks(process: &str) {
    let _slot = drive_slot();
    let rig = TestRig::new(&format!("kill-{process}"), EXTRA);
    let config = rig.load_config();
    let report_path = report_arg(&rig);
    let supervisor =
        rig.spawn_supervisor(&["--duration", "60", "--quiet", "--report", &report_path]);
    let pid = child_pid(supervisor.id(), process, Duration::from_secs(20)).expect("started");
    rig.start_until_active(20.0);
    let watch = rig.spawn_watch(15.0);
    std::thread::sleep(Duration::from_millis(300));
    let t_inject_ns = monotonic_ns();
    signal(pid, "KILL");
    let watch = finish_watch(watch);
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(1),
        "a dead process fails the run\n{stderr}"
    );
    let report = read_json(std::path::Path::new(&report_path));
    // A machine stall longer than the PLC's comm timeout (100 ms; seen with two busy
    // threads on this VM) makes the PLC park by itself, and the watchdog answers with
    // plc-fault before the kill's own answer: a safe outcome of its own, accepted only
    // when plc-sim itself counted the timeout. The rest (zero violations, parked at the
    // middle, the stop reason) must hold either way.
    let stalled = watch["fault"]["reason"] == "plc-fault"
        && report["plc"]["comm_timeouts"].as_u64() >= Some(1);
    if stalled {
        eprintln!("SIGKILL {process}: a machine stall timed the PLC out first: plc-fault");
    } else {
        // The supervisor sees the death within its 20 ms poll and orders park; if the
        // watchdog's 50 ms freshness limit passes first, it faults on the stale input.
        check_case(
            &rig,
            &format!("SIGKILL {process}"),
            &watch,
            t_inject_ns,
            &["parking", "fault"],
            &["stale"],
            config.watchdog.park_after_stale_ms * 1e-3,
        );
    }
    let reason = report["stop_reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains(process) && reason.contains("signal 9"),
        "{reason}"
    );
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    let entry = processes
        .iter()
        .find(|p| p["name"] == process)
        .expect("in report");
    assert_eq!(entry["exit"], "signal 9");
    check_report(&format!("SIGKILL {process}"), &report);
}

#[test]
fn sigkill_of_the_vehicle_parks_without_a_violation() {
    sigkill_parks("vehicle");
}

#[test]
fn sigkill_of_the_mca_parks_without_a_violation() {
    sigkill_parks("mca");
}

#[test]
fn sigkill_of_the_ik_parks_without_a_violation() {
    sigkill_parks("ik");
}

/// Answer a latched fault: reset (to parked at the middle), start (soft start to active).
fn reset_and_start(rig: &TestRig) {
    rig.wait_fault_park(20.0);
    rig.operator_until("reset", "parked", 10.0);
    rig.start_until_active(15.0);
}

#[test]
fn sigstop_longer_than_the_stale_limit_faults_parks_and_recovers_on_operator_commands() {
    let _slot = drive_slot();
    let rig = TestRig::new("stop", EXTRA);
    let config = rig.load_config();
    let report_path = report_arg(&rig);
    let mut supervisor =
        rig.spawn_supervisor(&["--duration", "120", "--quiet", "--report", &report_path]);
    // 300 ms: six times the 50 ms freshness limit, well below the 1 s heartbeat timeout.
    let stopped_for = Duration::from_millis(300);
    for process in ["vehicle", "mca", "ik"] {
        let pid = child_pid(supervisor.id(), process, Duration::from_secs(20)).expect("started");
        rig.start_until_active(20.0);
        let watch = rig.spawn_watch(15.0);
        std::thread::sleep(Duration::from_millis(300));
        let t_inject_ns = monotonic_ns();
        signal(pid, "STOP");
        std::thread::sleep(stopped_for);
        signal(pid, "CONT");
        let watch = finish_watch(watch);
        check_case(
            &rig,
            &format!("SIGSTOP {process} 300 ms"),
            &watch,
            t_inject_ns,
            &["fault"],
            &["stale"],
            config.watchdog.park_after_stale_ms * 1e-3,
        );
        assert_eq!(watch["fault"]["reason"], "stale-input", "{watch}");
        // Latched: still in fault although the process runs again.
        let status = rig.operator(&["status"]);
        let status: Value = serde_json::from_slice(&status.stdout).unwrap_or(Value::Null);
        assert_eq!(status["watchdog"]["state"], "fault", "{status}");
        reset_and_start(&rig);
    }
    signal(supervisor.id(), "TERM");
    let status = supervisor.wait().expect("supervisor ends");
    let report = read_json(std::path::Path::new(&report_path));
    assert!(
        status.success(),
        "an ordered stop after recovery is clean; not clean: {}\n{report}",
        report["problems"]
    );
    assert!(
        report["watchdog"]["faults"]["stale"].as_u64().unwrap_or(0) >= 3,
        "{}",
        report["watchdog"]
    );
    check_report("SIGSTOP vehicle, mca, ik", &report);
}

/// Periodic starvation of the watchdog with a dead upstream: the vehicle is stopped, and
/// the watchdog itself is stopped for 11–49 ms again and again with 2 ms to run in
/// between (every stall longer than the 10 ms freshness limit). It forgives its own stall
/// once, not every time: it still faults within park-after-stale plus one stall (and the
/// scheduling margin), and parks at the middle with zero violations. (A stall can also let
/// plc-udp park the PLC on the silence first, and the watchdog then faults on the PLC not
/// following: just as safe, also accepted.)
#[test]
fn periodic_starvation_of_the_watchdog_with_a_dead_upstream_still_faults() {
    let _slot = drive_slot();
    let rig = TestRig::new("starve-watchdog", EXTRA);
    let config = rig.load_config();
    let report_path = report_arg(&rig);
    let mut supervisor =
        rig.spawn_supervisor(&["--duration", "120", "--quiet", "--report", &report_path]);
    let vehicle = child_pid(supervisor.id(), "vehicle", Duration::from_secs(20)).expect("started");
    let watchdog =
        child_pid(supervisor.id(), "watchdog", Duration::from_secs(20)).expect("started");
    rig.start_until_active(20.0);
    let watch = rig.spawn_watch(15.0);
    std::thread::sleep(Duration::from_millis(300));
    let t_inject_ns = monotonic_ns();
    signal(vehicle, "STOP");
    let stalls_ms = [37_u64, 11, 49, 23, 41, 17, 29, 45, 13, 33];
    let mut starved_ms = 0;
    for stall in stalls_ms.iter().cycle().take(20) {
        signal(watchdog, "STOP");
        std::thread::sleep(Duration::from_millis(*stall));
        signal(watchdog, "CONT");
        std::thread::sleep(Duration::from_millis(2));
        starved_ms += stall + 2;
    }
    signal(vehicle, "CONT");
    let watch = finish_watch(watch);
    // Within park-after-stale, plus the first stall (forgiven), plus one more stall.
    let limit_s = config.watchdog.park_after_stale_ms * 1e-3 + 2.0 * 0.049 + 0.002;
    check_case(
        &rig,
        &format!("watchdog starved 11-49 ms x20 ({starved_ms} ms), vehicle stopped"),
        &watch,
        t_inject_ns,
        &["fault"],
        &["stale", "-"],
        limit_s,
    );
    let reason = watch["fault"]["reason"].as_str().unwrap_or("-");
    assert!(reason == "stale-input" || reason == "plc-fault", "{watch}");
    rig.wait_fault_park(20.0);
    rig.operator_until("reset", "parked", 10.0);
    signal(supervisor.id(), "TERM");
    let _ = supervisor.wait();
    let report = read_json(std::path::Path::new(&report_path));
    check_report("watchdog starved", &report);
}

/// One buggy-upstream drive: each gross corruption is answered by a fault of the
/// expected kind and a reset + start; the mild ones (stale, backwards) are refused and
/// counted while the real stream keeps the platform active.
fn buggy_upstream(service: &str, replace: Option<&str>, gross: &[(&str, &[&str], u32)]) {
    let _slot = drive_slot();
    let rig = TestRig::with_fault_injection(&format!("bug-{service}"), EXTRA);
    let config = rig.load_config();
    let report_path = report_arg(&rig);
    let mut supervisor =
        rig.spawn_supervisor(&["--duration", "180", "--quiet", "--report", &report_path]);
    let replaced =
        replace.map(|p| child_pid(supervisor.id(), p, Duration::from_secs(20)).expect("started"));
    for (fault, kinds, count) in gross {
        let count = *count;
        // A machine stall that makes the PLC time out during the round (the watchdog
        // latches plc-fault before or instead of the injected fault's kind: safe, but not
        // this round's point) spoils it: then the round runs again.
        let mut attempt = 0;
        let (watch, t_inject_ns) = loop {
            rig.start_until_active(20.0);
            let watch = rig.spawn_watch(15.0);
            std::thread::sleep(Duration::from_millis(200));
            let sent = rig.fault_publisher(service, fault, count, replaced);
            let t_inject_ns = sent["t_first_ns"].as_u64().unwrap_or(0);
            let watch = finish_watch(watch);
            attempt += 1;
            let status = rig.status();
            if watch["fault"]["reason"] == "plc-fault"
                && stalled_out(&status)
                && attempt <= STALL_RETRIES
            {
                rig.recover_from_stall(&status);
                continue;
            }
            break (watch, t_inject_ns);
        };
        // Gross breaches fault at the first bad command; mild ones that persist after
        // `persistent_breach_commands` commands (1 ms each).
        let persistent_s = f64::from(config.watchdog.persistent_breach_commands) * 1e-3;
        // A drift breaches only when it has crept past the limit: within the injection.
        let detect_limit_s = if *fault == "drift-tilt" || *fault == "cruise" {
            f64::from(count) * 1e-3
        } else {
            persistent_s
        };
        check_case(
            &rig,
            &format!(
                "{service} {}: {fault} x{count}",
                if replace.is_some() {
                    "replaced"
                } else {
                    "extra publisher"
                }
            ),
            &watch,
            t_inject_ns,
            &["fault"],
            kinds,
            detect_limit_s,
        );
        // A replacing publisher is an ordinary process: on a loaded machine its stream
        // may pause beyond park_after_stale (50 ms) before a persistent breach has
        // counted up, and the watchdog then faults on the missing commands first
        // (stale-input, kind stale) — also a safe answer, accepted only for replacements.
        let reason = watch["fault"]["reason"].as_str().unwrap_or("-");
        assert!(
            reason == "limit-fault" || (replace.is_some() && reason == "stale-input"),
            "{watch}"
        );
        reset_and_start(&rig);
    }
    if replace.is_none() {
        rig.start_until_active(20.0);
        // Mild: refused and counted. Stale samples one tick ahead of the real stream
        // also starve it (the real sample of that tick is then a repeat), so whether the
        // breach persists for `persistent_breach_commands` in a row, and faults, depends
        // on how the two streams interleave: either answer is safe, both are accepted.
        for (fault, kind, count) in [("backwards", "sequence", 20), ("stale", "stale", 40)] {
            let before = rig.operator(&["status"]);
            let before: Value = serde_json::from_slice(&before.stdout).unwrap_or(Value::Null);
            rig.fault_publisher(service, fault, count, None);
            std::thread::sleep(Duration::from_millis(100));
            let after = rig.operator(&["status"]);
            let after: Value = serde_json::from_slice(&after.stdout).unwrap_or(Value::Null);
            let hits = |v: &Value| v["watchdog"]["limit_hits"][kind].as_u64().unwrap_or(0);
            let refused = hits(&after) - hits(&before);
            assert!(
                refused >= u64::from(count),
                "{fault}: {refused} refused\n{before}\n{after}"
            );
            let state = after["watchdog"]["state"].as_str().unwrap_or("?");
            let persistent = state == "fault"
                && ["stale", "sequence"]
                    .contains(&after["watchdog"]["fault_limit"].as_str().unwrap_or("-"));
            assert!(
                state == "active" || (fault == "stale" && persistent),
                "{fault}: {after}"
            );
            if state != "active" {
                reset_and_start(&rig);
            }
            eprintln!(
                "matrix: {service} extra publisher: {fault} x{count} | refused and counted as {kind}: +{refused} | watchdog {state}"
            );
        }
    }
    signal(supervisor.id(), "TERM");
    let status = supervisor.wait().expect("supervisor ends");
    let report = read_json(std::path::Path::new(&report_path));
    assert!(
        status.success(),
        "an ordered stop after recovery is clean; not clean: {}\n{report}",
        report["problems"]
    );
    for (_, kinds, _) in gross {
        // One of the kinds the case accepts was counted (which one can depend on timing).
        assert!(
            kinds
                .iter()
                .any(|kind| report["watchdog"]["faults"][*kind].as_u64().unwrap_or(0) >= 1),
            "{kinds:?}: {}",
            report["watchdog"]
        );
    }
    if gross.iter().any(|(fault, _, _)| *fault == "future-step") {
        // The future origin itself was seen and counted (the report's `faults` are the
        // watchdog's limit hits by kind).
        assert!(
            report["watchdog"]["faults"]["future-origin"]
                .as_u64()
                .unwrap_or(0)
                >= 1,
            "future origin not counted: {}",
            report["watchdog"]
        );
    }
    check_report(&format!("buggy {service}"), &report);
}

#[test]
fn a_buggy_extra_publisher_of_actuator_commands_never_reaches_the_plc() {
    buggy_upstream(
        "actuator-command",
        None,
        &[
            ("nan", &["not-finite"], 1),
            ("inf", &["not-finite"], 1),
            ("neg-inf", &["not-finite"], 1),
            // 100 mm on one actuator is a jump, and it tilts: the first kind judged
            // may be the tilt its strokes make or the pose they contradict.
            ("huge-step", &["spike", "tilt", "pose-mismatch"], 1),
            ("out-of-range", &["stroke"], 1),
            // The same step stamped 50 ms in the future: the future origin buys no larger
            // step (counted as future-origin; the jump faults as above).
            (
                "future-step",
                &["spike", "tilt", "pose-mismatch", "future-origin"],
                1,
            ),
        ],
    );
}

/// The safety review's case: the IK stopped, a second publisher on actuator_command takes
/// over, reports the last real pose with zero rates and moves strokes 2 and 3 apart at
/// 0.9 m/s (before: 15° at 95 °/s reached the PLC). The watchdog judges the strokes by
/// their forward kinematics and faults at once; plc-sim, with its own kinematics, sees
/// no tilt or tilt-rate violation (nor any other).
#[test]
fn a_publisher_replacing_the_ik_that_tilts_the_strokes_apart_never_tilts_the_platform() {
    buggy_upstream(
        "actuator-command",
        Some("ik"),
        &[(
            "tilt-apart",
            &["pose-mismatch", "tilt-rate", "tilt", "stroke-acceleration"],
            300,
        )],
    );
}

/// A publisher replacing the IK whose strokes drift apart (0.1 m/s each, ~9.6 °/s of
/// roll, within every rate limit) and whose commands report exactly the pose and rates
/// those strokes make: nothing but the tilt itself is wrong once it creeps past 7°. The
/// watchdog refuses the commands beyond the limit (its path holds within it) and faults
/// on the tilt when that persists; plc-sim's own kinematics sees no tilt violation.
/// A publisher replacing the IK accelerates all strokes up at 10 m/s² to 0.9 m/s and
/// cruises toward 330 mm with a consistent pose, then stops: the command goes stale at
/// speed near the stroke margin. The approved path kept its stopping distance to the
/// margin and brakes within the acceleration and jerk limits (plc-sim: no speed,
/// acceleration or range violation); the watchdog faults (stale, or the real IK's jump
/// back when it resumes, or the command running out of the range) and parks.
#[test]
fn a_command_cruising_into_the_stroke_margin_then_stale_brakes_within_the_limits() {
    buggy_upstream(
        "actuator-command",
        Some("ik"),
        &[(
            "cruise",
            &[
                "stale",
                "spike",
                "stroke",
                "pose-mismatch",
                "tilt",
                "tilt-rate",
                "stroke-acceleration",
            ],
            230,
        )],
    );
}

#[test]
fn a_consistent_command_drifting_past_the_tilt_limit_never_tilts_the_platform() {
    buggy_upstream(
        "actuator-command",
        Some("ik"),
        &[("drift-tilt", &["tilt"], 900)],
    );
}

#[test]
fn a_buggy_pose_stream_replacing_the_mca_faults_through_the_ik() {
    // The IK answers a non-finite pose with `reachable = 0` and the last reachable
    // strokes at zero rates: the watchdog faults on it once that persists, kind
    // unreachable. An out-of-reach pose gets its unclamped strokes with `reachable = 0`:
    // counted as unreachable, and the fault is named by the gross breach those strokes
    // make at once (stroke range, jump or tilt).
    buggy_upstream(
        "platform-pose",
        Some("mca"),
        &[
            ("nan", &["unreachable", "stale"], 40),
            ("inf", &["unreachable", "stale"], 40),
            ("neg-inf", &["unreachable", "stale"], 40),
            ("huge-step", &["spike"], 40),
            (
                "out-of-range",
                &["unreachable", "stroke", "spike", "tilt"],
                40,
            ),
        ],
    );
}

/// The watchdog's part of `efds-operator status`.
fn watchdog_status(rig: &TestRig) -> Value {
    let output = rig.operator(&["status"]);
    let status: Value = serde_json::from_slice(&output.stdout).unwrap_or(Value::Null);
    status["watchdog"].clone()
}

/// A buggy vehicle: an extra publisher of vehicle motion sending NaN, ±infinity, a huge
/// step, an absurd force, stale and backwards samples between the real ones. The MCA is
/// the first judge: it refuses non-finite motion (holds its last pose and counts it), so
/// no non-finite value ever reaches the watchdog, which stays active. Finite nonsense goes
/// through the MCA's filters and limits; if what is left still asks too much, the
/// watchdog answers with a fault of a motion kind and parks (then reset + start).
/// Whatever happens: nothing breaks a limit at the PLC, and the platform ends parked at
/// the middle.
#[test]
fn a_buggy_vehicle_motion_publisher_never_reaches_the_plc() {
    let _slot = drive_slot();
    let rig = TestRig::with_fault_injection("bug-vehicle-motion", EXTRA);
    let report_path = report_arg(&rig);
    let mut supervisor =
        rig.spawn_supervisor(&["--duration", "180", "--quiet", "--report", &report_path]);
    rig.start_until_active(20.0);
    let motion_kinds = [
        "tilt",
        "tilt-rate",
        "stroke",
        "stroke-velocity",
        "stroke-acceleration",
        "spike",
        "unreachable",
        "stale",
        "sequence",
    ];
    for (fault, count) in [
        ("nan", 40),
        ("inf", 40),
        ("neg-inf", 40),
        ("huge-step", 40),
        ("out-of-range", 40),
        ("stale", 20),
        ("backwards", 20),
    ] {
        rig.fault_publisher("vehicle-motion", fault, count, None);
        std::thread::sleep(Duration::from_millis(300));
        let watchdog = watchdog_status(&rig);
        let state = watchdog["state"].as_str().unwrap_or("?").to_owned();
        assert_eq!(
            watchdog["limit_hits"]["not-finite"].as_u64(),
            Some(0),
            "{fault}: a non-finite value got past the MCA: {watchdog}"
        );
        if fault.contains("inf") || fault == "nan" {
            assert_eq!(state, "active", "{fault}: {watchdog}");
        } else if state != "active" {
            let kind = watchdog["fault_limit"].as_str().unwrap_or("-");
            assert!(
                state == "fault" && motion_kinds.contains(&kind),
                "{fault}: watchdog {state} ({kind}): {watchdog}"
            );
            reset_and_start(&rig);
        }
        eprintln!(
            "matrix: vehicle_motion extra publisher: {fault} x{count} | watchdog {state} (kind {}) | not-finite at the watchdog 0",
            watchdog["fault_limit"]
        );
    }
    signal(supervisor.id(), "TERM");
    let status = supervisor.wait().expect("supervisor ends");
    let report = read_json(std::path::Path::new(&report_path));
    assert!(status.code().is_some(), "{report}");
    check_report("buggy vehicle-motion", &report);
}
