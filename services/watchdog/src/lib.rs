//! # The watchdog core: the one door to the PLC
//!
//! Every actuator command from the IK is checked against every limit before anything is
//! approved; the approved setpoint always follows a bounded path (speed-, acceleration-
//! and jerk-limited) toward the last good command, never a jump. A breach that persists
//! or is gross becomes a latched fault that parks the platform. Time arrives as an input
//! (`now_ns`): the core reads no clock, so tests run it with simulated time.
//!
//! States: parked → (start) soft start → active → (park) parking → parked;
//! any breach fault → fault (parking, latched until an operator reset);
//! e-stop → e-stop (the PLC drives off at once).

use efds_config::{PlatformParams, WatchdogParams};
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, LimitKind, OperatorCommandKind, PlcLinkState, PlcState,
    PlcStatus, SampleHeader, SetpointMode, TransitionReason, WatchdogState, WatchdogStatus,
    LIMIT_KIND_SLOTS, MAX_ACTUATORS,
};

/// What the watchdog believes of the PLC from plc-udp's latest status: the PLC's own state
/// while the link is live. A link that timed out, or that never carried a status, counts
/// as a PLC that does not follow ([`PlcState::Off`]): while soft-starting or active that
/// becomes a plc-fault after `PLC_NOT_FOLLOWING_NS`, so the platform is never driven
/// toward a PLC nobody hears (a PLC that stopped answering, or none at all).
pub fn plc_state_from_status(status: &PlcStatus) -> PlcState {
    match PlcLinkState::from_code(status.link_state) {
        Some(PlcLinkState::Ok) => PlcState::from_code(status.plc_state).unwrap_or(PlcState::Off),
        _ => PlcState::Off,
    }
}

/// Speed and position tolerance at which a parking path counts as arrived.
const ARRIVED_POSITION_M: f64 = 1e-4;
const ARRIVED_SPEED_M_S: f64 = 1e-3;
/// Tolerance for the 0.01 mm quantisation and rounding in the spike check, m.
const SPIKE_TOLERANCE_M: f64 = 1e-4;
/// How long the PLC may report parking/parked/off while the watchdog drives before that
/// is a fault, ns: long enough for the PLC's first status after a soft start (status
/// every 10 ms), short against the PLC's own parking.
const PLC_NOT_FOLLOWING_NS: u64 = 100_000_000;
/// The most periods of path one step may cover (see [`Watchdog::step`]): longer than the
/// shell's fallback wake-ups (a few periods), short enough that a stall is not jumped over.
const MAX_CATCH_UP_PERIODS: u32 = 10;
/// Position gain of the path follower, 1/s: a 20 ms time constant on top of the velocity
/// feed-forward, slow enough that near the target neither the acceleration nor the jerk
/// limit saturates (no limit cycle), fast enough to remove a few mm of error in 0.1 s.
const FOLLOW_GAIN_1_S: f64 = 50.0;
/// Fraction of the acceleration limit the braking-distance cap plans with, leaving room
/// for the jerk limit's slower build-up of deceleration.
const BRAKING_FRACTION: f64 = 0.5;

/// The limits in SI units, derived once from the config.
#[derive(Debug, Clone, Copy)]
struct Limits {
    actuator_count: usize,
    stroke_low_m: f64,
    stroke_high_m: f64,
    stroke_min_m: f64,
    stroke_max_m: f64,
    middle_m: f64,
    speed_m_s: f64,
    acceleration_m_s2: f64,
    jerk_m_s3: f64,
    tilt_rad: f64,
    roll_rate_rad_s: f64,
    pitch_rate_rad_s: f64,
    stale_ns: u64,
    park_after_stale_ns: u64,
    persistent_breaches: u32,
    gross_factor: f64,
    soft_start_s: f64,
    parking_speed_m_s: f64,
    driver_input_stale_ns: u64,
}

/// One finding of the command check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    /// Which limit.
    pub kind: LimitKind,
    /// True when it is gross (faults at once).
    pub gross: bool,
}

/// The approved path of one actuator.
#[derive(Debug, Clone, Copy, Default)]
struct Axis {
    position_m: f64,
    velocity_m_s: f64,
    acceleration_m_s2: f64,
}

/// The watchdog core.
#[derive(Debug, Clone)]
pub struct Watchdog {
    limits: Limits,
    tick_period_s: f64,
    state: WatchdogState,
    previous_state: WatchdogState,
    reason: TransitionReason,
    fault_limit: Option<LimitKind>,
    axes: [Axis; MAX_ACTUATORS],
    /// The last command that passed every check.
    last_good: Option<ActuatorCommand>,
    /// The last command seen at all (for tick ordering).
    last_seen_tick: Option<u64>,
    last_good_ns: u64,
    breach_streak: u32,
    start_requested: bool,
    soft_start_from_m: [f64; MAX_ACTUATORS],
    soft_start_elapsed_s: f64,
    last_step_ns: Option<u64>,
    /// Since when the watchdog has been running without a gap longer than the freshness
    /// limit (its own stalls do not count against upstream).
    awake_since_ns: u64,
    plc_not_following_since_ns: Option<u64>,
    limit_hits: [u64; LIMIT_KIND_SLOTS],
    commands_received: u64,
    ticks_without_command: u64,
    transitions: u64,
    t_last_transition_ns: u64,
    last_header: SampleHeader,
    /// Publish time of the newest driver input seen, ns; `None` before the first (the
    /// driver-input check is armed by it: a replay of recorded motion has no driver).
    driver_input_published_ns: Option<u64>,
}

/// What the watchdog produced in one step.
#[derive(Debug, Clone, Copy)]
pub struct WatchdogOutput {
    /// The approved setpoint for plc-udp.
    pub setpoint: ApprovedSetpoint,
    /// The status for the supervisor and monitors.
    pub status: WatchdogStatus,
}

impl Watchdog {
    /// A watchdog for the configured rig, parked at the middle.
    pub fn new(params: &WatchdogParams, platform: &PlatformParams, tick_period_s: f64) -> Self {
        let middle_m = platform.stroke_middle_m();
        let limits = Limits {
            actuator_count: platform.actuator_count().min(MAX_ACTUATORS),
            stroke_low_m: platform.stroke_min_m + params.stroke_margin_m,
            stroke_high_m: platform.stroke_max_m - params.stroke_margin_m,
            stroke_min_m: platform.stroke_min_m,
            stroke_max_m: platform.stroke_max_m,
            middle_m,
            speed_m_s: params.max_stroke_speed_m_s,
            acceleration_m_s2: params.max_stroke_acceleration_m_s2,
            jerk_m_s3: params.max_stroke_jerk_m_s3,
            tilt_rad: params.max_tilt_rad(),
            roll_rate_rad_s: params.max_roll_rate_deg_s.to_radians(),
            pitch_rate_rad_s: params.max_pitch_rate_deg_s.to_radians(),
            stale_ns: (params.stale_after_ms * 1e6) as u64,
            park_after_stale_ns: (params.park_after_stale_ms * 1e6) as u64,
            persistent_breaches: params.persistent_breach_commands,
            gross_factor: params.gross_breach_factor,
            soft_start_s: params.soft_start_s,
            parking_speed_m_s: params.parking_speed_m_s,
            driver_input_stale_ns: (params.driver_input_stale_ms * 1e6) as u64,
        };
        let mut axes = [Axis::default(); MAX_ACTUATORS];
        for axis in axes.iter_mut().take(limits.actuator_count) {
            axis.position_m = middle_m;
        }
        Self {
            limits,
            tick_period_s,
            state: WatchdogState::Parked,
            previous_state: WatchdogState::Parked,
            reason: TransitionReason::None,
            fault_limit: None,
            axes,
            last_good: None,
            last_seen_tick: None,
            last_good_ns: 0,
            breach_streak: 0,
            start_requested: false,
            soft_start_from_m: [middle_m; MAX_ACTUATORS],
            soft_start_elapsed_s: 0.0,
            last_step_ns: None,
            awake_since_ns: 0,
            plc_not_following_since_ns: None,
            limit_hits: [0; LIMIT_KIND_SLOTS],
            commands_received: 0,
            ticks_without_command: 0,
            transitions: 0,
            t_last_transition_ns: 0,
            last_header: SampleHeader::default(),
            driver_input_published_ns: None,
        }
    }

    /// The current state.
    pub fn state(&self) -> WatchdogState {
        self.state
    }

    /// Hits of one limit so far.
    pub fn limit_hits(&self, kind: LimitKind) -> u64 {
        self.limit_hits[kind.code() as usize]
    }

    /// A driver input was published at `published_ns` (its header's `t_publish_ns`). The
    /// shell calls this for every driver input it takes off its subscriber; from the first
    /// one on, the newest must stay younger than `watchdog.driver_input_stale_ms` while
    /// soft-starting or active, else the watchdog faults ([`LimitKind::DriverInputStale`]).
    pub fn note_driver_input(&mut self, published_ns: u64) {
        let newest = self
            .driver_input_published_ns
            .map_or(published_ns, |n| n.max(published_ns));
        self.driver_input_published_ns = Some(newest);
    }

    /// One step at monotonic time `now_ns`: an operator command if one arrived, the newest
    /// actuator command if one arrived since the last step, and the PLC's state if known.
    /// The shell calls this for every command and, without commands, about every period.
    pub fn step(
        &mut self,
        now_ns: u64,
        operator: Option<OperatorCommandKind>,
        command: Option<&ActuatorCommand>,
        plc_state: Option<PlcState>,
    ) -> WatchdogOutput {
        let gap_ns = match self.last_step_ns {
            Some(last) => now_ns.saturating_sub(last),
            None => 0,
        };
        // If the watchdog itself did not run for longer than the freshness limit (the
        // whole machine stalled), the silence it did not see is not the upstream's fault:
        // upstream gets the full park-after-stale time from now to deliver.
        if gap_ns > self.limits.stale_ns {
            self.awake_since_ns = now_ns;
        }
        // The path follows real time: a step covers the gap since the last one (when the
        // chain upstream is silent the shell steps only every few periods), integrated in
        // sub-steps of at most one period so the path is the same however it is sampled.
        // It never catches up more than MAX_CATCH_UP_PERIODS, so that after a stall it
        // resumes from where it was instead of jumping to where it would be.
        // A step with a command is stamped with the command's origin (the vehicle tick),
        // which after a stall of the chain comes in a burst of ticks 1 ms apart in origin
        // time but not in wall time: catching up there would put more path between two
        // setpoints than their origin times allow, so command steps cover at most two
        // periods. Steps of the watchdog's own (stamped with now) catch up fully.
        let catch_up_periods = if command.is_some() {
            2
        } else {
            MAX_CATCH_UP_PERIODS
        };
        let covered_s = if gap_ns == 0 {
            self.tick_period_s
        } else {
            (gap_ns as f64 * 1e-9).min(f64::from(catch_up_periods) * self.tick_period_s)
        };
        let substeps = ((covered_s / self.tick_period_s).ceil() as u32).clamp(1, catch_up_periods);
        let dt_s = covered_s / f64::from(substeps);
        self.last_step_ns = Some(now_ns);

        if let Some(kind) = operator {
            self.apply_operator(now_ns, kind);
        }
        self.check_plc(now_ns, plc_state);

        match command {
            Some(command) => self.accept_command(now_ns, command),
            None => self.ticks_without_command += 1,
        }
        self.check_freshness(now_ns);
        self.check_driver_input(now_ns);
        for _ in 0..substeps {
            self.advance_state(now_ns, dt_s);
        }
        // A step without an accepted command is timed by the watchdog's own clock, so the
        // setpoint stream's origin times keep advancing while the chain upstream is silent
        // or refused.
        let accepted = command.is_some_and(|c| c.header == self.last_header);
        let t_origin_ns = if accepted {
            self.last_header.t_origin_ns
        } else {
            now_ns
        };
        self.output(now_ns, t_origin_ns)
    }

    fn apply_operator(&mut self, now_ns: u64, kind: OperatorCommandKind) {
        match kind {
            OperatorCommandKind::Start => {
                if self.state == WatchdogState::Parked {
                    self.start_requested = true;
                    self.forget_upstream();
                }
            }
            OperatorCommandKind::Park => {
                self.start_requested = false;
                if matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active) {
                    self.transition(
                        now_ns,
                        WatchdogState::Parking,
                        TransitionReason::ParkCommand,
                    );
                }
            }
            OperatorCommandKind::EStop => {
                self.start_requested = false;
                if self.state != WatchdogState::EStop {
                    self.transition(now_ns, WatchdogState::EStop, TransitionReason::EStopCommand);
                }
            }
            OperatorCommandKind::Reset => {
                if matches!(self.state, WatchdogState::Fault | WatchdogState::EStop) {
                    self.fault_limit = None;
                    self.breach_streak = 0;
                    self.forget_upstream();
                    let next = if self.at_middle() {
                        WatchdogState::Parked
                    } else {
                        WatchdogState::Parking
                    };
                    self.transition(now_ns, next, TransitionReason::Reset);
                }
            }
        }
    }

    /// Forget the tick order and the last good command: on an operator start or reset,
    /// while nothing is driven by upstream commands. A restarted vehicle counts its
    /// ticks from 1 again; without this, every command of the new process would be
    /// refused as going backwards. (Ticks are the pipeline's order; the per-publisher
    /// header sequence is not, since two publishers or a restart each count from 1.)
    /// The soft start then ramps from where the path is to the first fresh command.
    fn forget_upstream(&mut self) {
        self.last_seen_tick = None;
        self.last_good = None;
    }

    /// Check a command against every limit; count every hit; keep it if it passed.
    fn accept_command(&mut self, now_ns: u64, command: &ActuatorCommand) {
        self.commands_received += 1;
        let breach = self.check(now_ns, command);
        if command.header.tick > self.last_seen_tick.unwrap_or(0) || self.last_seen_tick.is_none() {
            self.last_seen_tick = Some(command.header.tick);
        }
        match breach {
            None => {
                self.breach_streak = 0;
                self.last_good = Some(*command);
                self.last_good_ns = now_ns;
                self.last_header = command.header;
            }
            Some(breach) => {
                self.breach_streak = self.breach_streak.saturating_add(1);
                let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
                if live && (breach.gross || self.breach_streak >= self.limits.persistent_breaches) {
                    self.fault_limit = Some(breach.kind);
                    self.transition(now_ns, WatchdogState::Fault, TransitionReason::LimitFault);
                }
            }
        }
    }

    /// Every check, in order; every failing check is counted, the first is returned
    /// (gross if any failing check was gross).
    pub fn check(&mut self, now_ns: u64, command: &ActuatorCommand) -> Option<Breach> {
        let limits = self.limits;
        let n = limits.actuator_count;
        let mut first: Option<Breach> = None;
        let mut any_gross = false;
        let mut hit = |hits: &mut [u64; LIMIT_KIND_SLOTS], kind: LimitKind, gross: bool| {
            hits[kind.code() as usize] += 1;
            any_gross |= gross;
            if first.is_none() {
                first = Some(Breach { kind, gross });
            }
        };

        if command.actuator_count as usize != n {
            hit(&mut self.limit_hits, LimitKind::ActuatorCount, true);
        }
        let strokes = &command.stroke_m[..n];
        let velocities = &command.stroke_velocity_m_s[..n];
        let pose = &command.pose;
        let rate = &command.rate;
        let finite = strokes.iter().chain(velocities).all(|v| v.is_finite())
            && [
                pose.heave_m,
                pose.roll_rad,
                pose.pitch_rad,
                rate.roll_rad_s,
                rate.pitch_rad_s,
            ]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            hit(&mut self.limit_hits, LimitKind::NotFinite, true);
            // Nothing else can be judged on non-finite numbers.
            return first.map(|b| Breach { gross: true, ..b });
        }
        if let Some(last_tick) = self.last_seen_tick {
            if command.header.tick <= last_tick {
                hit(&mut self.limit_hits, LimitKind::Sequence, false);
            }
        }
        if now_ns.saturating_sub(command.header.t_origin_ns) > limits.stale_ns {
            hit(&mut self.limit_hits, LimitKind::Stale, false);
        }
        if command.reachable == 0 {
            hit(&mut self.limit_hits, LimitKind::Unreachable, false);
        }
        if strokes
            .iter()
            .any(|s| *s < limits.stroke_low_m || *s > limits.stroke_high_m)
        {
            let gross = strokes
                .iter()
                .any(|s| *s < limits.stroke_min_m || *s > limits.stroke_max_m);
            hit(&mut self.limit_hits, LimitKind::Stroke, gross);
        }
        let tilt = pose.roll_rad.abs().max(pose.pitch_rad.abs());
        if tilt > limits.tilt_rad {
            hit(
                &mut self.limit_hits,
                LimitKind::Tilt,
                tilt > limits.gross_factor * limits.tilt_rad,
            );
        }
        let roll_ratio = rate.roll_rad_s.abs() / limits.roll_rate_rad_s;
        let pitch_ratio = rate.pitch_rad_s.abs() / limits.pitch_rate_rad_s;
        let rate_ratio = roll_ratio.max(pitch_ratio);
        if rate_ratio > 1.0 {
            hit(
                &mut self.limit_hits,
                LimitKind::TiltRate,
                rate_ratio > limits.gross_factor,
            );
        }
        let speed = velocities.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if speed > limits.speed_m_s {
            hit(
                &mut self.limit_hits,
                LimitKind::StrokeVelocity,
                speed > limits.gross_factor * limits.speed_m_s,
            );
        }
        if let Some(last) = &self.last_good {
            let elapsed_s = (command
                .header
                .t_origin_ns
                .saturating_sub(last.header.t_origin_ns) as f64
                * 1e-9)
                .max(self.tick_period_s);
            let allowed_m = limits.speed_m_s * elapsed_s + SPIKE_TOLERANCE_M;
            let jump_m = strokes
                .iter()
                .zip(&last.stroke_m[..n])
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            if jump_m > allowed_m {
                hit(
                    &mut self.limit_hits,
                    LimitKind::Spike,
                    jump_m > limits.gross_factor * allowed_m,
                );
            }
            let accel = velocities
                .iter()
                .zip(&last.stroke_velocity_m_s[..n])
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
                / elapsed_s;
            if accel > limits.acceleration_m_s2 {
                hit(
                    &mut self.limit_hits,
                    LimitKind::StrokeAcceleration,
                    accel > limits.gross_factor * limits.acceleration_m_s2,
                );
            }
        }
        first.map(|b| Breach {
            gross: any_gross,
            ..b
        })
    }

    fn fresh(&self, now_ns: u64) -> bool {
        self.last_good.is_some() && now_ns.saturating_sub(self.last_good_ns) <= self.limits.stale_ns
    }

    /// The PLC must follow while the watchdog drives: a PLC fault or e-stop faults at once;
    /// a PLC that keeps parking (or parked, or off) for longer than
    /// [`PLC_NOT_FOLLOWING_NS`] — plc-udp told it to park after a silence, or it timed out
    /// by itself — faults too, so the watchdog parks its own path instead of driving a
    /// platform that no longer follows.
    fn check_plc(&mut self, now_ns: u64, plc_state: Option<PlcState>) {
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        if !live {
            self.plc_not_following_since_ns = None;
            return;
        }
        match plc_state {
            Some(PlcState::Fault | PlcState::EStop) => {
                self.transition(now_ns, WatchdogState::Fault, TransitionReason::PlcFault);
            }
            Some(PlcState::Parking | PlcState::Parked | PlcState::Off) => {
                let since = *self.plc_not_following_since_ns.get_or_insert(now_ns);
                if now_ns.saturating_sub(since) > PLC_NOT_FOLLOWING_NS {
                    self.plc_not_following_since_ns = None;
                    self.transition(now_ns, WatchdogState::Fault, TransitionReason::PlcFault);
                }
            }
            Some(PlcState::Active) | None => self.plc_not_following_since_ns = None,
        }
    }

    fn check_freshness(&mut self, now_ns: u64) {
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        let silent_since_ns = self.last_good_ns.max(self.awake_since_ns);
        if live && now_ns.saturating_sub(silent_since_ns) > self.limits.park_after_stale_ns {
            self.fault_limit = Some(LimitKind::Stale);
            self.limit_hits[LimitKind::Stale.code() as usize] += 1;
            self.transition(now_ns, WatchdogState::Fault, TransitionReason::StaleInput);
        }
    }

    /// The driver must still be there: a stale driver input (once one was seen) while
    /// soft-starting or active is a fault of its own kind, which parks. A stall of the
    /// watchdog itself does not count (as in [`Self::check_freshness`]): the shell takes
    /// the waiting driver inputs off before it steps.
    fn check_driver_input(&mut self, now_ns: u64) {
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        let Some(published_ns) = self.driver_input_published_ns else {
            return;
        };
        let since_ns = published_ns.max(self.awake_since_ns);
        if live && now_ns.saturating_sub(since_ns) > self.limits.driver_input_stale_ns {
            self.fault_limit = Some(LimitKind::DriverInputStale);
            self.limit_hits[LimitKind::DriverInputStale.code() as usize] += 1;
            self.transition(
                now_ns,
                WatchdogState::Fault,
                TransitionReason::StaleDriverInput,
            );
        }
    }

    fn transition(&mut self, now_ns: u64, next: WatchdogState, reason: TransitionReason) {
        if next == WatchdogState::SoftStart {
            self.soft_start_elapsed_s = 0.0;
            for (from, axis) in self.soft_start_from_m.iter_mut().zip(&self.axes) {
                *from = axis.position_m;
            }
        }
        self.previous_state = self.state;
        self.state = next;
        self.reason = reason;
        self.transitions += 1;
        self.t_last_transition_ns = now_ns;
    }

    fn at_middle(&self) -> bool {
        self.axes[..self.limits.actuator_count].iter().all(|axis| {
            (axis.position_m - self.limits.middle_m).abs() <= ARRIVED_POSITION_M
                && axis.velocity_m_s.abs() <= ARRIVED_SPEED_M_S
        })
    }

    fn advance_state(&mut self, now_ns: u64, dt_s: f64) {
        let n = self.limits.actuator_count;
        let fresh = self.fresh(now_ns);
        if self.state == WatchdogState::Parked && self.start_requested && fresh {
            self.start_requested = false;
            self.transition(
                now_ns,
                WatchdogState::SoftStart,
                TransitionReason::StartCommand,
            );
        }
        let mut target = [self.limits.middle_m; MAX_ACTUATORS];
        let mut feed_forward = [0.0; MAX_ACTUATORS];
        let mut speed_limit = self.limits.speed_m_s;
        match self.state {
            WatchdogState::EStop => {
                // Hold: the path decelerates to rest where it is (the PLC drives off).
                for i in 0..n {
                    target[i] = self.axes[i].position_m;
                }
            }
            WatchdogState::Parked | WatchdogState::Parking | WatchdogState::Fault => {
                speed_limit = self.limits.parking_speed_m_s;
            }
            WatchdogState::SoftStart | WatchdogState::Active => {
                if let Some(good) = &self.last_good {
                    let (blend, blend_rate) = if self.state == WatchdogState::SoftStart {
                        self.soft_start_elapsed_s += dt_s;
                        let t = (self.soft_start_elapsed_s / self.limits.soft_start_s).min(1.0);
                        let pi = core::f64::consts::PI;
                        (
                            0.5 * (1.0 - (pi * t).cos()),
                            0.5 * pi * (pi * t).sin() / self.limits.soft_start_s,
                        )
                    } else {
                        (1.0, 0.0)
                    };
                    for i in 0..n {
                        let from = self.soft_start_from_m[i];
                        target[i] = from + blend * (good.stroke_m[i] - from);
                        feed_forward[i] = if fresh {
                            blend * good.stroke_velocity_m_s[i]
                                + blend_rate * (good.stroke_m[i] - from)
                        } else {
                            0.0 // stale: hold the last good position
                        };
                    }
                    if self.state == WatchdogState::SoftStart
                        && self.soft_start_elapsed_s >= self.limits.soft_start_s
                    {
                        self.transition(now_ns, WatchdogState::Active, TransitionReason::RampDone);
                    }
                }
            }
        }
        for i in 0..n {
            let target_m = target[i].clamp(self.limits.stroke_low_m, self.limits.stroke_high_m);
            self.axes[i] = follow(
                self.axes[i],
                target_m,
                feed_forward[i],
                speed_limit,
                &self.limits,
                dt_s,
            );
        }
        if matches!(self.state, WatchdogState::Parking) && self.at_middle() {
            self.transition(now_ns, WatchdogState::Parked, TransitionReason::ParkDone);
        }
    }

    fn output(&self, now_ns: u64, t_origin_ns: u64) -> WatchdogOutput {
        let n = self.limits.actuator_count;
        let mode = match self.state {
            WatchdogState::Parked => SetpointMode::Park,
            WatchdogState::EStop => SetpointMode::EStop,
            WatchdogState::Fault if self.at_middle() => SetpointMode::Park,
            _ => SetpointMode::Active,
        };
        let mut setpoint = ApprovedSetpoint {
            header: SampleHeader::for_sample::<ApprovedSetpoint>(
                self.last_header.tick,
                t_origin_ns,
            ),
            mode: mode.code(),
            watchdog_state: self.state.code(),
            actuator_count: n as u32,
            ..ApprovedSetpoint::default()
        };
        for i in 0..n {
            setpoint.stroke_m[i] = self.axes[i].position_m;
            setpoint.stroke_velocity_m_s[i] = self.axes[i].velocity_m_s;
        }
        let status = WatchdogStatus {
            header: SampleHeader::for_sample::<WatchdogStatus>(self.last_header.tick, now_ns),
            limit_hits: self.limit_hits,
            commands_received: self.commands_received,
            ticks_without_command: self.ticks_without_command,
            transitions: self.transitions,
            t_last_transition_ns: self.t_last_transition_ns,
            state: self.state.code(),
            previous_state: self.previous_state.code(),
            reason: self.reason.code(),
            fault_limit: self.fault_limit.map_or(u32::MAX, LimitKind::code),
        };
        WatchdogOutput { setpoint, status }
    }
}

/// One step of a speed-, acceleration- and jerk-limited follower toward `target_m` with
/// velocity feed-forward. The speed command is capped by the stopping distance at the
/// acceleration limit so the path brakes in time instead of overshooting.
fn follow(
    axis: Axis,
    target_m: f64,
    feed_forward_m_s: f64,
    speed_limit_m_s: f64,
    limits: &Limits,
    dt_s: f64,
) -> Axis {
    // Error against where feed-forward alone would take the axis this step, so that a
    // smoothly moving target is met at its current sample, not one step ahead or behind.
    let error_m = target_m - axis.position_m - feed_forward_m_s * dt_s;
    let braking_m_s = (2.0 * BRAKING_FRACTION * limits.acceleration_m_s2 * error_m.abs()).sqrt();
    let correction_m_s = (FOLLOW_GAIN_1_S * error_m).clamp(-braking_m_s, braking_m_s);
    let wanted_m_s = (feed_forward_m_s + correction_m_s).clamp(-speed_limit_m_s, speed_limit_m_s);
    // The same braking law one level down: the acceleration toward the wanted speed is
    // capped so that the jerk limit can bring it back to zero without overshooting it.
    let max_delta_a = limits.jerk_m_s3 * dt_s;
    let speed_error_m_s = wanted_m_s - axis.velocity_m_s;
    let wanted_a_abs = (speed_error_m_s.abs() / dt_s)
        .min((2.0 * BRAKING_FRACTION * limits.jerk_m_s3 * speed_error_m_s.abs()).sqrt())
        .min(limits.acceleration_m_s2);
    let wanted_a = wanted_a_abs.copysign(speed_error_m_s);
    let acceleration_m_s2 = wanted_a.clamp(
        axis.acceleration_m_s2 - max_delta_a,
        axis.acceleration_m_s2 + max_delta_a,
    );
    let velocity_m_s =
        (axis.velocity_m_s + acceleration_m_s2 * dt_s).clamp(-limits.speed_m_s, limits.speed_m_s);
    let position_m =
        (axis.position_m + velocity_m_s * dt_s).clamp(limits.stroke_low_m, limits.stroke_high_m);
    Axis {
        position_m,
        velocity_m_s,
        acceleration_m_s2,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
