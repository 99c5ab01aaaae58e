use super::*;
use shared_types::StartRefusal;

const PERIOD_NS: u64 = 1_000_000;
const DT_S: f64 = 1e-3;
/// The documented default of `watchdog.plc_not_following_ms` (100 ms), ns.
const PLC_NOT_FOLLOWING_NS: u64 = 100_000_000;

fn watchdog() -> Watchdog {
    Watchdog::new(&WatchdogParams::default(), &PlatformParams::default(), DT_S).unwrap()
}

/// A reachable command at `tick` (its origin the tick's time) with these strokes and stroke
/// velocities, as many actuators as given; its pose is left at neutral.
fn bare_command(tick: u64, strokes_m: &[f64], velocities_m_s: &[f64]) -> ActuatorCommand {
    let n = strokes_m.len();
    let mut command = ActuatorCommand {
        actuator_count: n as u32,
        reachable: 1,
        ..ActuatorCommand::default()
    };
    command.header.tick = tick;
    command.header.t_origin_ns = tick * PERIOD_NS;
    command.stroke_m[..n].copy_from_slice(strokes_m);
    command.stroke_velocity_m_s[..n].copy_from_slice(velocities_m_s);
    command
}

fn command(tick: u64, strokes_m: [f64; 3], velocities_m_s: [f64; 3]) -> ActuatorCommand {
    let mut command = bare_command(tick, &strokes_m, &velocities_m_s);
    // A consistent command reports the pose its strokes make, as the IK does.
    thread_local! {
        static FK: std::cell::RefCell<efds_ik::Ik> =
            std::cell::RefCell::new(efds_ik::Ik::new(&PlatformParams::default()).unwrap());
    }
    if let Ok(solution) = FK.with(|ik| ik.borrow_mut().forward(&strokes_m)) {
        command.pose = solution.pose;
    }
    command
}

/// A live PLC link reporting `state` with the actuators at the middle. Its publish time is
/// "never old" (the far future) so that one sample serves every step of a test; the age
/// check has its own test.
fn plc(state: PlcState) -> PlcStatus {
    let mut status = PlcStatus {
        link_state: PlcLinkState::Ok.code(),
        plc_state: state.code(),
        ..PlcStatus::default()
    };
    status.header.t_publish_ns = u64::MAX / 2;
    status.actual_stroke_m[..3].copy_from_slice(&[0.175; 3]);
    status
}

/// A driver input published at `published_ns`, no buttons.
fn driver_input(published_ns: u64) -> shared_types::DriverInput {
    let mut input = shared_types::DriverInput::default();
    input.header.t_publish_ns = published_ns;
    input
}

/// The command the IK makes for a pose (heave m, roll and pitch rad) and its roll and
/// pitch rates (rad/s): strokes and stroke velocities of the default rig.
fn pose_command(
    tick: u64,
    roll_rad: f64,
    pitch_rad: f64,
    rates_rad_s: [f64; 2],
) -> ActuatorCommand {
    thread_local! {
        static IK: std::cell::RefCell<efds_ik::Ik> =
            std::cell::RefCell::new(efds_ik::Ik::new(&PlatformParams::default()).unwrap());
    }
    let pose = shared_types::Pose6 {
        roll_rad,
        pitch_rad,
        ..shared_types::Pose6::default()
    };
    let rate = shared_types::PoseRate6 {
        roll_rad_s: rates_rad_s[0],
        pitch_rad_s: rates_rad_s[1],
        ..shared_types::PoseRate6::default()
    };
    let solution = IK.with(|ik| ik.borrow_mut().solve(&pose, &rate)).unwrap();
    let mut command = ActuatorCommand {
        actuator_count: 3,
        reachable: 1,
        pose: solution.pose,
        rate: solution.rate,
        ..ActuatorCommand::default()
    };
    command.header.tick = tick;
    command.header.t_origin_ns = tick * PERIOD_NS;
    command.stroke_m[..3].copy_from_slice(&solution.stroke_m[..3]);
    command.stroke_velocity_m_s[..3].copy_from_slice(&solution.stroke_velocity_m_s[..3]);
    command
}

/// A still command at 6.99° roll (just inside the 7° limit).
fn rolled_command(tick: u64) -> ActuatorCommand {
    pose_command(tick, 6.99_f64.to_radians(), 0.0, [0.0; 2])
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
    /// Forward kinematics of the approved strokes (an instance of its own), the last
    /// pose (roll, pitch), and the largest tilt and roll/pitch rates seen.
    fk: efds_ik::Ik,
    last_tilt: Option<(f64, f64)>,
    max_tilt_rad: f64,
    max_roll_rate_rad_s: f64,
    max_pitch_rate_rad_s: f64,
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
            fk: efds_ik::Ik::new(&PlatformParams::default()).unwrap(),
            last_tilt: None,
            max_tilt_rad: 0.0,
            max_roll_rate_rad_s: 0.0,
            max_pitch_rate_rad_s: 0.0,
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
        let pose = self
            .fk
            .forward(&s)
            .expect("approved strokes have a pose")
            .pose;
        self.max_tilt_rad = self
            .max_tilt_rad
            .max(pose.roll_rad.abs().max(pose.pitch_rad.abs()));
        if let Some((roll, pitch)) = self.last_tilt {
            self.max_roll_rate_rad_s = self
                .max_roll_rate_rad_s
                .max(((pose.roll_rad - roll) / self.dt_s).abs());
            self.max_pitch_rate_rad_s = self
                .max_pitch_rate_rad_s
                .max(((pose.pitch_rad - pitch) / self.dt_s).abs());
        }
        self.last_tilt = Some((pose.roll_rad, pose.pitch_rad));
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
        self.assert_attitude_within_limits();
    }

    /// Tilt and roll/pitch rates of the approved strokes (their forward kinematics).
    fn assert_attitude_within_limits(&self) {
        let params = WatchdogParams::default();
        assert!(
            self.max_tilt_rad <= params.max_tilt_rad() + 1e-9,
            "tilt {:.3}°",
            self.max_tilt_rad.to_degrees()
        );
        assert!(
            self.max_roll_rate_rad_s <= params.max_roll_rate_deg_s.to_radians() + 1e-9,
            "roll rate {:.2}°/s",
            self.max_roll_rate_rad_s.to_degrees()
        );
        assert!(
            self.max_pitch_rate_rad_s <= params.max_pitch_rate_deg_s.to_radians() + 1e-9,
            "pitch rate {:.2}°/s",
            self.max_pitch_rate_rad_s.to_degrees()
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
    run_to_active_with(wd, |_, _| {})
}

/// Start and step on the sine commands until active, calling `each` before every step
/// (e.g. a supervisor's heartbeat); returns the next tick.
fn run_to_active_with(wd: &mut Watchdog, mut each: impl FnMut(&mut Watchdog, u64)) -> u64 {
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active {
        each(wd, tick);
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
    let first_tick = active_on(&mut wd, rolled_command);
    let persistent = WatchdogParams::default().persistent_breach_commands as u64;
    for k in 1..=persistent {
        // Strokes at 7.05° roll: above 7°, below 1.5 × 7°.
        let tick = first_tick + k;
        let cmd = pose_command(tick, 7.05_f64.to_radians(), 0.0, [0.0; 2]);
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
fn e_stop_is_immediate_and_a_reset_leaves_the_platform_still_until_a_park() {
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
    for k in 1..500 {
        wd.step((tick + k) * PERIOD_NS, None, None, None);
    }
    let held = wd.step(
        (tick + 500) * PERIOD_NS,
        Some(OperatorCommandKind::Reset),
        None,
        None,
    );
    let mut judge = PathJudge::new();
    for k in 501..3000 {
        let out = wd.step((tick + k) * PERIOD_NS, None, None, None);
        judge.observe(&out.setpoint);
        assert_eq!(wd.state(), WatchdogState::Stopped);
        assert_eq!(
            out.setpoint.stroke_m, held.setpoint.stroke_m,
            "a reset moves nothing"
        );
        assert_eq!(out.setpoint.mode, SetpointMode::Hold.code());
    }
    judge.observe(
        &wd.step(
            (tick + 3000) * PERIOD_NS,
            Some(OperatorCommandKind::Park),
            None,
            None,
        )
        .setpoint,
    );
    for k in 3001..30_000 {
        judge.observe(&wd.step((tick + k) * PERIOD_NS, None, None, None).setpoint);
    }
    assert_eq!(wd.state(), WatchdogState::Parked);
    judge.assert_within_limits();
}

#[test]
fn park_command_returns_to_the_middle_and_reports_parked() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    assert_eq!(wd.park_path_time_s(), 0.0, "never left live motion yet");
    let mut judge = PathJudge::new();
    let out = wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Park),
        None,
        None,
    );
    let park_tick = tick;
    judge.observe(&out.setpoint);
    assert_eq!(wd.state(), WatchdogState::Parking);
    while wd.state() != WatchdogState::Parked {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        assert!(tick < 100_000);
    }
    judge.assert_within_limits();
    // Steps 1 ms apart: the published park time is the path's time from the park command
    // to arrival, one period per step (the park step itself included).
    let expected_s = (tick - park_tick + 1) as f64 * DT_S;
    assert!(
        (wd.park_path_time_s() - expected_s).abs() <= 1.5 * DT_S,
        "{} s vs {expected_s} s",
        wd.park_path_time_s()
    );
    let out = wd.step((tick + 1) * PERIOD_NS, None, None, None);
    assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
    assert_eq!(out.status.reason, TransitionReason::ParkDone.code());
    // Frozen once arrived, and published.
    let frozen_ns = out.status.park_path_time_ns;
    assert!((frozen_ns as f64 * 1e-9 - expected_s).abs() <= 1.5 * DT_S);
    let later = wd.step((tick + 500) * PERIOD_NS, None, None, None);
    assert_eq!(later.status.park_path_time_ns, frozen_ns);
    for s in &out.setpoint.stroke_m[..3] {
        assert!((s - 0.175).abs() <= 1e-4);
    }
}

#[test]
fn a_plc_fault_parks_the_platform() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    wd.step(tick * PERIOD_NS, None, None, Some(&plc(PlcState::Fault)));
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
    // The path moved on over the stall as its own tracking did, within the speed limit
    // over the time its stamps say passed.
    let stamp_gap_s =
        (out.setpoint.header.t_origin_ns - before.setpoint.header.t_origin_ns) as f64 * 1e-9;
    let speed_limit_m_s = WatchdogParams::default().max_stroke_speed_m_s;
    for i in 0..3 {
        let moved_m = (out.setpoint.stroke_m[i] - before.setpoint.stroke_m[i]).abs();
        assert!(
            moved_m <= speed_limit_m_s * stamp_gap_s + 1e-12,
            "{moved_m}"
        );
    }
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
            Some(&plc(PlcState::Parking)),
        );
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // The PLC follows again: the grace restarts.
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        None,
        Some(&sine_command(tick)),
        Some(&plc(PlcState::Active)),
    );
    for _ in 0..100 {
        tick += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(&plc(PlcState::Parked)),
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
            Some(&plc(PlcState::Parked)),
        ));
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(
        out.map(|o| o.status.reason),
        Some(TransitionReason::PlcFault.code())
    );
    // The watchdog is the one that tells the PLC (plc-udp only forwards): park, from the
    // fault on, while the PLC parks, though the path is not at the middle yet; a PLC that
    // follows again is driven along the fault's own path (mode active) to the middle.
    assert_eq!(
        out.map(|o| o.setpoint.mode),
        Some(SetpointMode::Park.code())
    );
    for plc_state in [PlcState::Parking, PlcState::Parked, PlcState::Off] {
        tick += 1;
        let out = wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(&plc(plc_state)),
        );
        assert_eq!(
            out.setpoint.mode,
            SetpointMode::Park.code(),
            "{plc_state:?}"
        );
    }
    tick += 1;
    let out = wd.step(
        tick * PERIOD_NS,
        None,
        Some(&sine_command(tick)),
        Some(&plc(PlcState::Active)),
    );
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(out.setpoint.mode, SetpointMode::Active.code());
}

/// A still command at the middle (the platform at rest).
fn still_command(tick: u64) -> ActuatorCommand {
    command(tick, [0.175; 3], [0.0; 3])
}

/// Run a watchdog with `params` to active on still commands; returns the next tick.
fn still_to_active(wd: &mut Watchdog) -> u64 {
    active_on(wd, still_command)
}

/// Run a watchdog to active on the commands `make` gives, then 500 ms more so that the
/// path has arrived; returns the next tick.
fn active_on(wd: &mut Watchdog, make: fn(u64) -> ActuatorCommand) -> u64 {
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active {
        wd.step(tick * PERIOD_NS, None, Some(&make(tick)), None);
        tick += 1;
        assert!(tick < 10_000);
    }
    for _ in 0..500 {
        wd.step(tick * PERIOD_NS, None, Some(&make(tick)), None);
        tick += 1;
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
    /// The commands that bring it to active before the injection.
    prelude: fn(u64) -> ActuatorCommand,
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
        prelude: still_command,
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
        // 100 ms ahead of the clock, with a +100 mm step: refused (counted as a future
        // origin and a spike), gross for the jump, and the fault is named by the gross
        // kind (a mild one found first does not name it).
        Case {
            name: "future origin with a step",
            kind: LimitKind::Spike,
            gross: true,
            also: Some(LimitKind::FutureOrigin),
            gap_ms: 1,
            params: default(),
            prelude: still_command,
            make: |t| {
                let mut c = command(t, [0.275; 3], [0.0; 3]);
                c.header.t_origin_ns = t * PERIOD_NS + 100 * PERIOD_NS;
                c
            },
        },
        case("future origin", LimitKind::FutureOrigin, false, |t| {
            let mut c = still_command(t);
            c.header.t_origin_ns = t * PERIOD_NS + 5 * PERIOD_NS;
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
        // Tilt is what the strokes make: from 6.99° roll, 7.05° is 0.5 mm of stroke away
        // (no jump) and mildly above 7°; 11° is gross (and a jump).
        Case {
            name: "tilt 7.05°",
            kind: LimitKind::Tilt,
            gross: false,
            also: None,
            gap_ms: 1,
            params: default(),
            prelude: rolled_command,
            make: |t| pose_command(t, 7.05_f64.to_radians(), 0.0, [0.0; 2]),
        },
        Case {
            name: "tilt 11°",
            kind: LimitKind::Tilt,
            gross: true,
            also: Some(LimitKind::Spike),
            gap_ms: 1,
            params: default(),
            prelude: rolled_command,
            make: |t| pose_command(t, 11.0_f64.to_radians(), 0.0, [0.0; 2]),
        },
        // Tilt rate is what the stroke velocities make (after 45 ms of silence, so that
        // the step in velocity is no acceleration breach).
        Case {
            name: "roll rate 40°/s",
            kind: LimitKind::TiltRate,
            gross: false,
            also: None,
            gap_ms: 45,
            params: default(),
            prelude: still_command,
            make: |t| pose_command(t, 0.0, 0.0, [40.0_f64.to_radians(), 0.0]),
        },
        Case {
            name: "pitch rate 50°/s",
            kind: LimitKind::TiltRate,
            gross: true,
            also: None,
            gap_ms: 45,
            params: default(),
            prelude: still_command,
            make: |t| pose_command(t, 0.0, 0.0, [0.0, (-50.0_f64).to_radians()]),
        },
        // A command that reports a tilt its strokes do not make (and one that reports a
        // neutral pose while its strokes tilt: the foreign publisher of the safety review).
        case("reported tilt only", LimitKind::PoseMismatch, true, |t| {
            let mut c = still_command(t);
            c.pose.roll_rad = 7.5_f64.to_radians();
            c
        }),
        // 7.05° is a mild tilt breach; the neutral pose it claims is a gross mismatch,
        // which names the fault.
        Case {
            name: "neutral pose, tilted strokes",
            kind: LimitKind::PoseMismatch,
            gross: true,
            also: Some(LimitKind::Tilt),
            gap_ms: 1,
            params: default(),
            prelude: rolled_command,
            make: |t| {
                let mut c = pose_command(t, 7.05_f64.to_radians(), 0.0, [0.0; 2]);
                c.pose = shared_types::Pose6::default();
                c
            },
        },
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
            prelude: still_command,
            make: |t| command(t, [0.175; 3], [1.05; 3]), // heave: no tilt rate
        },
        Case {
            name: "speed 1.6",
            kind: LimitKind::StrokeVelocity,
            gross: true,
            also: None,
            gap_ms: 45,
            params: fast(),
            prelude: still_command,
            make: |t| command(t, [0.175; 3], [-1.6; 3]),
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
            prelude: still_command,
            make: |t| command(t, [0.1758, 0.175, 0.175], [0.0; 3]),
        },
        Case {
            name: "stroke out of range",
            kind: LimitKind::Stroke,
            gross: true,
            also: Some(LimitKind::Spike),
            gap_ms: 1,
            params: default(),
            prelude: still_command,
            make: |t| command(t, [0.3508; 3], [0.0; 3]),
        },
    ]
}

#[test]
fn every_limit_is_counted_by_kind_and_a_gross_breach_faults_at_once() {
    for case in cases() {
        let mut wd = Watchdog::new(&case.params, &PlatformParams::default(), DT_S).unwrap();
        let mut tick = active_on(&mut wd, case.prelude);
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
        let mut wd = Watchdog::new(&case.params, &PlatformParams::default(), DT_S).unwrap();
        let first_tick = active_on(&mut wd, case.prelude);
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
    // A high acceleration limit and 45 ms between the commands: the steps in stroke
    // velocity are no acceleration breach, only the rates are judged.
    let params = WatchdogParams {
        max_roll_rate_deg_s: 20.0,
        max_pitch_rate_deg_s: 60.0,
        max_stroke_acceleration_m_s2: 100.0,
        park_after_stale_ms: 500.0,
        ..WatchdogParams::default()
    };
    let mut wd = Watchdog::new(&params, &PlatformParams::default(), DT_S).unwrap();
    let mut tick = still_to_active(&mut wd);
    let mut inject = |wd: &mut Watchdog, rates: [f64; 2]| {
        for _ in 1..45 {
            wd.step(tick * PERIOD_NS, None, None, None);
            tick += 1;
        }
        let command = pose_command(tick, 0.0, 0.0, rates.map(f64::to_radians));
        let out = wd.step(tick * PERIOD_NS, None, Some(&command), None);
        tick += 1;
        out
    };
    // 25 °/s: above the roll limit, below the pitch limit.
    inject(&mut wd, [0.0, 25.0]);
    assert_eq!(wd.limit_hits(LimitKind::TiltRate), 0);
    inject(&mut wd, [25.0, 0.0]);
    assert_eq!(wd.limit_hits(LimitKind::TiltRate), 1);
    assert_eq!(wd.state(), WatchdogState::Active);
    // 31 °/s roll is beyond 1.5 × 20 °/s: gross, while 85 °/s pitch (< 1.5 × 60) is not.
    inject(&mut wd, [0.0, 85.0]);
    assert_eq!(wd.state(), WatchdogState::Active);
    let out = inject(&mut wd, [-31.0, 0.0]);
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
    wd.note_driver_input(&driver_input(0));
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while tick < driver_stops_at_tick {
        if tick.is_multiple_of(20) {
            wd.note_driver_input(&driver_input(tick * PERIOD_NS));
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
    wd.note_driver_input(&driver_input(0));
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    for tick in 1..8000u64 {
        if tick % 199 == 0 {
            wd.note_driver_input(&driver_input(tick * PERIOD_NS));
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
    wd.note_driver_input(&driver_input(5_000));
    wd.note_driver_input(&driver_input(1_000));
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active && tick < 4000 {
        wd.note_driver_input(&driver_input(tick * PERIOD_NS));
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
}

#[test]
fn a_stale_driver_while_parked_does_not_fault() {
    let mut wd = watchdog();
    wd.note_driver_input(&driver_input(0));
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
    let silent_status = status(PlcLinkState::Timeout, PlcState::Active);
    let silent = Some(&silent_status);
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

/// The approved path keeps the attitude limits on its own strokes. After 40 ms of
/// silence a command 20 mm away on two actuators in opposite directions is accepted (1 m/s
/// × 41 ms allows 41 mm), and each axis alone would chase it at up to 1 m/s: about 80–95
/// °/s of roll or pitch. The path tilts at most at the rate limit, then stops at the
/// tilt the command asks, with every stroke limit kept.
#[test]
fn the_path_chasing_a_command_keeps_the_tilt_rate_on_its_strokes() {
    let mut wd = watchdog();
    let mut tick = still_to_active(&mut wd);
    let mut judge = PathJudge::new();
    for _ in 0..40 {
        judge.observe(&wd.step(tick * PERIOD_NS, None, None, None).setpoint);
        tick += 1;
    }
    let target = |t| command(t, [0.175, 0.195, 0.155], [0.0; 3]);
    for _ in 0..800 {
        let out = wd.step(tick * PERIOD_NS, None, Some(&target(tick)), None);
        judge.observe(&out.setpoint);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    assert_eq!(hits(&wd), vec![]);
    judge.assert_within_limits();
    // It really tilted that far, at close to the limit (not by standing still).
    let wanted = target(tick).pose;
    let reached = wd.approved_pose().unwrap();
    assert!(
        (reached.roll_rad - wanted.roll_rad).abs() < 1e-4,
        "{reached:?} vs {wanted:?}"
    );
    assert!(
        (reached.pitch_rad - wanted.pitch_rad).abs() < 1e-4,
        "{reached:?} vs {wanted:?}"
    );
    let fastest = judge.max_roll_rate_rad_s.max(judge.max_pitch_rate_rad_s);
    assert!(
        fastest > 20.0_f64.to_radians(),
        "{:.1}°/s",
        fastest.to_degrees()
    );
}

/// Commands beyond the tilt limit are refused, and a path that is pushed toward it
/// (accepted commands just inside, then silence, then a command at the limit) stops
/// inside the limit without exceeding the tilt rate.
#[test]
fn the_path_never_tilts_beyond_the_limit() {
    let mut wd = watchdog();
    let mut tick = still_to_active(&mut wd);
    let mut judge = PathJudge::new();
    // Strokes whose roll is 6.99°, reached from neutral after a silence: the path rolls
    // at the rate limit toward it and must stop in time.
    for _ in 0..49 {
        judge.observe(&wd.step(tick * PERIOD_NS, None, None, None).setpoint);
        tick += 1;
    }
    // 6.99° is more stroke than 49 ms allow; approach it in steps the spike check takes.
    for k in 0..3000u64 {
        let fraction = ((k as f64 + 1.0) / 200.0).min(1.0);
        let cmd = pose_command(tick, fraction * 6.99_f64.to_radians(), 0.0, [0.0; 2]);
        judge.observe(&wd.step(tick * PERIOD_NS, None, Some(&cmd), None).setpoint);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active, "{:?}", hits(&wd));
    judge.assert_within_limits();
    assert!(judge.max_tilt_rad > 6.9_f64.to_radians());
}

/// A command cruising at 0.9 m/s toward the upper stroke margin that then stops coming
/// (or turns NaN) near 330 mm: the path brakes within the stroke acceleration and jerk
/// limits and stays inside [min + margin, max − margin]; it never stops dead at the margin.
#[test]
fn cruising_into_the_stroke_margin_then_silence_or_nan_brakes_within_the_limits() {
    for ending in ["silence", "nan"] {
        let mut wd = watchdog();
        let mut tick = still_to_active(&mut wd);
        let mut judge = PathJudge::new();
        // Heave up (all three actuators: no tilt) from 0.175 m, accelerating at 10 m/s²
        // to 0.9 m/s, then cruising to 0.33 m.
        let speed_m_s = 0.9;
        let (mut s, mut v) = (0.175, 0.0);
        while s <= 0.33 {
            v = (v + 10.0 * DT_S).min(speed_m_s);
            s += v * DT_S;
            let cmd = command(tick, [s; 3], [v; 3]);
            judge.observe(&wd.step(tick * PERIOD_NS, None, Some(&cmd), None).setpoint);
            tick += 1;
        }
        assert_eq!(wd.state(), WatchdogState::Active, "{:?}", hits(&wd));
        let last = judge.previous[judge.previous.len() - 1][0];
        assert!(last > 0.32, "the path cruised to {last} m");
        let nan = {
            let mut c = command(tick, [0.33; 3], [speed_m_s; 3]);
            c.stroke_m[1] = f64::NAN;
            c
        };
        for k in 0..3000 {
            let command = (ending == "nan" && k == 0).then_some(&nan);
            judge.observe(&wd.step(tick * PERIOD_NS, None, command, None).setpoint);
            tick += 1;
        }
        assert_eq!(wd.state(), WatchdogState::Fault, "{ending}");
        judge.assert_within_limits();
    }
}

/// A PLC at the middle reporting `state`, with one actual stroke `offset_m` from it.
fn plc_at(state: PlcState, offset_m: f64) -> PlcStatus {
    let mut status = plc(state);
    status.actual_stroke_m[0] += offset_m;
    status
}

/// The PLC's own e-stop, pressed while active and while parked, is an e-stop here: the
/// watchdog sends nothing but e-stop until an operator reset, the reset goes out as its
/// own mode until the PLC has left e-stop, and then nothing moves: a start is refused
/// away from the middle, only a park drives home (the PLC parks by itself), and motion
/// needs a start after that.
#[test]
fn a_plc_e_stop_stays_an_e_stop_until_an_operator_reset_and_a_reset_moves_nothing() {
    for while_active in [true, false] {
        let mut wd = watchdog();
        let mut tick = if while_active {
            run_to_active(&mut wd)
        } else {
            let out = wd.step(PERIOD_NS, None, None, Some(&plc(PlcState::Parked)));
            assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
            2
        };
        let estop = plc_at(PlcState::EStop, 0.01);
        for _ in 0..500 {
            let out = wd.step(
                tick * PERIOD_NS,
                None,
                Some(&sine_command(tick)),
                Some(&estop),
            );
            tick += 1;
            assert_eq!(wd.state(), WatchdogState::EStop);
            assert_eq!(out.status.reason, TransitionReason::PlcEStop.code());
            assert_eq!(
                out.setpoint.mode,
                SetpointMode::EStop.code(),
                "never released by the host"
            );
        }
        // A start while in e-stop is refused.
        let out = wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Start),
            None,
            Some(&estop),
        );
        tick += 1;
        assert_eq!(wd.state(), WatchdogState::EStop);
        assert_eq!(out.status.start_refusal, StartRefusal::NotParked.code());
        // The operator's reset: the reset mode goes out while the PLC is still in e-stop.
        let out = wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Reset),
            None,
            Some(&estop),
        );
        tick += 1;
        assert_eq!(out.setpoint.mode, SetpointMode::Reset.code());
        let out = wd.step(tick * PERIOD_NS, None, None, Some(&estop));
        tick += 1;
        assert_eq!(out.setpoint.mode, SetpointMode::Reset.code());
        // The PLC left e-stop, still and off the middle: the watchdog holds.
        let off = plc_at(PlcState::Off, 0.01);
        let expected = if while_active {
            WatchdogState::Stopped
        } else {
            WatchdogState::Parked
        };
        for _ in 0..200 {
            let out = wd.step(
                tick * PERIOD_NS,
                None,
                Some(&sine_command(tick)),
                Some(&off),
            );
            tick += 1;
            assert_eq!(wd.state(), expected);
            let mode = out.setpoint.mode;
            assert!(
                mode == SetpointMode::Hold.code() || mode == SetpointMode::Park.code(),
                "mode {mode} after a reset"
            );
        }
        // Start away from the middle is refused, whatever the state.
        let out = wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Start),
            Some(&sine_command(tick)),
            Some(&off),
        );
        tick += 1;
        assert!(matches!(
            wd.state(),
            WatchdogState::Stopped | WatchdogState::Parked
        ));
        assert_ne!(out.status.start_refusal, StartRefusal::None.code());
        // Park: the PLC drives home by itself, then a start moves again.
        let out = wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Park),
            None,
            Some(&off),
        );
        tick += 1;
        assert_eq!(out.setpoint.mode, SetpointMode::Park.code());
        let parked = plc(PlcState::Parked);
        for _ in 0..20_000 {
            wd.step(
                tick * PERIOD_NS,
                None,
                Some(&sine_command(tick)),
                Some(&parked),
            );
            tick += 1;
            if wd.state() == WatchdogState::Parked {
                break;
            }
        }
        assert_eq!(wd.state(), WatchdogState::Parked);
        wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Start),
            Some(&sine_command(tick)),
            Some(&parked),
        );
        tick += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(&parked),
        );
        assert_eq!(wd.state(), WatchdogState::SoftStart);
    }
}

/// A PLC drive fault faults the watchdog, the PLC is never sent active, and only the
/// operator's reset (carried as the reset mode) clears it.
#[test]
fn a_plc_drive_fault_is_never_driven_and_only_a_reset_clears_it() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let fault = plc(PlcState::Fault);
    for _ in 0..3000 {
        let out = wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(&fault),
        );
        tick += 1;
        assert_eq!(wd.state(), WatchdogState::Fault);
        assert_eq!(out.setpoint.mode, SetpointMode::Hold.code());
    }
    let out = wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Reset),
        None,
        Some(&fault),
    );
    tick += 1;
    assert_eq!(out.setpoint.mode, SetpointMode::Reset.code());
    // The path held with the PLC (off the middle): still, until a park.
    let out = wd.step(
        tick * PERIOD_NS,
        None,
        None,
        Some(&plc_at(PlcState::Off, 0.01)),
    );
    assert_eq!(wd.state(), WatchdogState::Stopped);
    assert_eq!(out.setpoint.mode, SetpointMode::Hold.code());
}

/// Start needs the PLC parked at the middle (within `start_plc_tolerance_m`) and a fresh
/// command within `start_request_timeout_ms`; else it is refused with the reason, and a
/// late command does not start motion.
#[test]
fn a_start_needs_the_plc_parked_at_the_middle_and_expires() {
    let params = WatchdogParams::default();
    // PLC parking, not parked.
    let mut wd = watchdog();
    let parking = plc(PlcState::Parking);
    wd.step(
        PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        Some(&parking),
    );
    for tick in 2..100 {
        let out = wd.step(
            tick * PERIOD_NS,
            None,
            Some(&still_command(tick)),
            Some(&parking),
        );
        assert_eq!(wd.state(), WatchdogState::Parked);
        assert_eq!(out.status.start_refusal, StartRefusal::PlcNotParked.code());
    }
    // Parked, but 1 mm off the middle (tolerance 0.5 mm).
    let mut wd = watchdog();
    let off = plc_at(PlcState::Parked, 0.001);
    wd.step(
        PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        Some(&off),
    );
    let out = wd.step(2 * PERIOD_NS, None, Some(&still_command(2)), Some(&off));
    assert_eq!(wd.state(), WatchdogState::Parked);
    assert_eq!(
        out.status.start_refusal,
        StartRefusal::PlcNotAtMiddle.code()
    );
    // Parked at the middle, but upstream dead for longer than the start timeout: the
    // request expires, and commands coming back later do not start anything.
    let mut wd = watchdog();
    let parked = plc(PlcState::Parked);
    wd.step(
        PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        Some(&parked),
    );
    let timeout_ticks = (params.start_request_timeout_ms as u64) + 5;
    for tick in 2..timeout_ticks {
        wd.step(tick * PERIOD_NS, None, None, Some(&parked));
    }
    for tick in timeout_ticks..timeout_ticks + 500 {
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&still_command(tick)),
            Some(&parked),
        );
        assert_eq!(
            wd.state(),
            WatchdogState::Parked,
            "a stale start began at {tick}"
        );
    }
    // Within the tolerance: the soft start begins where the PLC reports the strokes.
    let mut wd = watchdog();
    let near = plc_at(PlcState::Parked, 0.0004);
    wd.step(
        PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        Some(&near),
    );
    let out = wd.step(2 * PERIOD_NS, None, Some(&still_command(2)), Some(&near));
    assert_eq!(wd.state(), WatchdogState::SoftStart);
    assert!(
        (out.setpoint.stroke_m[0] - 0.1754).abs() < 1e-4,
        "{}",
        out.setpoint.stroke_m[0]
    );
}

/// An e-stop that arrives with other commands in the same wake-up is applied first, and
/// a flood of other operator commands cannot push it out; the flood is counted.
#[test]
fn no_e_stop_is_ever_lost_in_a_flood_of_operator_commands() {
    let mut wd = watchdog();
    let tick = run_to_active(&mut wd);
    for k in 0..100 {
        wd.push_operator(if k % 2 == 0 {
            OperatorCommandKind::Start
        } else {
            OperatorCommandKind::Reset
        });
        if k == 37 {
            wd.push_operator(OperatorCommandKind::EStop);
        }
    }
    wd.push_operator(OperatorCommandKind::Start);
    let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    assert_eq!(wd.state(), WatchdogState::EStop);
    assert_eq!(out.setpoint.mode, SetpointMode::EStop.code());
    // Of the 38 before the e-stop, 30 overflowed the queue (the rest were superseded by
    // it); of the 63 after it, 7 fit beside it.
    let queue = OPERATOR_QUEUE as u32;
    assert_eq!(
        out.status.operator_commands_dropped,
        (38 - queue) + (63 - (queue - 1))
    );
    // E-stop button and operator start in the same millisecond: e-stop.
    let mut wd = watchdog();
    wd.step(0, None, None, None);
    let mut input = driver_input(PERIOD_NS);
    input.header.sequence = 1;
    wd.note_driver_input(&input);
    input.header.sequence = 2;
    input.buttons = shared_types::buttons::ESTOP;
    wd.note_driver_input(&input);
    wd.step(
        2 * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        Some(&still_command(2)),
        None,
    );
    assert_eq!(wd.state(), WatchdogState::EStop);
}

/// A button counts on its rising edge between consecutive inputs of one publisher: a
/// restarted input (its sequence starts again) that holds START does not start motion.
#[test]
fn a_start_button_held_by_a_restarted_input_starts_nothing() {
    let mut wd = watchdog();
    let mut input = driver_input(PERIOD_NS);
    input.header.sequence = 500;
    wd.note_driver_input(&input);
    // The input process restarts; its first input holds START.
    input.header.sequence = 1;
    input.buttons = shared_types::buttons::START;
    wd.note_driver_input(&input);
    for tick in 1..100 {
        input.header.sequence += 1;
        input.header.t_publish_ns = tick * PERIOD_NS;
        wd.note_driver_input(&input);
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
        assert_eq!(wd.state(), WatchdogState::Parked);
    }
    // Released and pressed again: a real edge starts.
    input.header.sequence += 1;
    input.buttons = 0;
    wd.note_driver_input(&input);
    input.header.sequence += 1;
    input.buttons = shared_types::buttons::START;
    wd.note_driver_input(&input);
    wd.step(100 * PERIOD_NS, None, Some(&still_command(100)), None);
    assert_eq!(wd.state(), WatchdogState::SoftStart);
}

/// A frozen plc-udp: its last PlcStatus said the PLC follows, but the sample ages. Older
/// than `plc_status_max_age_ms` it is a PLC that does not follow, and after the grace time
/// the watchdog faults and parks.
#[test]
fn a_frozen_plc_status_is_a_plc_that_does_not_follow() {
    let params = WatchdogParams::default();
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    let mut frozen = plc(PlcState::Active);
    frozen.header.t_publish_ns = tick * PERIOD_NS;
    let frozen_at_ns = tick * PERIOD_NS;
    while wd.state() == WatchdogState::Active {
        tick += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&sine_command(tick)),
            Some(&frozen),
        );
        assert!(
            tick * PERIOD_NS - frozen_at_ns < 1_000_000_000,
            "never faulted"
        );
    }
    assert_eq!(wd.state(), WatchdogState::Fault);
    let waited_ns = tick * PERIOD_NS - frozen_at_ns;
    let age_ns = (params.plc_status_max_age_ms * 1e6) as u64;
    assert!(
        (age_ns + PLC_NOT_FOLLOWING_NS..=age_ns + PLC_NOT_FOLLOWING_NS + 3 * PERIOD_NS)
            .contains(&waited_ns),
        "{waited_ns} ns"
    );
}

/// The setpoints' stamps are the stream's clock, which a PLC (and plc-sim) judges speed
/// on: they never go back, and the path between two setpoints fits in the time between
/// their stamps. The case: a step on the watchdog's own clock (no command in time), then
/// a late command whose origin is before that stamp, then one stamped just after it. The
/// path used to cover each step's wall-clock gap (1 ms) while the stamps (after plc-udp
/// kept them from going back) were 0 and 10 µs apart: 12 m/s as the PLC judged it.
#[test]
fn the_path_between_two_setpoints_fits_in_the_time_between_their_stamps() {
    let mut wd = watchdog();
    let t = run_to_active(&mut wd);
    // Let the path come up to speed on the sine first.
    let mut tick = t;
    for _ in 0..400 {
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        tick += 1;
    }
    let mut outputs = Vec::new();
    let last = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    outputs.push(last.setpoint);
    // wall +2 ms: nothing came; the watchdog steps on its own clock.
    outputs.push(wd.step((tick + 2) * PERIOD_NS, None, None, None).setpoint);
    // wall +3 ms: the command of tick + 1 arrives late (origin 2 ms before the last stamp).
    let late = sine_command(tick + 1);
    outputs.push(
        wd.step((tick + 3) * PERIOD_NS, None, Some(&late), None)
            .setpoint,
    );
    // wall +4 ms: a command stamped 10 µs after the own-clock step.
    let mut close = sine_command(tick + 2);
    close.header.t_origin_ns = (tick + 2) * PERIOD_NS + 10_000;
    outputs.push(
        wd.step((tick + 4) * PERIOD_NS, None, Some(&close), None)
            .setpoint,
    );
    // Then the chain is back on time.
    for k in 3..50 {
        let command = sine_command(tick + k);
        outputs.push(
            wd.step((tick + k + 2) * PERIOD_NS, None, Some(&command), None)
                .setpoint,
        );
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    let speed_limit_m_s = WatchdogParams::default().max_stroke_speed_m_s;
    let mut moved_m = 0.0_f64;
    for (k, pair) in outputs.windows(2).enumerate() {
        let (before, after) = (&pair[0], &pair[1]);
        assert!(
            after.header.t_origin_ns >= before.header.t_origin_ns,
            "step {k}: the stamp went back"
        );
        let dt_s = (after.header.t_origin_ns - before.header.t_origin_ns) as f64 * 1e-9;
        for i in 0..3 {
            let ds_m = (after.stroke_m[i] - before.stroke_m[i]).abs();
            moved_m = moved_m.max(ds_m);
            assert!(
                ds_m <= speed_limit_m_s * dt_s + 1e-12,
                "step {k}, actuator {i}: {ds_m} m in {dt_s} s of stamps"
            );
        }
    }
    // The case is not vacuous: the path does move (about 0.1 mm per period on the sine).
    assert!(moved_m > 5e-5, "{moved_m}");
}

/// The documented default of `watchdog.supervisor_timeout_ms` (500 ms), ns.
const SUPERVISOR_TIMEOUT_NS: u64 = 500_000_000;

/// Drive a supervised watchdog to active with the supervisor beating every 20 ms.
fn supervised_to_active(wd: &mut Watchdog) -> u64 {
    wd.supervise(0);
    wd.note_supervisor_beat(0);
    run_to_active_with(wd, |wd, tick| {
        if tick.is_multiple_of(20) {
            wd.note_supervisor_beat(tick * PERIOD_NS);
        }
    })
}

/// Drive `steps` more ticks of the sine with the supervisor beating every 20 ms (the path
/// moves away from the middle); returns the last tick.
fn drive_supervised(wd: &mut Watchdog, mut tick: u64, steps: u64) -> u64 {
    for _ in 0..steps {
        tick += 1;
        if tick.is_multiple_of(20) {
            wd.note_supervisor_beat(tick * PERIOD_NS);
        }
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    }
    tick
}

#[test]
fn a_silent_supervisor_parks_the_platform_and_blocks_a_start_until_it_beats_again() {
    let mut wd = watchdog();
    let mut tick = supervised_to_active(&mut wd);
    // The supervisor stops (SIGSTOP) right after a beat at `last_beat`.
    let last_beat = tick;
    wd.note_supervisor_beat(last_beat * PERIOD_NS);
    let mut judge = PathJudge::new();
    while wd.state() == WatchdogState::Active {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        assert!(tick < last_beat + 10_000);
    }
    // Parks (not a fault) just after the timeout, named by its own reason.
    let silent_ns = (tick - last_beat) * PERIOD_NS;
    assert!(
        silent_ns > SUPERVISOR_TIMEOUT_NS && silent_ns <= SUPERVISOR_TIMEOUT_NS + 2 * PERIOD_NS,
        "parked after {silent_ns} ns of silence"
    );
    assert_eq!(wd.state(), WatchdogState::Parking);
    let out = wd.step((tick + 1) * PERIOD_NS, None, None, None);
    judge.observe(&out.setpoint);
    assert_eq!(out.status.reason, TransitionReason::SupervisorLost.code());
    tick += 1;
    while wd.state() != WatchdogState::Parked {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        judge.observe(&out.setpoint);
        assert!(tick < last_beat + 100_000);
    }
    judge.assert_within_limits();
    judge.assert_attitude_within_limits();
    // Still silent: a start is refused with the reason.
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        None,
    );
    for _ in 0..5 {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
        assert_eq!(
            out.status.start_refusal,
            StartRefusal::SupervisorLost.code()
        );
    }
    assert_eq!(wd.state(), WatchdogState::Parked);
    // Not gone, only silent: the watchdog does not leave.
    assert!(!wd.may_leave());
    // The refused start expires while the supervisor is still silent.
    let expiry_ticks = (WatchdogParams::default().start_request_timeout_ms as u64) + 10;
    for _ in 0..expiry_ticks {
        tick += 1;
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
    }
    // The supervisor beats again (SIGCONT): nothing moves by itself, a new start works.
    tick += 1;
    wd.note_supervisor_beat(tick * PERIOD_NS);
    for _ in 0..50 {
        tick += 1;
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Parked, "never starts by itself");
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        None,
        None,
    );
    for _ in 0..5 {
        tick += 1;
        if tick.is_multiple_of(20) {
            wd.note_supervisor_beat(tick * PERIOD_NS);
        }
        wd.step(tick * PERIOD_NS, None, Some(&still_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::SoftStart);
}

#[test]
fn a_dead_supervisor_parks_at_once_and_the_watchdog_leaves_only_at_the_middle() {
    let mut wd = watchdog();
    let mut tick = supervised_to_active(&mut wd);
    // Let the sine move the path away from the middle.
    tick = drive_supervised(&mut wd, tick, 300);
    assert!(!wd.may_leave(), "the supervisor is alive");
    wd.note_supervisor_gone();
    tick += 1;
    let out = wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    assert_eq!(wd.state(), WatchdogState::Parking);
    assert_eq!(out.status.reason, TransitionReason::SupervisorLost.code());
    let mut judge = PathJudge::new();
    judge.observe(&out.setpoint);
    // Upstream stops too (the model stages leave at once): the path parks all the same.
    let mut left_at = None;
    for _ in 0..20_000 {
        tick += 1;
        let out = wd.step(tick * PERIOD_NS, None, None, None);
        judge.observe(&out.setpoint);
        if wd.may_leave() {
            left_at = Some(out.setpoint);
            break;
        }
    }
    let last = left_at.expect("the watchdog may leave once parked");
    judge.assert_within_limits();
    for s in &last.stroke_m[..3] {
        assert!(
            (s - 0.175).abs() <= 1e-4,
            "left at {s} m, not at the middle"
        );
    }
    assert_eq!(last.mode, SetpointMode::Park.code());
}

#[test]
fn a_dead_supervisor_during_a_fault_park_waits_for_the_middle() {
    let mut wd = watchdog();
    let mut tick = supervised_to_active(&mut wd);
    tick = drive_supervised(&mut wd, tick, 300);
    // A NaN faults (latched), then the supervisor dies while the fault parks.
    let mut bad = sine_command(tick + 1);
    bad.stroke_m[0] = f64::NAN;
    tick += 1;
    wd.step(tick * PERIOD_NS, None, Some(&bad), None);
    assert_eq!(wd.state(), WatchdogState::Fault);
    wd.note_supervisor_gone();
    tick += 1;
    wd.step(tick * PERIOD_NS, None, None, None);
    assert!(
        !wd.may_leave(),
        "the fault's path is still on its way to the middle"
    );
    let mut steps = 0;
    while !wd.may_leave() {
        tick += 1;
        steps += 1;
        wd.step(tick * PERIOD_NS, None, None, None);
        assert!(steps < 20_000);
    }
    assert_eq!(wd.state(), WatchdogState::Fault, "the fault stays latched");
    let pose = wd.approved_pose().unwrap();
    assert!(pose.roll_rad.abs() < 1e-3 && pose.pitch_rad.abs() < 1e-3);
}

#[test]
fn an_unsupervised_watchdog_ignores_the_supervisor_and_never_leaves() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    wd.note_supervisor_gone();
    for _ in 0..2_000 {
        tick += 1;
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    assert!(!wd.may_leave());
}

#[test]
fn a_stall_of_the_watchdog_itself_is_not_blamed_on_the_supervisor() {
    let mut wd = watchdog();
    let tick = supervised_to_active(&mut wd);
    wd.note_supervisor_beat(tick * PERIOD_NS);
    // The machine stalls 600 ms (beyond the 500 ms timeout); the supervisor's beats were
    // stalled with it. When the watchdog wakes, the supervisor gets its full timeout.
    let resume = tick + 600;
    wd.step(resume * PERIOD_NS, None, Some(&sine_command(resume)), None);
    for k in 1..=100 {
        let t = resume + k;
        wd.step(t * PERIOD_NS, None, Some(&sine_command(t)), None);
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    // ... but not more: still silent 500 ms after waking, it parks.
    let mut t = resume + 100;
    while wd.state() == WatchdogState::Active {
        t += 1;
        wd.step(t * PERIOD_NS, None, Some(&sine_command(t)), None);
        assert!(t < resume + 2_000);
    }
    assert!(
        t > resume + 500 && t <= resume + 502,
        "parked {} ms after waking",
        t - resume
    );
}

#[test]
fn periodic_starvation_of_the_watchdog_with_a_dead_upstream_still_faults() {
    let mut wd = watchdog();
    let dead = run_to_active(&mut wd);
    // Upstream is dead from `dead` on; the watchdog is starved: it runs for one step,
    // then stalls for 11 to 49 ms (every stall longer than the 10 ms freshness limit),
    // again and again.
    let stalls_ms = [37_u64, 11, 49, 23, 41, 17, 29, 45, 13, 33, 49, 19];
    let mut t_ms = dead;
    let mut first_stall_ms = None;
    let mut fault_ms = None;
    'run: for round in 0..20 {
        let stall = stalls_ms[round % stalls_ms.len()];
        first_stall_ms.get_or_insert(stall);
        t_ms += stall;
        for _ in 0..2 {
            wd.step(t_ms * PERIOD_NS, None, None, None);
            if wd.state() == WatchdogState::Fault {
                fault_ms = Some(t_ms);
                break 'run;
            }
            t_ms += 1;
        }
    }
    let fault_ms = fault_ms.expect("faults despite the periodic starvation");
    assert_eq!(wd.limit_hits(LimitKind::Stale), 1);
    // The first stall is forgiven (the silence counts from its end); no later one is.
    let bound_ms = first_stall_ms.unwrap() + 50 + 49 + 2;
    assert!(
        fault_ms - dead <= bound_ms,
        "faulted {} ms after upstream died, bound {bound_ms} ms",
        fault_ms - dead
    );
}

#[test]
fn a_live_upstream_through_repeated_stalls_of_the_watchdog_stays_active() {
    let mut wd = watchdog();
    let mut tick = run_to_active(&mut wd);
    // Every 30 ms the watchdog stalls for 15 ms; the commands of the stall are stale
    // when it wakes (refused), fresh ones follow at once: every stall is forgiven anew.
    for _ in 0..20 {
        tick += 15;
        wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick - 15)), None);
        for _ in 0..15 {
            tick += 1;
            wd.step(tick * PERIOD_NS, None, Some(&sine_command(tick)), None);
        }
    }
    assert_eq!(wd.state(), WatchdogState::Active);
}
/// A PLC status as plc-udp publishes it with the v4 counts: status `sequence`, the
/// PLC's actual strokes `strokes_m`, the echo `accepted` of `sent`.
fn plc_v4(
    state: PlcState,
    sequence: u32,
    strokes_m: [f64; 3],
    sent: u32,
    accepted: u32,
) -> PlcStatus {
    let mut status = plc(state);
    status.status_sequence = sequence;
    status.actual_stroke_m[..3].copy_from_slice(&strokes_m);
    status.last_sent_sequence = sent;
    status.last_accepted_sequence = accepted;
    status
}

/// Drive a still command at the middle with a PLC that follows (status every 10 ms, its
/// sequence +1 each, echo 5 behind) for `ms`; then `then(k)` gives the status at each
/// further ms k (0..) and the step at which the watchdog left active is returned.
fn still_with_plc(
    ms: u64,
    then: impl Fn(u64, &Watchdog) -> PlcStatus,
    until_ms: u64,
) -> (Option<u64>, Watchdog) {
    let mut wd = watchdog();
    let mut tick = still_to_active(&mut wd);
    let mut sequence = 0;
    for k in 0..ms {
        if k % 10 == 0 {
            sequence += 1;
        }
        let status = plc_v4(
            PlcState::Active,
            sequence,
            [0.175; 3],
            tick as u32,
            tick as u32 - 5,
        );
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&still_command(tick)),
            Some(&status),
        );
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    for k in 0..until_ms {
        let status = then(k, &wd);
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&still_command(tick)),
            Some(&status),
        );
        tick += 1;
        if wd.state() != WatchdogState::Active {
            return (Some(k), wd);
        }
    }
    (None, wd)
}

fn reason_of(wd: &Watchdog) -> TransitionReason {
    TransitionReason::from_code(wd.output(0, 0).status.reason).unwrap()
}

/// A frozen status (the sequence stops advancing, the state still says active): after
/// `plc_status_frozen_ms` (200 ms) the PLC counts as one that does not follow, and
/// `plc_not_following_ms` (100 ms) later that is a plc-fault, 300 ms after the freeze.
/// A status that keeps advancing never does.
#[test]
fn a_frozen_plc_status_sequence_is_a_plc_that_does_not_follow() {
    let (left, wd) = still_with_plc(
        500,
        |_, _| plc_v4(PlcState::Active, 50, [0.175; 3], 0, 0),
        1_000,
    );
    let left = left.expect("a frozen status faults");
    // Frozen since the last advance at 490 ms of 500: 10 ms before the window.
    assert!(
        (289..=292).contains(&left),
        "left active {left} ms after the freeze"
    );
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(reason_of(&wd), TransitionReason::PlcFault);
    let (left, _) = still_with_plc(
        500,
        |k, _| plc_v4(PlcState::Active, 51 + (k / 10) as u32, [0.175; 3], 0, 0),
        1_000,
    );
    assert_eq!(left, None);
}

/// Table: what plc-udp counts about the PLC's status is a plc-status fault at once: a
/// status dropped for a sequence that did not advance (replayed, spoofed, frozen), a
/// restart of the sequence (power cycle); and, while driving, an echo ahead of what was
/// sent or more than 250 ms of datagrams (250 at 1 kHz) behind it.
#[test]
fn an_untrusted_plc_status_is_a_plc_status_fault() {
    let base = |k: u64| 60 + (k / 10) as u32;
    // (name, status at ms k, faults?)
    type Make = Box<dyn Fn(u64) -> PlcStatus>;
    let table: Vec<(&str, Make, bool)> = vec![
        (
            "one status out of order",
            Box::new(move |k| {
                let mut s = plc_v4(PlcState::Active, base(k), [0.175; 3], 0, 0);
                s.status_out_of_order = u64::from(k >= 30);
                s
            }),
            true,
        ),
        (
            "a restart (power cycle)",
            Box::new(move |k| {
                let mut s = plc_v4(PlcState::Active, base(k), [0.175; 3], 0, 0);
                s.status_restarts = u64::from(k >= 30);
                s
            }),
            true,
        ),
        (
            "echo 250 behind",
            Box::new(move |k| plc_v4(PlcState::Active, base(k), [0.175; 3], 10_000, 9_750)),
            false,
        ),
        (
            "echo 251 behind",
            Box::new(move |k| plc_v4(PlcState::Active, base(k), [0.175; 3], 10_000, 9_749)),
            true,
        ),
        (
            "echo ahead of what was sent",
            Box::new(move |k| plc_v4(PlcState::Active, base(k), [0.175; 3], 10_000, 10_001)),
            true,
        ),
    ];
    for (name, make, faults) in table {
        let (left, wd) = still_with_plc(500, |k, _| make(k), 300);
        if faults {
            let left = left.unwrap_or_else(|| panic!("{name}: no fault"));
            assert!(left <= 30, "{name}: {left}");
            assert_eq!(reason_of(&wd), TransitionReason::PlcStatus, "{name}");
        } else {
            assert_eq!(left, None, "{name}");
        }
    }
    // Parked, an out-of-order status latches the fault too (a start must not follow).
    let mut wd = watchdog();
    let mut status = plc_v4(PlcState::Parked, 1, [0.175; 3], 0, 0);
    wd.step(PERIOD_NS, None, None, Some(&status));
    status.status_out_of_order = 1;
    wd.step(2 * PERIOD_NS, None, None, Some(&status));
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(reason_of(&wd), TransitionReason::PlcStatus);
}

/// The following error: the PLC's actual strokes 21 mm from the approved path for
/// longer than 250 ms fault (`following-error`); 19 mm for 1 s, or 21 mm for 240 ms
/// and then back, do not.
#[test]
fn the_following_error_monitor_faults_after_its_window_and_not_before() {
    let status = |k: u64, offset_m: f64| {
        plc_v4(
            PlcState::Active,
            60 + (k / 10) as u32,
            [0.175 + offset_m, 0.175, 0.175],
            0,
            0,
        )
    };
    let (left, wd) = still_with_plc(500, |k, _| status(k, 0.021), 1_000);
    let left = left.expect("faults");
    assert!((250..=252).contains(&left), "{left}");
    assert_eq!(reason_of(&wd), TransitionReason::FollowingError);
    let (left, _) = still_with_plc(500, |k, _| status(k, 0.019), 1_000);
    assert_eq!(left, None);
    let (left, _) = still_with_plc(
        500,
        |k, _| status(k, if k < 240 { 0.021 } else { 0.0 }),
        1_000,
    );
    assert_eq!(left, None);
}

/// A PLC that ignores park: parking, the path goes home and the PLC stays 15 mm out
/// (reporting active, holding): parked, the watchdog faults `following-error` after
/// `plc_not_following_ms`; a PLC left 45 mm out already while parking (the path is more
/// than 20 mm from it for 250 ms before it is home).
#[test]
fn a_plc_that_ignores_park_is_a_following_error() {
    fn out15(tick: u64) -> ActuatorCommand {
        command(tick, [0.19, 0.175, 0.175], [0.0; 3])
    }
    fn out45(tick: u64) -> ActuatorCommand {
        command(tick, [0.22, 0.175, 0.175], [0.0; 3])
    }
    for (offset_m, while_parking) in [(0.015, false), (0.045, true)] {
        let mut wd = watchdog();
        let make = if while_parking { out45 } else { out15 };
        let mut tick = active_on(&mut wd, make);
        wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Park),
            Some(&make(tick)),
            None,
        );
        let mut sequence = 100;
        let mut parked_at = None;
        for k in 0..3_000u64 {
            tick += 1;
            if k % 10 == 0 {
                sequence += 1;
            }
            let status = plc_v4(
                PlcState::Active,
                sequence,
                [0.175 + offset_m, 0.175, 0.175],
                0,
                0,
            );
            wd.step(tick * PERIOD_NS, None, Some(&make(tick)), Some(&status));
            if wd.state() == WatchdogState::Parked && parked_at.is_none() {
                parked_at = Some(k);
            }
            if wd.state() == WatchdogState::Fault {
                break;
            }
        }
        assert_eq!(wd.state(), WatchdogState::Fault, "{offset_m}");
        assert_eq!(reason_of(&wd), TransitionReason::FollowingError);
        assert_eq!(
            parked_at.is_none(),
            while_parking,
            "{offset_m}: {parked_at:?}"
        );
    }
}

/// A power cycle of the PLC (plc-udp counts a restart; state off, actuators 12 mm from
/// the middle): plc-status fault; a start is refused (not parked, then not at the middle)
/// until the PLC reports parked at the middle.
#[test]
fn after_a_plc_power_cycle_a_start_waits_for_the_plc_parked_at_the_middle() {
    let mut wd = watchdog();
    let mut tick = still_to_active(&mut wd);
    let mut status = plc_v4(PlcState::Active, 7, [0.175; 3], 0, 0);
    wd.step(
        tick * PERIOD_NS,
        None,
        Some(&still_command(tick)),
        Some(&status),
    );
    tick += 1;
    status = plc_v4(PlcState::Off, 1, [0.187, 0.175, 0.175], 0, 0);
    status.status_restarts = 1;
    wd.step(
        tick * PERIOD_NS,
        None,
        Some(&still_command(tick)),
        Some(&status),
    );
    assert_eq!(wd.state(), WatchdogState::Fault);
    assert_eq!(reason_of(&wd), TransitionReason::PlcStatus);
    // The path is at the middle: reset → parked; start refused while the PLC is off, and
    // while it parks, and while parked but away from the middle.
    for _ in 0..200 {
        tick += 1;
        status.status_sequence += 1;
        wd.step(
            tick * PERIOD_NS,
            None,
            Some(&still_command(tick)),
            Some(&status),
        );
    }
    tick += 1;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Reset),
        Some(&still_command(tick)),
        Some(&status),
    );
    assert_eq!(wd.state(), WatchdogState::Parked);
    let rows = [
        (PlcState::Off, 0.012, StartRefusal::PlcNotParked),
        (PlcState::Parking, 0.006, StartRefusal::PlcNotParked),
        (PlcState::Parked, 0.001, StartRefusal::PlcNotAtMiddle),
    ];
    for (state, offset_m, refusal) in rows {
        tick += 1;
        status.status_sequence += 1;
        status.plc_state = state.code();
        status.actual_stroke_m[0] = 0.175 + offset_m;
        let out = wd.step(
            tick * PERIOD_NS,
            Some(OperatorCommandKind::Start),
            Some(&still_command(tick)),
            Some(&status),
        );
        assert_eq!(wd.state(), WatchdogState::Parked, "{state:?}");
        assert_eq!(out.status.start_refusal, refusal.code(), "{state:?}");
    }
    tick += 1;
    status.status_sequence += 1;
    status.actual_stroke_m[0] = 0.175;
    wd.step(
        tick * PERIOD_NS,
        Some(OperatorCommandKind::Start),
        Some(&still_command(tick)),
        Some(&status),
    );
    assert_eq!(wd.state(), WatchdogState::SoftStart);
}

/// Commands heaving up to a steady 0.5 m/s (all three strokes) whose origin stamps jitter by up to
/// ±0.4 ms around the 1 ms grid (a publisher on an ordinary thread), each taken 0.05 to
/// 0.65 ms after its stamp: judged on the setpoints' own stamps as a PLC judges them
/// (second difference over two windows of five intervals), the approved stream keeps the
/// acceleration limit.
#[test]
fn jittered_command_stamps_keep_the_acceleration_limit_on_the_setpoint_stamps() {
    let limit = WatchdogParams::default().max_stroke_acceleration_m_s2;
    for (speed_m_s, ramp_m_s2) in [(0.5, 5.0), (0.9, 10.0)] {
        let mut wd = watchdog();
        let mut tick = still_to_active(&mut wd);
        let jitter_ns = |k: u64| ((k * 7919) % 801) as i64 * 1000 - 400_000;
        let latency_ns = |k: u64| 50_000 + (k * 104_729) % 600_000;
        let start_tick = tick;
        let mut stamps: Vec<(u64, f64)> = Vec::new();
        let mut last_now = 0;
        // Toward 0.33 m, then the commands stop (the path brakes before the margin on
        // its own clock, stepped about every millisecond).
        for _ in 0..600 {
            tick += 1;
            let k = tick - start_tick;
            let (moved_m, v) = ramp_to_cruise(k as f64 * 1e-3, speed_m_s, ramp_m_s2);
            let out = if 0.175 + moved_m < 0.33 {
                let mut c = command(tick, [0.175 + moved_m; 3], [v; 3]);
                // Every 37th a 3 ms late publish.
                let late = if k.is_multiple_of(37) { 3_000_000 } else { 0 };
                let origin = (tick * PERIOD_NS) as i64 + jitter_ns(k) + late;
                c.header.t_origin_ns = origin as u64;
                let now = (c.header.t_origin_ns + latency_ns(k)).max(last_now + 1);
                last_now = now;
                wd.step(now, None, Some(&c), None)
            } else {
                let now = (tick * PERIOD_NS + latency_ns(k)).max(last_now + 1);
                last_now = now;
                wd.step(now, None, None, None)
            };
            stamps.push((out.setpoint.header.t_origin_ns, out.setpoint.stroke_m[0]));
        }
        let worst = worst_stamp_acceleration(&stamps);
        assert!(
            worst.0 <= limit * 1.01 + 2.0,
            "{speed_m_s} m/s: acceleration on the stamps {:.1} m/s² at setpoint {}, limit {limit}",
            worst.0,
            worst.1
        );
    }
}

/// Distance moved and speed at `t_s` of a ramp from rest at `ramp_m_s2` up to a cruise at
/// `speed_m_s`.
fn ramp_to_cruise(t_s: f64, speed_m_s: f64, ramp_m_s2: f64) -> (f64, f64) {
    let ramp_s = speed_m_s / ramp_m_s2;
    if t_s < ramp_s {
        (0.5 * ramp_m_s2 * t_s * t_s, ramp_m_s2 * t_s)
    } else {
        (
            0.5 * speed_m_s * ramp_s + speed_m_s * (t_s - ramp_s),
            speed_m_s,
        )
    }
}

/// The acceleration a judge on the stamps sees (plc-sim's and plc-udp's second difference
/// over two windows of five intervals): the worst magnitude and where, over `stamps` of
/// (stamp ns, stroke m).
fn worst_stamp_acceleration(stamps: &[(u64, f64)]) -> (f64, usize) {
    let half = 5;
    let mut worst = (0.0_f64, 0);
    for i in 2 * half..stamps.len() {
        let (t2, x2) = stamps[i];
        let (t1, x1) = stamps[i - half];
        let (t0, x0) = stamps[i - 2 * half];
        assert!(t2 > t1 && t1 > t0, "stamps must strictly increase at {i}");
        let late_s = (t2 - t1) as f64 * 1e-9;
        let early_s = (t1 - t0) as f64 * 1e-9;
        let centre_s = 0.5 * (late_s + early_s);
        let a = ((x2 - x1) / late_s - (x1 - x0) / early_s) / centre_s;
        if a.abs() > worst.0 {
            worst = (a.abs(), i);
        }
    }
    worst
}

/// A stall of the watchdog itself (the VM froze: no step for `stall_ms`) in the middle
/// of a fast drive, while it cruises on commands (the commands of the stall are lost, the
/// next one's origin is the stall later) or while it brakes on its own clock after the
/// commands stopped (the CI failure of 21 Dec 2026: one acceleration violation at plc-sim
/// in the cruise case). The path must cover the whole time its stamps say passed,
/// or a judge on the stamps sees the path stretched in time: a slower early window, then
/// the true speed, i.e. an acceleration the path never had. (With a step covering at most
/// ten periods: 24.7 m/s² after the 20 ms stall in the cruise.)
#[test]
fn a_stall_of_the_watchdog_puts_no_acceleration_on_the_stamps_that_the_path_does_not_have() {
    let limit = WatchdogParams::default().max_stroke_acceleration_m_s2;
    // (stall in ms, tick of the drive at which it starts): during the cruise at 0.5 m/s,
    // and while the path brakes on its own clock after the commands stopped at 0.33 m
    // (tick 361; at 0.49, 0.46 and 0.48 m/s).
    for (stall_ms, stall_at) in [
        (12, 200),
        (20, 200),
        (100, 200),
        (12, 362),
        (20, 366),
        (100, 364),
    ] {
        let mut wd = watchdog();
        let mut tick = still_to_active(&mut wd);
        let start_tick = tick;
        let mut stamps: Vec<(u64, f64)> = Vec::new();
        let (speed_m_s, ramp_m_s2) = (0.5, 5.0);
        for _ in 0..700 {
            tick += 1;
            let k = tick - start_tick;
            if (stall_at..stall_at + stall_ms).contains(&k) {
                continue;
            }
            let (moved_m, v) = ramp_to_cruise(k as f64 * 1e-3, speed_m_s, ramp_m_s2);
            let now = tick * PERIOD_NS + 200_000;
            let out = if 0.175 + moved_m < 0.33 {
                wd.step(
                    now,
                    None,
                    Some(&command(tick, [0.175 + moved_m; 3], [v; 3])),
                    None,
                )
            } else {
                wd.step(now, None, None, None)
            };
            stamps.push((out.setpoint.header.t_origin_ns, out.setpoint.stroke_m[0]));
        }
        let (worst, at) = worst_stamp_acceleration(&stamps);
        assert!(
            worst <= limit * 1.01 + 2.0,
            "stall {stall_ms} ms at {stall_at}: acceleration on the stamps {worst:.1} m/s² at setpoint {at}, limit {limit}"
        );
        // The setpoint after the stall is where the path got to, within the speed limit
        // over the time its stamp says passed (and it did move on: not a stop and go).
        let speed_limit_m_s = WatchdogParams::default().max_stroke_speed_m_s;
        let mut jumped_m = 0.0_f64;
        for pair in stamps.windows(2) {
            let ((t0, x0), (t1, x1)) = (pair[0], pair[1]);
            let dt_s = (t1 - t0) as f64 * 1e-9;
            assert!(
                (x1 - x0).abs() <= speed_limit_m_s * dt_s + 1e-12,
                "stall {stall_ms} ms"
            );
            if t1 - t0 > 5 * PERIOD_NS {
                jumped_m = (x1 - x0).abs();
            }
        }
        assert!(
            jumped_m > 1e-3,
            "stall {stall_ms} ms at {stall_at}: {jumped_m} m"
        );
    }
}

/// A step covers at most 250 ms of path at every tick rate (the PLC's 100 ms
/// communication timeout and more), in whole periods.
#[test]
fn the_catch_up_limit_is_a_time_at_every_tick_rate() {
    assert_eq!(catch_up_periods(1e-3), 250);
    assert_eq!(catch_up_periods(250e-6), 1000);
    assert_eq!(catch_up_periods(500e-6), 500);
    assert_eq!(catch_up_periods(10e-3), 25);
    assert_eq!(catch_up_periods(3e-3), 84);
}

/// post4: the watchdog judges the four posts by the plane through their tops. A warp (the
/// diagonals against each other, which tilts no rigid car) passes; a roll beyond the rig
/// file's 5° is a tilt breach, first seen between 5° and the next tick's roll.
#[test]
fn post4_warp_passes_and_a_roll_beyond_the_limit_is_a_tilt_breach() {
    let config = efds_config::Config::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/rigs/post4.toml"
    )))
    .unwrap();
    let mut wd = Watchdog::new(&config.watchdog, &config.platform, DT_S).unwrap();
    let mut fk = efds_ik::Ik::new(&config.platform).unwrap();
    let half_track_m = 0.325;
    let mut last = [0.125; 4];
    let mut make = |tick: u64, warp_m: f64, roll_rad: f64| {
        let lift_m = half_track_m * roll_rad.sin();
        let strokes = [
            0.125 + 0.5 * warp_m + lift_m,
            0.125 - 0.5 * warp_m + lift_m,
            0.125 - 0.5 * warp_m - lift_m,
            0.125 + 0.5 * warp_m - lift_m,
        ];
        let velocities: [f64; 4] = std::array::from_fn(|i| (strokes[i] - last[i]) / DT_S);
        let mut command = bare_command(tick, &strokes, &velocities);
        last = strokes;
        command.pose = fk.forward(&strokes).unwrap().pose;
        command
    };
    wd.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 1;
    while wd.state() != WatchdogState::Active {
        let command = make(tick, 0.0, 0.0);
        wd.step(tick * PERIOD_NS, None, Some(&command), None);
        tick += 1;
        assert!(tick < 10_000);
    }
    // 20 mm of warp at 20 mm/s: no breach of any kind.
    for k in 1..=1000 {
        let command = make(tick, 2e-5 * k as f64, 0.0);
        wd.step(tick * PERIOD_NS, None, Some(&command), None);
        tick += 1;
    }
    assert_eq!(wd.state(), WatchdogState::Active);
    let hits: u64 = LimitKind::ALL.iter().map(|k| wd.limit_hits(*k)).sum();
    assert_eq!(hits, 0, "a warp tilts nothing");
    // Then roll at 2°/s, 0.002° per tick: the first tilt breach comes just past 5°.
    let mut first_breach_deg = None;
    for k in 1..=3500 {
        let roll_deg = 0.002 * k as f64;
        let command = make(tick, 0.02, roll_deg.to_radians());
        wd.step(tick * PERIOD_NS, None, Some(&command), None);
        tick += 1;
        if first_breach_deg.is_none() && wd.limit_hits(LimitKind::Tilt) > 0 {
            first_breach_deg = Some(roll_deg);
        }
    }
    let first = first_breach_deg.expect("a roll to 7° breaches the 5° limit");
    assert!(
        (5.0..5.01).contains(&first),
        "first tilt breach at {first}°"
    );
    assert_ne!(wd.state(), WatchdogState::Active);
}
