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
}

impl PathJudge {
    fn new() -> Self {
        Self {
            previous: Vec::new(),
            max_speed: 0.0,
            max_accel: 0.0,
            max_jerk: 0.0,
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
                let v = (self.previous[k - 1][i] - self.previous[k - 2][i]) / DT_S;
                self.max_speed = self.max_speed.max(v.abs());
            }
            if k >= 3 {
                let a = (self.previous[k - 1][i] - 2.0 * self.previous[k - 2][i]
                    + self.previous[k - 3][i])
                    / (DT_S * DT_S);
                self.max_accel = self.max_accel.max(a.abs());
            }
            if k >= 4 {
                let j = (self.previous[k - 1][i] - 3.0 * self.previous[k - 2][i]
                    + 3.0 * self.previous[k - 3][i]
                    - self.previous[k - 4][i])
                    / (DT_S * DT_S * DT_S);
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
