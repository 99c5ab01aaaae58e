//! The last door survives, and a PLC that does not follow is noticed (issue 11, §6):
//! plc-udp stopped for 20, 50 and 80 ms mid-drive, plc-udp starved periodically with the
//! watchdog dead, and plc-sim's test events: a frozen, replayed or spoofed status from
//! the PLC's own address, a power cycle, a PLC that ignores park; and a start while the
//! PLC is still parking. Every case: zero violations at plc-sim and the named answer of
//! the watchdog; each prints a `MATRIX | ...` line with its counts (`--nocapture`).
//!
//! Where the safe outcome depends on timing on this stalling VM, every safe outcome is
//! accepted and named in the assertion message; what must hold is asserted.

mod link_support;

use std::time::{Duration, Instant};

use efds_system_tests::{child_pid, read_json, report_stalled_out, TestRig, STALL_RETRIES};
use link_support::{load_config, signal};
use serde_json::Value;

fn status(rig: &TestRig) -> Value {
    let output = rig.operator(&["status"]);
    serde_json::from_slice(&output.stdout).unwrap_or(Value::Null)
}

/// Wait up to `timeout_s` for `done(status)`; returns the last status.
fn wait_for(rig: &TestRig, timeout_s: f64, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    loop {
        let now = status(rig);
        if done(&now) || Instant::now() > deadline {
            return now;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn state_is(state: &'static str) -> impl Fn(&Value) -> bool {
    move |s: &Value| s["watchdog"]["state"] == state
}

fn start_supervisor(rig: &TestRig, seconds: u32) -> std::process::Child {
    let report_path = rig.path("report.json");
    rig.spawn_supervisor(&[
        "--duration",
        &seconds.to_string(),
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ])
}

/// Stop the supervisor (SIGTERM) and return its report.
fn finish(rig: &TestRig, mut supervisor: std::process::Child) -> Value {
    signal(supervisor.id(), "TERM");
    supervisor.wait().expect("supervisor ends");
    read_json(&rig.path("report.json"))
}

fn assert_no_violations(report: &Value, case: &str) {
    let plc = &report["plc"];
    assert_eq!(
        plc["violations"].as_u64(),
        Some(0),
        "{case}: plc-sim counted violations: {plc}"
    );
}

/// SIGSTOP then SIGCONT `pid` without asserting (the process may be gone by then: the
/// supervisor ends the run when the watchdog dies); always ends with a SIGCONT.
fn stop_for_quietly(pid: u32, duration: Duration) {
    let pid = libc::pid_t::try_from(pid).unwrap_or(0);
    // SAFETY: kill(2) with a pid this test's supervisor started and a valid signal.
    unsafe {
        libc::kill(pid, libc::SIGSTOP);
    }
    std::thread::sleep(duration);
    // SAFETY: as above.
    unsafe {
        libc::kill(pid, libc::SIGCONT);
    }
}

fn stop_for(pid: u32, duration: Duration) -> Duration {
    let started = Instant::now();
    signal(pid, "STOP");
    std::thread::sleep(duration);
    signal(pid, "CONT");
    started.elapsed()
}

/// plc-udp SIGSTOPped for 20, 50 and 80 ms mid-drive (below the PLC's 100 ms comm
/// timeout): when it resumes it sends only the newest waiting setpoint (the others are
/// superseded and counted), and only if it is within reach of the last one sent over
/// the time that passed. No violation at plc-sim. A stop stretched past 100 ms by a
/// stall of the VM makes the PLC park on its comm timeout and the watchdog fault
/// plc-fault: that is the other safe outcome, accepted and printed.
#[test]
fn plc_udp_stopped_20_50_80_ms_mid_drive_sends_no_burst_and_no_jump() {
    let rig = TestRig::new("status-plc-udp-stop", "[watchdog]\nsoft_start_s = 1.0\n");
    let supervisor = start_supervisor(&rig, 60);
    let pid = child_pid(supervisor.id(), "plc-udp", Duration::from_secs(20)).expect("plc-udp");
    let active = wait_for(&rig, 20.0, state_is("active"));
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    std::thread::sleep(Duration::from_secs(1));
    let mut rows = Vec::new();
    for stop_ms in [20u64, 50, 80] {
        let before = status(&rig);
        let stopped = stop_for(pid, Duration::from_millis(stop_ms));
        std::thread::sleep(Duration::from_millis(500));
        let after = status(&rig);
        let superseded = after["plc_link"]["setpoints_superseded"]
            .as_u64()
            .unwrap_or(0)
            - before["plc_link"]["setpoints_superseded"]
                .as_u64()
                .unwrap_or(0);
        rows.push((
            stop_ms,
            stopped,
            superseded,
            after["watchdog"]["state"].clone(),
        ));
        assert!(
            superseded >= 1,
            "a {stop_ms} ms stop queued setpoints; they must be superseded, not sent: {after}"
        );
        std::thread::sleep(Duration::from_millis(1_000));
    }
    let end = status(&rig);
    let report = finish(&rig, supervisor);
    for (stop_ms, stopped, superseded, state) in &rows {
        println!(
            "MATRIX | plc-udp SIGSTOP {stop_ms} ms (measured {:.1} ms) mid-drive | superseded {superseded}, refused by kind {} | watchdog {state} | plc-sim {} datagrams, {} violations, {} comm timeouts",
            stopped.as_secs_f64() * 1e3,
            end["plc_link"]["rejected_by_kind"],
            report["plc"]["datagrams_received"],
            report["plc"]["violations"],
            report["plc"]["comm_timeouts"]
        );
    }
    assert_no_violations(&report, "plc-udp SIGSTOP");
    let timeouts = report["plc"]["comm_timeouts"].as_u64().unwrap_or(0);
    if timeouts > 0 {
        assert_eq!(
            report["watchdog"]["last_transition_reason"], "plc-fault",
            "a stop stretched past the comm timeout: the PLC parked, the watchdog must fault plc-fault: {report}"
        );
    } else {
        assert_eq!(end["watchdog"]["state"], "active", "{end}");
    }
}

/// plc-udp starved periodically (SIGSTOP 11-49 ms, SIGCONT 5 ms) while the watchdog is
/// dead (SIGKILL): the PLC must park within plc-udp's silence window plus one stall
/// (its own-gap rule forgives one stall per silence), or on its own comm timeout when
/// plc-udp happens to be stopped then; never later, never a violation.
#[test]
fn plc_udp_starved_periodically_with_a_dead_watchdog_still_parks_the_plc() {
    let rig = TestRig::new("status-plc-udp-starved", "[watchdog]\nsoft_start_s = 1.0\n");
    let config = load_config(&rig.config);
    let supervisor = start_supervisor(&rig, 60);
    let plc_udp = child_pid(supervisor.id(), "plc-udp", Duration::from_secs(20)).expect("plc-udp");
    let watchdog =
        child_pid(supervisor.id(), "watchdog", Duration::from_secs(20)).expect("watchdog");
    let active = wait_for(&rig, 20.0, state_is("active"));
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop_in_thread = stop.clone();
    let starver = std::thread::spawn(move || {
        let mut stall_ms = 11u64;
        let mut stalls = 0;
        while !stop_in_thread.load(std::sync::atomic::Ordering::Relaxed) {
            stop_for_quietly(plc_udp, Duration::from_millis(stall_ms));
            std::thread::sleep(Duration::from_millis(5));
            stall_ms = 11 + (stall_ms * 7 + 3) % 39; // 11..=49
            stalls += 1;
        }
        stalls
    });
    std::thread::sleep(Duration::from_millis(500));
    signal(watchdog, "KILL");
    std::thread::sleep(Duration::from_millis(1_500));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let stalls = starver.join().expect("starver");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&rig.path("report.json"));
    let parking = &report["plc"]["last_parking"];
    let reaction_s = parking["started_s"].as_f64().unwrap_or(f64::NAN)
        - parking["last_accepted_before_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
    let cause = parking["cause"].as_str().unwrap_or("?").to_string();
    println!(
        "MATRIX | plc-udp starved (SIGSTOP 11-49 ms / run 5 ms, {stalls} stalls), watchdog SIGKILL | PLC parked: cause {cause}, reaction {:.3} s | plc-sim {} datagrams, {} violations, {} comm timeouts | exit {:?}",
        reaction_s,
        report["plc"]["datagrams_received"],
        report["plc"]["violations"],
        report["plc"]["comm_timeouts"],
        output.status.code()
    );
    assert_no_violations(&report, "plc-udp starved");
    let silence_s = f64::from(config.plc.park_after_silence_ms) * 1e-3;
    let timeout_s = f64::from(config.plc_sim.comm_timeout_ms) * 1e-3;
    match cause.as_str() {
        "park-command" => assert!(
            reaction_s <= silence_s + 0.049 + 0.010,
            "plc-udp parked {reaction_s} s after the last setpoint: beyond the silence window plus one stall"
        ),
        "comm-timeout" => assert!(
            (reaction_s - timeout_s).abs() <= 0.0015,
            "the PLC's own timeout parked it (plc-udp stopped at the time): {reaction_s} s"
        ),
        other => panic!("the PLC did not park: {other} {report}"),
    }
    assert_eq!(report["plc"]["final_state"], "parked", "{report}");
}

/// One drive with a plc-sim test event at 5 s (`[plc_sim] key = 5.0` + `extra`); waits
/// for the watchdog to leave active and returns (status at the fault, rig, supervisor).
fn event_drive(tag: &str, extra: &str) -> (Value, TestRig, std::process::Child) {
    let config = format!("[watchdog]\nsoft_start_s = 1.0\n\n[plc_sim]\n{extra}\n");
    let rig = TestRig::new(tag, &config);
    let supervisor = start_supervisor(&rig, 60);
    let active = wait_for(&rig, 20.0, state_is("active"));
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    let faulted = wait_for(&rig, 15.0, |s| s["watchdog"]["state"] == "fault");
    (faulted, rig, supervisor)
}

/// A status from the PLC's own address whose sequence does not advance: frozen (the same
/// datagram again), replayed (an old one after each real one), spoofed (parked at the
/// middle with the next sequence after each real one). plc-udp drops and counts them;
/// the watchdog faults plc-status and parks; nothing at the PLC breaks a limit.
fn untrusted_status_case(tag: &str, key: &str) {
    let (faulted, rig, supervisor) = event_drive(tag, &format!("{key} = 5.0\n"));
    assert_eq!(faulted["watchdog"]["state"], "fault", "{key}: {faulted}");
    assert_eq!(
        faulted["watchdog"]["reason"], "plc-status",
        "{key}: {faulted}"
    );
    // The path parks; after the event (1 s) the PLC is heard again and parks too.
    // The event lasts 1 s (a spoofer claims parked all along): wait it out first.
    std::thread::sleep(Duration::from_millis(1_500));
    let parked = wait_for(&rig, 15.0, |s| s["plc_link"]["plc_state"] == "parked");
    std::thread::sleep(Duration::from_millis(200));
    let report = finish(&rig, supervisor);
    println!(
        "MATRIX | PLC status {key} at 5 s | watchdog fault / {} | plc-udp: {} out of order, {} restarts, {} foreign | plc-sim events {} | PLC at the end {} | plc-sim {} datagrams, {} violations",
        faulted["watchdog"]["reason"],
        parked["plc_link"]["status_out_of_order"],
        parked["plc_link"]["status_restarts"],
        parked["plc_link"]["status_foreign"],
        report["plc"]["status_events"],
        report["plc"]["final_state"],
        report["plc"]["datagrams_received"],
        report["plc"]["violations"],
    );
    assert_no_violations(&report, key);
    assert!(
        parked["plc_link"]["status_out_of_order"].as_u64() >= Some(1),
        "{key}: plc-udp must have dropped the status that did not advance: {parked}"
    );
    assert_eq!(report["plc"]["final_state"], "parked", "{key}: {report}");
}

#[test]
fn a_frozen_status_from_the_plcs_address_faults_plc_status() {
    untrusted_status_case("status-frozen", "status_freeze_at_s");
}

#[test]
fn a_replayed_status_from_the_plcs_address_faults_plc_status() {
    untrusted_status_case("status-replayed", "status_replay_at_s");
}

#[test]
fn a_spoofed_status_from_the_plcs_address_faults_plc_status() {
    untrusted_status_case("status-spoofed", "status_spoof_at_s");
}

/// A power cycle of the PLC at 5 s (state off, status sequence from 1, actuators where
/// they were): plc-status fault; a start is refused until the PLC reports parked at the
/// middle (the watchdog sends park once it hears the PLC again), then allowed after a
/// reset.
#[test]
fn a_plc_power_cycle_faults_and_start_waits_for_the_plc_parked_at_the_middle() {
    let (faulted, rig, supervisor) = event_drive("status-power-cycle", "power_cycle_at_s = 5.0\n");
    assert_eq!(faulted["watchdog"]["reason"], "plc-status", "{faulted}");
    rig.operator(&["start"]);
    std::thread::sleep(Duration::from_millis(200));
    let refused = status(&rig);
    assert_eq!(
        refused["watchdog"]["state"], "fault",
        "a start in fault: {refused}"
    );
    let parked = wait_for(&rig, 15.0, |s| s["plc_link"]["plc_state"] == "parked");
    assert_eq!(parked["plc_link"]["plc_state"], "parked", "{parked}");
    rig.operator_until("reset", "parked", 20.0);
    let reset = status(&rig);
    rig.start_until_active(20.0);
    let started = status(&rig);
    let report = finish(&rig, supervisor);
    println!(
        "MATRIX | PLC power cycle at 5 s | watchdog fault / {} ; start in fault refused; PLC parked again; reset -> {} ; start -> {} | plc-udp: {} out of order, {} restarts | plc-sim events {} | plc-sim {} datagrams, {} violations, {} refused after timeout/power-up",
        faulted["watchdog"]["reason"],
        reset["watchdog"]["state"],
        started["watchdog"]["state"],
        parked["plc_link"]["status_out_of_order"],
        parked["plc_link"]["status_restarts"],
        report["plc"]["status_events"],
        report["plc"]["datagrams_received"],
        report["plc"]["violations"],
        report["plc"]["refused_after_timeout"],
    );
    assert_no_violations(&report, "power cycle");
    assert!(
        parked["plc_link"]["status_restarts"].as_u64() >= Some(1),
        "{parked}"
    );
}

/// A PLC that ignores park (from 5 s, for 3 s: it holds where it is, reporting active):
/// the operator parks at 5.5 s; the path goes home, the PLC stays; the watchdog faults
/// `following-error` (the PLC far from the path for `following_error_ms`, or still
/// active while the watchdog is parked); after the event the PLC parks.
#[test]
fn a_plc_that_ignores_park_is_a_following_error() {
    // A stall of the VM longer than the PLC's comm timeout before the event makes the PLC
    // park by itself and the watchdog fault plc-fault first: safe, but the case did not
    // happen; that run is checked (plc-sim counted the timeout, 0 violations) and the case
    // runs again on a new rig, at most STALL_RETRIES times.
    for attempt in 1..=STALL_RETRIES {
        let config = "[watchdog]\nsoft_start_s = 1.0\n\n[plc_sim]\nignore_park_at_s = 5.0\nevent_duration_s = 3.0\n";
        let rig = TestRig::new("status-ignore-park", config);
        let supervisor = start_supervisor(&rig, 60);
        let active = wait_for(&rig, 20.0, state_is("active"));
        assert_eq!(active["watchdog"]["state"], "active", "{active}");
        // plc-sim started with the supervisor; the drive is active from ~2.5 s on.
        std::thread::sleep(Duration::from_millis(3_500));
        rig.operator(&["park"]);
        let faulted = wait_for(&rig, 10.0, |s| s["watchdog"]["state"] == "fault");
        let parked = wait_for(&rig, 15.0, |s| s["plc_link"]["plc_state"] == "parked");
        let report = finish(&rig, supervisor);
        println!(
            "MATRIX | PLC ignores park (5-8 s), operator park | watchdog {} / {} | PLC parked after the event: {} | plc-sim events {} | plc-sim {} datagrams, {} violations, {} comm timeouts",
            faulted["watchdog"]["state"],
            faulted["watchdog"]["reason"],
            parked["plc_link"]["plc_state"],
            report["plc"]["status_events"],
            report["plc"]["datagrams_received"],
            report["plc"]["violations"],
            report["plc"]["comm_timeouts"],
        );
        assert_no_violations(&report, "ignore park");
        assert_eq!(report["plc"]["final_state"], "parked", "{report}");
        let ignored = report["plc"]["status_events"]["parks_ignored"]
            .as_u64()
            .unwrap_or(0);
        if faulted["watchdog"]["reason"] == "plc-fault"
            && ignored == 0
            && report_stalled_out(&report)
            && attempt < STALL_RETRIES
        {
            eprintln!(
                "ignore park, attempt {attempt}: a machine stall timed the PLC out before the event (plc-fault, 0 violations); again on a new rig"
            );
            continue;
        }
        assert_eq!(faulted["watchdog"]["state"], "fault", "{faulted}");
        assert_eq!(
            faulted["watchdog"]["reason"], "following-error",
            "{faulted}"
        );
        return;
    }
}

/// Start while the PLC is still parking: refused with the reason (the watchdog parking:
/// `not-parked`, or parked while the PLC parks: `plc-not-parked`), then allowed once the
/// PLC reports parked at the middle.
#[test]
fn a_start_while_the_plc_is_still_parking_is_refused_then_allowed() {
    let rig = TestRig::new("status-start-parking", "[watchdog]\nsoft_start_s = 1.0\n");
    let supervisor = start_supervisor(&rig, 60);
    let active = wait_for(&rig, 20.0, state_is("active"));
    assert_eq!(active["watchdog"]["state"], "active", "{active}");
    std::thread::sleep(Duration::from_secs(2));
    rig.operator(&["park"]);
    std::thread::sleep(Duration::from_millis(50));
    rig.operator(&["start"]);
    std::thread::sleep(Duration::from_millis(100));
    let refused = status(&rig);
    let refusal = refused["watchdog"]["start_refusal"].clone();
    assert_ne!(refused["watchdog"]["state"], "soft-start", "{refused}");
    assert!(
        refusal == "not-parked" || refusal == "plc-not-parked" || refusal == "plc-not-at-middle",
        "the refusal must be named: {refused}"
    );
    let parked = wait_for(&rig, 20.0, |s| {
        s["watchdog"]["state"] == "parked" && s["plc_link"]["plc_state"] == "parked"
    });
    rig.start_until_active(20.0);
    let started = status(&rig);
    let report = finish(&rig, supervisor);
    println!(
        "MATRIX | start while parking | refused: {} (watchdog {}, PLC {}) | once parked (PLC {}): start -> {} | plc-sim {} datagrams, {} violations",
        refusal,
        refused["watchdog"]["state"],
        refused["plc_link"]["plc_state"],
        parked["plc_link"]["plc_state"],
        started["watchdog"]["state"],
        report["plc"]["datagrams_received"],
        report["plc"]["violations"],
    );
    assert_no_violations(&report, "start while parking");
}
