use super::*;

const PERIOD_NS: u64 = 1_000_000;
const DT_S: f64 = 1e-3;

fn watchdog() -> Watchdog {
    Watchdog::new(&WatchdogParams::default(), &PlatformParams::default(), DT_S)
}

fn command(tick: u64, strokes_m: [f64; 3], velocities_m_s: [f64; 3]) -> ActuatorCommand {
    let mut command = ActuatorCommand {
        actuator_count: 3,
        reachable: 1,
        ..ActuatorCommand::default()
    };
    command.header.tick = tick;
    command.header.t_origin_ns = tick * PERIOD_NS;
    command.stroke_m[..3].copy_from_slice(&strokes_m);
    command.stroke_velocity_m_s[..3].copy_from_slice(&velocities_m_s);
    command
}

/// A smooth live command: 40 mm, 0.5 Hz sine around the middle on actuator 1.
fn sine_command(tick: u64) -> ActuatorCommand {
    let t = tick as f64 * DT_S;
    let w = 2.0 * std::f64::consts::PI * 0.5;
    let s = 0.175 + 0.04 * (w * t).sin();
    let v = 0.04 * w * (w * t).cos();
    command(tick, [s, 0.175, 0.175], [v, 0.0, 0.0])
}

/// Independent check of the approved stream: bounds, speed, acceleration and jerk from
/// finite differences of consecutive setpoints.
struct PathJudge {
    previous: Vec<[f64; 3]>,
    max_speed: f64,
    max_accel: f64,
    max_jerk: f64,
    /// Time between the setpoints observed, s.
    dt_s: f64,
}

impl PathJudge {
    fn new() -> Self {
        Self::with_period(DT_S)
    }

    fn with_period(dt_s: f64) -> Self {
        Self {
            previous: Vec::new(),
            max_speed: 0.0,
            max_accel: 0.0,
            max_jerk: 0.0,
            dt_s,
        }
    }

    fn observe(&mut self, setpoint: &ApprovedSetpoint) {
        let s = [
            setpoint.stroke_m[0],
            setpoint.stroke_m[1],
            setpoint.stroke_m[2],
        ];
        for value in s {
            assert!(value.is_finite());
            assert!((0.005 - 1e-12..=0.345 + 1e-12).contains(&value), "{value}");
        }
        self.previous.push(s);
        let k = self.previous.len();
        for i in 0..3 {
            if k >= 2 {
                let v = (self.previous[k - 1][i] - self.previous[k - 2][i]) / self.dt_s;
                self.max_speed = self.max_speed.max(v.abs());
            }
            if k >= 3 {
                let a = (self.previous[k - 1][i] - 2.0 * self.previous[k - 2][i]
                    + self.previous[k - 3][i])
                    / (self.dt_s * self.dt_s);
                self.max_accel = self.max_accel.max(a.abs());
            }
            if k >= 4 {
                let j = (self.previous[k - 1][i] - 3.0 * self.previous[k - 2][i]
                    + 3.0 * self.previous[k - 3][i]
                    - self.previous[k - 4][i])
                    / (self.dt_s * self.dt_s * self.dt_s);
                self.max_jerk = self.max_jerk.max(j.abs());
            }
        }
    }

    fn assert_within_limits(&self) {
        let params = WatchdogParams::default();
        assert!(
            self.max_speed <= params.max_stroke_speed_m_s + 1e-9,
            "{}",
            self.max_speed
        );
        assert!(
            self.max_accel <= params.max_stroke_acceleration_m_s2 + 1e-6,
            "{}",
            self.max_accel
        );
        assert!(
            self.max_jerk <= params.max_stroke_jerk_m_s3 + 1e-3,
            "{}",
            self.max_jerk
        );
    }
}

#[test]
fn parked_holds_the_middle_and_asks_the_plc_to_park() {
    let mut wd = watchdog();
    let out = wd.step(PERIOD_NS, None, Some(&sine_command(1)), None);
    assert_eq!(wd.state(), WatchdogState::Parked);
    assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
    assert_eq!(&out.setpoint.stroke_m[..3], &[0.175, 0.175, 0.175]);
}

#[test]
fn soft_start_ramps_smoothly_to_the_live_command_then_tracks_it() {
    let mut wd = watchdog();
    let mut judge = PathJudge::new();
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut active_at = None;
    let mut max_tracking_error: f64 = 0.0;
    for tick in 1..=8000u64 {
        let cmd = sine_command(tick);
        let out = wd.step(tick * PERIOD_NS, None, Some(&cmd), None);
        judge.observe(&out.setpoint);
        if wd.state() == WatchdogState::Active && active_at.is_none() {
            active_at = Some(tick);
        }
        if let Some(start) = active_at {
            if tick > start + 100 {
                max_tracking_error =
                    max_tracking_error.max((out.setpoint.stroke_m[0] - cmd.stroke_m[0]).abs());
            }
        }
    }
    // The soft start lasts soft_start_s = 3 s from the first fresh command.
    let active_at = active_at.expect("reaches active");
    assert!((2999..=3002).contains(&active_at), "{active_at}");
    judge.assert_within_limits();
    // Tracking a smooth 0.5 Hz, 40 mm sine: the follower's error stays below 0.1 mm.
    assert!(max_tracking_error < 1e-4, "{max_tracking_error}");
    assert_eq!(wd.limit_hits(LimitKind::Spike), 0);
}

fn run_to_active(wd: &mut Watchdog) -> u64 {
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active {
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
        assert!(tick < 10_000);
    }
    tick
}

#[test]
fn stale_input_faults_and_parks_smoothly_at_the_parking_speed() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let mut judge = PathJudge::new();
    let stop_tick = tick;
    let mut fault_at = None;
    let mut last = None;
    // No more commands: the watchdog runs on its own timeout.
    for _ in 0..10_000 {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, None, None);
        judge.observe(&out.setpoint);
        if wd.state() == WatchdogState::Fault && fault_at.is_none() {
            fault_at = Some(tick);
        }
        last = Some(out);
    }
    let fault_at = fault_at.expect("faults");
    // park_after_stale_ms = 50 after the last good command.
    assert!(
        (stop_tick + 49..=stop_tick + 52).contains(&fault_at),
        "{stop_tick} {fault_at}"
    );
    let out = last.expect("ran");
    assert_eq!(out.status.reason, TransitionReason::StaleInput.code());
    assert_eq!(out.status.fault_limit, LimitKind::Stale.code());
    for s in &out.setpoint.stroke_m[..3] {
        assert!((s - 0.175).abs() <= 1e-4, "{s}");
    }
    assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
    judge.assert_within_limits();
    // Parking speed 0.05 m/s (after the braking from the live motion).
    assert!(judge.max_speed <= 0.2, "{}", judge.max_speed);
}

#[test]
fn nan_is_gross_faults_at_once_and_never_leaves() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd) + 1;
    let mut bad = sine_command(tick);
    bad.stroke_m[1] = f64::NAN;
    let out = wd.step(tick * PERIOD_NS, None, Some(&bad), None);
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(out.status.fault_limit, LimitKind::NotFinite.code());
    assert_eq!(wd.limit_hits(LimitKind::NotFinite), 1);
    assert!(out.setpoint.stroke_m.iter().all(|s| s.is_finite()));
}

#[test]
fn out_of_range_stroke_and_huge_step_fault_and_the_path_stays_bounded() {
    for bad_stroke in [0.36, -0.01, 0.175 + 0.1] {
        let mut wd = watchdog();
        let mut judge = PathJudge::new();
        let tick = run_to_active(&mut wd) + 1;
        let mut bad = sine_command(tick);
        bad.stroke_m[2] = bad_stroke;
        let out = wd.step(tick * PERIOD_NS, None, Some(&bad), None);
        judge.observe(&out.setpoint);
        assert_eq!(wd.state(), WatchdogState::Fault, "{bad_stroke}");
        for k in 1..3000 {
            let out = wd.step((tick + k) * PERIOD_NS, None, Some(&bad), None);
            judge.observe(&out.setpoint);
        }
        judge.assert_within_limits();
    }
}

#[test]
fn a_persistent_mild_breach_faults_after_the_configured_count() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let persistent = WatchdogParams::default().persistent_breach_commands as u64;
    for k in 1..=persistent {
        tick += 1;
        let mut cmd = sine_command(tick);
        cmd.pose.roll_rad = 7.5_f64.to_radians(); // above 7°, below 1.5 × 7°
        wd.step(tick * PERIOD_NS, None, Some(&cmd), None);
        if k < persistent {
            assert_eq!(wd.state(), WatchdogState::Active, "after {k}");
        }
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(wd.limit_hits(LimitKind::Tilt), persistent);
}

#[test]
fn ticks_going_backwards_are_counted_and_ignored() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    let old = sine_command(tick - 10);
    wd.step(tick * PERIOD_NS, None, Some(&old), None);
    assert_eq!(wd.limit_hits(LimitKind::Sequence), 1);
    assert_eq!(wd.state(), WatchdogState::Active);
}

#[test]
fn e_stop_is_immediate_and_reset_returns_to_parked_via_parking() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    let out = wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::EStop),
        None,
        None,
    );
    assert_eq!(out.setpoint.mode, SetpointMode::EStop.code());
    assert_eq!(wd.state(), WatchdogState::EStop);
    wd.step(
        (tick + 1) * PERIOD_NS,
        Some(OperatorCommandKind::Reset),
        None,
        None,
    );
    for k in 2..20_000 {
        wd.step((tick + k) * PERIOD_NS, None, None, None);
    }
    assert_eq!(wd.state(), WatchdogState::Parked);
}

#[test]
fn park_command_returns_to_the_middle_and_reports_parked() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let mut judge = PathJudge::new();
    let out = wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Park),
        None,
        None,
    );
    judge.observe(&out.setpoint);
    assert_eq!(wd.state(), WatchdogState::Parking);
    while wd.state() != WatchdogState::Parked {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        assert!(tick < 100_000);
    }
    judge.assert_within_limits();
    let out = wd.step((tick + 1) * PERIOD_NS, None, None, None);
    assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
    assert_eq!(out.status.reason, TransitionReason::ParkDone.code());
    for s in &out.setpoint.stroke_m[..3] {
        assert!((s - 0.175).abs() <= 1e-4);
    }
}

#[test]
fn a_plc_fault_parks_the_platform() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    wd.step(tick * PERIOD_NS, None, None, Some(PlcState::Fault));
    assert_eq!(wd.state(), WatchdogState::Fault);
}

#[test]
fn a_stall_of_the_watchdog_itself_is_not_blamed_on_upstream() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    // The whole machine stalls for 83 ms: the next wake-up of the watchdog is 83 ms later
    // and the queued command it finds is 83 ms old (refused as stale, counted).
    let resume_ns = (tick + 83) * PERIOD_NS;
    let before = wd.step((tick - 1) * PERIOD_NS + PERIOD_NS / 2, None, None, None);
    let out = wd.step(resume_ns, None, Some(&sine_command(tick)), None);
    assert_eq!(wd.state(), WatchdogState::Active);
    assert_eq!(wd.limit_hits(LimitKind::Stale), 1);
    // The path resumed from where it was: at most two periods of motion at the speed limit.
    let jump = (out.setpoint.stroke_m[0] - before.setpoint.stroke_m[0]).abs();
    assert!(jump <= 2.0 * 1e-3 * 1.0 + 1e-12, "{jump}");
    // Fresh commands resume within the freshness window: still active.
    for k in 1..=100 {
        let t = tick + 83 + k;
        wd.step(t * PERIOD_NS, None, Some(&sine_command(t)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Active);
}

#[test]
fn upstream_silence_after_a_watchdog_stall_still_faults() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    let resume = tick + 83;
    wd.step(resume * PERIOD_NS, None, None, None);
    let mut fault_at = None;
    for k in 1..200 {
        wd.step((resume + k) * PERIOD_NS, None, None, None);
        if wd.state() == WatchdogState::Fault && fault_at.is_none() {
            fault_at = Some(k);
        }
    }
    // park_after_stale_ms = 50 from the watchdog's own resume.
    let fault_at = fault_at.expect("faults");
    assert!((50..=52).contains(&fault_at), "{fault_at}");
}

#[test]
fn a_plc_that_keeps_parking_while_driven_faults_after_the_grace_time() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    // Reported parked for 100 ms (e.g. the first status after a soft start): tolerated.
    for _ in 0..100 {
        tick += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(PlcState::Parking),
        );
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // The PLC follows again: the grace restarts.
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        None,
        Some(&sine_command(tick)),
        Some(PlcState::Active),
    );
    for _ in 0..100 {
        tick += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(PlcState::Parked),
        );
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // Still parked after 100 ms more: fault, reason plc-fault.
    let mut out = None;
    for _ in 0..2 {
        tick += 1;
        out = Some(wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(PlcState::Parked),
        ));
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(
        out.map(|o| o.status.reason),
        Some(TransitionReason::PlcFault.code())
    );
}

/// A still command at the middle (the platform at rest).
fn still_command(tick: u64) -> ActuatorCommand {
    command(tick, [0.175; 3], [0.0; 3])
}

/// Run a watchdog with `params` to active on still commands; returns the next tick.
fn still_to_active(wd: &mut Watchdog) -> u64 {
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active {
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
        tick += 1;
        assert!(tick < 10_000);
    }
    tick
}

fn hits(wd: &Watchdog) -> Vec<(LimitKind, u64)> {
    LimitKind::ALL
        .iter()
        .map(|k| (*k, wd.limit_hits(*k)))
        .filter(|(_, n)| *n > 0)
        .collect()
}

/// One injected command: what it breaks, and whether that is gross.
struct Case {
    name: &'static str,
    kind: LimitKind,
    gross: bool,
    /// Another limit the same command cannot help breaking (a stroke out of range is
    /// also a jump), counted too; the fault names the first (`kind`).
    also: Option<LimitKind>,
    /// Silence before the injection, ms (long gaps let speed build up without an
    /// acceleration breach).
    gap_ms: u64,
    params: WatchdogParams,
    make: fn(u64) -> ActuatorCommand,
}

fn cases() -> Vec<Case> {
    let default = WatchdogParams::default;
    // Acceleration 40 m/s² leaves room to reach a speed above 1 m/s within 45 ms.
    let fast = || WatchdogParams {
        max_stroke_acceleration_m_s2: 40.0,
        ..WatchdogParams::default()
    };
    let case = |name, kind, gross, make: fn(u64) -> ActuatorCommand| Case {
        name,
        kind,
        gross,
        also: None,
        gap_ms: 1,
        params: default(),
        make,
    };
    vec![
        case("nan", LimitKind::NotFinite, true, |t| {
            let mut c = still_command(t);
            c.stroke_m[0] = f64::NAN;
            c
        }),
        case("+inf velocity", LimitKind::NotFinite, true, |t| {
            let mut c = still_command(t);
            c.stroke_velocity_m_s[1] = f64::INFINITY;
            c
        }),
        case("-inf pitch", LimitKind::NotFinite, true, |t| {
            let mut c = still_command(t);
            c.pose.pitch_rad = f64::NEG_INFINITY;
            c
        }),
        case("repeated tick", LimitKind::Sequence, false, |t| {
            still_command(t - 1)
        }),
        case("stale origin", LimitKind::Stale, false, |t| {
            let mut c = still_command(t);
            c.header.t_origin_ns = t * PERIOD_NS - 20 * PERIOD_NS;
            c
        }),
        case("unreachable", LimitKind::Unreachable, false, |t| {
            let mut c = still_command(t);
            c.reachable = 0;
            c
        }),
        case("actuator count", LimitKind::ActuatorCount, true, |t| {
            let mut c = still_command(t);
            c.actuator_count = 2;
            c
        }),
        case("tilt 7.5°", LimitKind::Tilt, false, |t| {
            let mut c = still_command(t);
            c.pose.roll_rad = 7.5_f64.to_radians();
            c
        }),
        case("tilt 11°", LimitKind::Tilt, true, |t| {
            let mut c = still_command(t);
            c.pose.pitch_rad = (-11.0_f64).to_radians();
            c
        }),
        case("roll rate 40°/s", LimitKind::TiltRate, false, |t| {
            let mut c = still_command(t);
            c.rate.roll_rad_s = 40.0_f64.to_radians();
            c
        }),
        case("pitch rate 50°/s", LimitKind::TiltRate, true, |t| {
            let mut c = still_command(t);
            c.rate.pitch_rad_s = (-50.0_f64).to_radians();
            c
        }),
        // 1 ms after the last good command, 1 m/s allows 1 mm (+0.1 mm tolerance).
        case("spike 1.3 mm", LimitKind::Spike, false, |t| {
            command(t, [0.175 + 0.0013, 0.175, 0.175], [0.0; 3])
        }),
        case("spike 10 mm", LimitKind::Spike, true, |t| {
            command(t, [0.175, 0.175 - 0.01, 0.175], [0.0; 3])
        }),
        // 25 m/s² (limit 19.6, gross above 29.4) and 50 m/s².
        case(
            "acceleration 25",
            LimitKind::StrokeAcceleration,
            false,
            |t| command(t, [0.175; 3], [0.025, 0.0, 0.0]),
        ),
        case(
            "acceleration 50",
            LimitKind::StrokeAcceleration,
            true,
            |t| command(t, [0.175; 3], [0.0, 0.0, -0.05]),
        ),
        Case {
            name: "speed 1.05",
            kind: LimitKind::StrokeVelocity,
            gross: false,
            also: None,
            gap_ms: 45,
            params: fast(),
            make: |t| command(t, [0.175; 3], [1.05, 0.0, 0.0]),
        },
        Case {
            name: "speed 1.6",
            kind: LimitKind::StrokeVelocity,
            gross: true,
            also: None,
            gap_ms: 45,
            params: fast(),
            make: |t| command(t, [0.175; 3], [0.0, -1.6, 0.0]),
        },
        // A margin of 174.5 mm leaves [174.5, 175.5] mm: 175.8 mm is in the margin (mild)
        // and 0.8 mm from the last command at 175 mm (no jump).
        Case {
            name: "stroke in the margin",
            kind: LimitKind::Stroke,
            gross: false,
            also: None,
            gap_ms: 1,
            params: WatchdogParams {
                stroke_margin_m: 0.1745,
                ..WatchdogParams::default()
            },
            make: |t| command(t, [0.1758, 0.175, 0.175], [0.0; 3]),
        },
        Case {
            name: "stroke out of range",
            kind: LimitKind::Stroke,
            gross: true,
            also: Some(LimitKind::Spike),
            gap_ms: 1,
            params: default(),
            make: |t| command(t, [0.175, 0.175, 0.3508], [0.0; 3]),
        },
    ]
}

#[test]
fn every_limit_is_counted_by_kind_and_a_gross_breach_faults_at_once() {
    for case in cases() {
        let mut wd = Watchdog::new(&case.params, &PlatformParams::default(), DT_S);
        let mut tick = still_to_active(&mut wd);
        assert_eq!(hits(&wd), vec![], "{}: before the injection", case.name);
        assert_eq!(wd.state(), WatchdogState::Active, "{}", case.name);
        for _ in 1..case.gap_ms {
            wd.step(tick * PERIOD_NS, None, None, None);
            tick += 1;
        }
        let bad = (case.make)(tick);
        let out = wd.step(tick * PERIOD_NS, None, Some(&bad), None);
        let mut expected = vec![(case.kind, 1)];
        if let Some(also) = case.also {
            expected.push((also, 1));
            expected.sort_by_key(|(k, _)| k.code());
        }
        assert_eq!(hits(&wd), expected, "{}", case.name);
        if case.gross {
            assert_eq!(wd.state(), WatchdogState::Fault, "{}", case.name);
            assert_eq!(out.status.fault_limit, case.kind.code(), "{}", case.name);
            assert_eq!(out.status.reason, TransitionReason::LimitFault.code());
        } else {
            assert_eq!(wd.state(), WatchdogState::Active, "{}", case.name);
            assert_eq!(out.status.fault_limit, u32::MAX, "{}", case.name);
        }
        // A refused command never reaches the path: it stays within one step of rest.
        for i in 0..3 {
            assert!(out.setpoint.stroke_m[i].is_finite(), "{}", case.name);
            assert!(out.setpoint.stroke_velocity_m_s[i].abs() <= 0.5 + 1e-9);
        }
    }
}

#[test]
fn every_mild_breach_that_persists_becomes_a_fault_of_its_kind() {
    for case in cases().into_iter().filter(|c| !c.gross && c.gap_ms == 1) {
        // A jump or an acceleration is judged against the last good command, so the
        // same command repeated is no longer one; persistence is for the other kinds.
        if matches!(case.kind, LimitKind::Spike | LimitKind::StrokeAcceleration) {
            continue;
        }
        let mut wd = Watchdog::new(&case.params, &PlatformParams::default(), DT_S);
        let first_tick = still_to_active(&mut wd);
        let persistent = u64::from(case.params.persistent_breach_commands);
        let mut faulted_after = None;
        for k in 1..=persistent + 5 {
            let tick = first_tick + k - 1;
            let bad = match case.kind {
                // Repeats of the last accepted tick.
                LimitKind::Sequence => still_command(tick - k),
                _ => (case.make)(tick),
            };
            wd.step(tick * PERIOD_NS, None, Some(&bad), None);
            if wd.state() == WatchdogState::Fault && faulted_after.is_none() {
                faulted_after = Some(k);
            }
        }
        assert_eq!(faulted_after, Some(persistent), "{}", case.name);
        assert_eq!(wd.limit_hits(case.kind), persistent + 5, "{}", case.name);
    }
}

#[test]
fn a_good_command_between_mild_breaches_restarts_the_persistence_count() {
    let mut wd = watchdog();
    let mut tick = still_to_active(&mut wd);
    let persistent = u64::from(WatchdogParams::default().persistent_breach_commands);
    for _ in 0..3 * persistent {
        let mut bad = still_command(tick);
        bad.reachable = 0;
        wd.step(tick * PERIOD_NS, None, Some(&bad), None);
        tick += 1;
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    assert_eq!(wd.limit_hits(LimitKind::Unreachable), 3 * persistent);
}

#[test]
fn roll_and_pitch_rate_limits_are_separate() {
    let params = WatchdogParams {
        max_roll_rate_deg_s: 20.0,
        max_pitch_rate_deg_s: 60.0,
        ..WatchdogParams::default()
    };
    let mut wd = Watchdog::new(&params, &PlatformParams::default(), DT_S);
    let mut tick = still_to_active(&mut wd);
    // 25 °/s: above the roll limit, below the pitch limit.
    let mut pitching = still_command(tick);
    pitching.rate.pitch_rad_s = 25.0_f64.to_radians();
    wd.step(tick * PERIOD_NS, None, Some(&pitching), None);
    assert_eq!(wd.limit_hits(LimitKind::TiltRate), 0);
    tick += 1;
    let mut rolling = still_command(tick);
    rolling.rate.roll_rad_s = 25.0_f64.to_radians();
    wd.step(tick * PERIOD_NS, None, Some(&rolling), None);
    assert_eq!(wd.limit_hits(LimitKind::TiltRate), 1);
    assert_eq!(wd.state(), WatchdogState::Active);
    // 31 °/s roll is beyond 1.5 × 20 °/s: gross, while 85 °/s pitch (< 1.5 × 60) is not.
    tick += 1;
    let mut pitching = still_command(tick);
    pitching.rate.pitch_rad_s = 85.0_f64.to_radians();
    wd.step(tick * PERIOD_NS, None, Some(&pitching), None);
    assert_eq!(wd.state(), WatchdogState::Active);
    tick += 1;
    let mut rolling = still_command(tick);
    rolling.rate.roll_rad_s = (-31.0_f64).to_radians();
    let out = wd.step(tick * PERIOD_NS, None, Some(&rolling), None);
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(out.status.fault_limit, LimitKind::TiltRate.code());
    assert_eq!(wd.limit_hits(LimitKind::TiltRate), 3);
}

/// Time the follower needs to park from `distance_m` away moving at `speed_m_s`: brake
/// at half the acceleration limit (the braking-distance cap plans with half), ramp the
/// acceleration at the jerk limit, cover the distance plus the braking overshoot at the
/// parking speed; plus `margin_s` for the final exponential approach.
fn park_time_bound_s(params: &WatchdogParams, distance_m: f64, speed_m_s: f64) -> f64 {
    let a = 0.5 * params.max_stroke_acceleration_m_s2;
    let vp = params.parking_speed_m_s;
    let ramps_s = 4.0 * params.max_stroke_acceleration_m_s2 / params.max_stroke_jerk_m_s3;
    let brake_s = (speed_m_s.abs() + vp) / a;
    let overshoot_m = speed_m_s * speed_m_s / (2.0 * a);
    brake_s + ramps_s + (distance_m + overshoot_m) / vp + 0.2
}

#[test]
fn a_fault_parks_at_the_middle_within_the_time_the_limits_allow_and_stays_latched() {
    let params = WatchdogParams::default();
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    // Run into the sine until actuator 1 is far out and moving.
    while (sine_command(tick).stroke_m[0] - 0.175).abs() < 0.035 {
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
    }
    let before = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    let distance_m = (before.setpoint.stroke_m[0] - 0.175).abs();
    let speed_m_s = before.setpoint.stroke_velocity_m_s[0];
    tick += 1;
    let mut bad = sine_command(tick);
    bad.stroke_m[0] = f64::INFINITY;
    wd.step(tick * PERIOD_NS, None, Some(&bad), None);
    assert_eq!(wd.state(), WatchdogState::Fault);
    let fault_tick = tick;
    let mut judge = PathJudge::new();
    let mut parked_tick = None;
    for _ in 0..20_000 {
        tick += 1;
        // Upstream is fine again and a start arrives: the fault stays latched.
        let operator = (tick == fault_tick + 100).then_some(OperatorCommandKind::Start);
        let out = wd.step(tick * PERIOD_NS, operator, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        assert_eq!(wd.state(), WatchdogState::Fault);
        if out.setpoint.mode == SetpointMode::Park.code() && parked_tick.is_none() {
            parked_tick = Some(tick);
            for s in &out.setpoint.stroke_m[..3] {
                assert!((s - 0.175).abs() <= 1e-4, "{s}");
            }
        }
    }
    judge.assert_within_limits();
    let park_s = (parked_tick.expect("parked") - fault_tick) as f64 * DT_S;
    let bound_s = park_time_bound_s(&params, distance_m, speed_m_s);
    // A lower bound too: the distance at the parking speed.
    let at_least_s = distance_m / params.parking_speed_m_s;
    assert!(
        park_s <= bound_s && park_s >= 0.9 * at_least_s,
        "parked in {park_s} s from {distance_m} m at {speed_m_s} m/s; bound {bound_s} s"
    );
    // Reset → parked (at the middle); start → soft start → active.
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Reset),
        None,
        None,
    );
    assert_eq!(wd.state(), WatchdogState::Parked);
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        Some(&sine_command(tick)),
        None,
    );
    assert_eq!(wd.state(), WatchdogState::SoftStart);
}

#[test]
fn after_a_restart_upstream_ticks_count_from_one_and_start_works_again() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Park),
        None,
        None,
    );
    let mut now_tick = tick;
    while wd.state() != WatchdogState::Parked {
        now_tick += 1;
        wd.step(now_tick * PERIOD_NS, None, None, None);
        assert!(now_tick < tick + 20_000);
    }
    // The restarted vehicle counts from 1; its origin times are fresh.
    let restarted = |k: u64, now_tick: u64| {
        let mut c = still_command(k);
        c.header.t_origin_ns = now_tick * PERIOD_NS;
        c
    };
    now_tick += 1;
    wd.step(
        now_tick * PERIOD_NS,
        None,
        Some(&restarted(1, now_tick)),
        None,
    );
    // Refused as going backwards while parked (counted; nothing is driven).
    assert_eq!(wd.limit_hits(LimitKind::Sequence), 1);
    assert_eq!(wd.state(), WatchdogState::Parked);
    now_tick += 1;
    wd.step(
        now_tick * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        Some(&restarted(2, now_tick)),
        None,
    );
    assert_eq!(wd.state(), WatchdogState::SoftStart);
    assert_eq!(wd.limit_hits(LimitKind::Sequence), 1);
    for k in 3..2000 {
        now_tick += 1;
        wd.step(
            now_tick * PERIOD_NS,
            None,
            Some(&restarted(k, now_tick)),
            None,
        );
    }
    assert_eq!(wd.limit_hits(LimitKind::Sequence), 1);
    assert_ne!(wd.state(), WatchdogState::Fault);
}

#[test]
fn parked_never_starts_by_itself() {
    let mut wd = watchdog();
    for tick in 1..5000 {
        let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
    }
    assert_eq!(wd.state(), WatchdogState::Parked);
}

// --- Driver-input freshness (an unplugged wheel, a stopped input process) ---

/// The driver publishes every 20 ms; the watchdog steps every 1 ms on sine commands.
/// Returns the tick after the driver's last input and the watchdog at that point.
fn active_with_a_driver(driver_stops_at_tick: u64) -> (Watchdog, u64) {
    let mut wd = watchdog();
    wd.note_driver_input(0);
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while tick < driver_stops_at_tick {
        if tick % 20 == 0 {
            wd.note_driver_input(tick * PERIOD_NS);
        }
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
    }
    (wd, tick)
}

#[test]
fn a_stale_driver_input_faults_with_its_own_kind_and_parks() {
    // Active after the 3 s soft start; the driver's last input at 4.0 s.
    let (mut wd, mut tick) = active_with_a_driver(4001);
    assert_eq!(wd.state(), WatchdogState::Active);
    assert_eq!(wd.limit_hits(LimitKind::DriverInputStale), 0);
    let last_input_ns = 4000 * PERIOD_NS;
    let limit_ns = (WatchdogParams::default().driver_input_stale_ms * 1e6) as u64;
    let mut judge = PathJudge::new();
    let mut fault_at_ns = None;
    let mut last = None;
    // The IK keeps commanding (the chain downstream of the driver is alive): only the
    // driver-input check can fault.
    while tick < 9000 {
        let now_ns = tick * PERIOD_NS;
        let out = wd.step(now_ns, None, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        if fault_at_ns.is_none() && wd.state() == WatchdogState::Fault {
            fault_at_ns = Some(now_ns);
        }
        last = Some(out);
        tick += 1;
    }
    // Faults on the first step more than 200 ms after the last input: at 4.201 s.
    let fault_at_ns = fault_at_ns.expect("faulted");
    assert_eq!(fault_at_ns, last_input_ns + limit_ns + PERIOD_NS);
    let status = last.expect("stepped").status;
    assert_eq!(status.reason, TransitionReason::StaleDriverInput.code());
    assert_eq!(status.fault_limit, LimitKind::DriverInputStale.code());
    assert_eq!(wd.limit_hits(LimitKind::DriverInputStale), 1);
    // It parks smoothly within the limits and ends at the middle, latched.
    judge.assert_within_limits();
    let setpoint = last.expect("stepped").setpoint;
    for stroke in &setpoint.stroke_m[..3] {
        assert!((stroke - 0.175).abs() < 1e-3, "{stroke}");
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
}

#[test]
fn a_fresh_driver_keeps_it_active_and_no_driver_at_all_is_not_checked() {
    // Inputs every 20 ms for 8 s: no fault.
    let (wd, _) = active_with_a_driver(8000);
    assert_eq!(wd.state(), WatchdogState::Active);
    assert_eq!(wd.limit_hits(LimitKind::DriverInputStale), 0);
    // Inputs every 199 ms (just inside the 200 ms limit): no fault either.
    let mut wd = watchdog();
    wd.note_driver_input(0);
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    for tick in 1..8000u64 {
        if tick % 199 == 0 {
            wd.note_driver_input(tick * PERIOD_NS);
        }
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // A run without a driver (recorded vehicle motion): the check is not armed.
    let mut wd = watchdog();
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    for tick in 1..6000u64 {
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // An older input noted late does not make the newest one older.
    let mut wd = watchdog();
    wd.note_driver_input(5_000);
    wd.note_driver_input(1_000);
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active && tick < 4000 {
        wd.note_driver_input(tick * PERIOD_NS);
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
}

#[test]
fn a_stale_driver_while_parked_does_not_fault() {
    let mut wd = watchdog();
    wd.note_driver_input(0);
    for tick in 1..2000u64 {
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Parked);
    assert_eq!(wd.limit_hits(LimitKind::DriverInputStale), 0);
}

/// Parking time from a park command at `t0`, stepping without commands every
/// `cadence_periods` periods (the shell's fallback wake-ups when upstream is silent).
fn park_time_s(cadence_periods: u64) -> f64 {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    // Away from the middle, moving: the sine is near its peak speed at the start.
    let t0_ns = tick * PERIOD_NS;
    let mut judge = PathJudge::with_period(cadence_periods as f64 * DT_S);
    let out = wd.step(t0_ns, Some(OperatorCommandKind::Park), None, None);
    judge.observe(&out.setpoint);
    let mut now_ns = t0_ns;
    while wd.state() != WatchdogState::Parked {
        now_ns += cadence_periods * PERIOD_NS;
        let out = wd.step(now_ns, None, None, None);
        judge.observe(&out.setpoint);
        assert!(now_ns - t0_ns < 60_000_000_000, "never parked");
    }
    judge.assert_within_limits();
    (now_ns - t0_ns) as f64 * 1e-9
}

#[test]
fn the_path_follows_real_time_however_sparsely_the_watchdog_is_stepped() {
    // Without commands the shell steps only every few periods; the path must still park
    // in the same time as when stepped every period (it once advanced at most two periods
    // a step, which made parking four times slower than its limits allow).
    let every_period_s = park_time_s(1);
    for cadence in [2, 4, 7] {
        let sparse_s = park_time_s(cadence);
        let step_s = cadence as f64 * DT_S;
        assert!(
            (sparse_s - every_period_s).abs() <= step_s + 2.0 * DT_S,
            "stepped every {cadence} periods: parked after {sparse_s} s, every period {every_period_s} s"
        );
    }
    assert!(every_period_s > 0.0);
}

#[test]
fn a_lost_or_silent_plc_link_counts_as_a_plc_that_does_not_follow() {
    let status = |link: PlcLinkState, plc: PlcState| PlcStatus {
        link_state: link.code(),
        plc_state: plc.code(),
        ..PlcStatus::default()
    };
    assert_eq!(
        plc_state_from_status(&status(PlcLinkState::Ok, PlcState::Active)),
        PlcState::Active
    );
    assert_eq!(
        plc_state_from_status(&status(PlcLinkState::Ok, PlcState::Fault)),
        PlcState::Fault
    );
    for link in [PlcLinkState::Timeout, PlcLinkState::NoStatusYet] {
        assert_eq!(
            plc_state_from_status(&status(link, PlcState::Active)),
            PlcState::Off,
            "{link:?}"
        );
    }
    let mut garbage = status(PlcLinkState::Ok, PlcState::Active);
    garbage.link_state = 9999;
    assert_eq!(plc_state_from_status(&garbage), PlcState::Off);

    // Driven with a silent link, the watchdog faults after the grace time and parks.
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let silent = Some(plc_state_from_status(&status(
        PlcLinkState::Timeout,
        PlcState::Active,
    )));
    let t_lost_ns = tick * PERIOD_NS;
    while wd.state() == WatchdogState::Active {
        tick += 1;
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), silent);
        assert!(
            tick * PERIOD_NS - t_lost_ns < 1_000_000_000,
            "never faulted"
        );
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
    let waited_ns = tick * PERIOD_NS - t_lost_ns;
    assert!(
        (PLC_NOT_FOLLOWING_NS..=PLC_NOT_FOLLOWING_NS + 2 * PERIOD_NS).contains(&waited_ns),
        "{waited_ns} ns"
    );
}
