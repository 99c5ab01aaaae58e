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

pub mod attitude;

use attitude::{Attitude, AttitudeLimits, AttitudeState};
use efds_config::{PlatformParams, WatchdogParams};
use efds_ik::IkError;
use shared_types::{
    buttons, ActuatorCommand, ApprovedSetpoint, DriverInput, LimitKind, OperatorCommandKind,
    PlcLinkState, PlcState, PlcStatus, Pose6, SampleHeader, SetpointMode, StartRefusal,
    TransitionReason, WatchdogState, WatchdogStatus, LIMIT_KIND_SLOTS, MAX_ACTUATORS,
};

/// What the watchdog believes of the PLC from plc-udp's latest status: the PLC's own state
/// while the link is live. A link that timed out, or that never carried a status, counts
/// as a PLC that does not follow ([`PlcState::Off`]): while soft-starting or active that
/// becomes a plc-fault after `watchdog.plc_not_following_ms`, so the platform is never driven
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
/// The most path time one step may cover (see [`Watchdog::step`]), s: longer than the
/// PLC's communication timeout (100 ms, docs/plc-protocol.md) and plc-udp's park after
/// silence (50 ms), so that after any stall the PLC still follows, the path is where its
/// own tracking took it over the stall (its stamps say that much time passed). In whole
/// periods of the configured tick: 250 at 1 kHz, 1000 at 4 kHz.
const MAX_CATCH_UP_S: f64 = 0.25;
/// Position gain of the path follower, 1/s: a 20 ms time constant on top of the velocity
/// feed-forward, slow enough that near the target neither the acceleration nor the jerk
/// limit saturates (no limit cycle), fast enough to remove a few mm of error in 0.1 s.
const FOLLOW_GAIN_1_S: f64 = 50.0;
/// Fraction of the acceleration limit the braking-distance cap plans with, leaving room
/// for the jerk limit's slower build-up of deceleration.
const BRAKING_FRACTION: f64 = 0.5;
/// How far the pose a command reports may differ from the pose its strokes make (forward
/// kinematics) before that is a breach: rad for roll and pitch, m for heave. The IK's
/// strokes reproduce its pose to ~1e-9; ten times these is gross.
const POSE_MISMATCH_RAD: f64 = 1e-3;
const POSE_MISMATCH_M: f64 = 1e-3;
/// How far a command's origin may lie ahead of the watchdog's clock, ns (one period of
/// scheduling between the stamp and the check; the clocks are the same host clock).
const FUTURE_ORIGIN_TOLERANCE_NS: u64 = 1_000_000;
/// The least a setpoint's stamp advances over the last one, ns: stamps never repeat.
const MIN_STAMP_STEP_NS: u64 = 1_000;
/// Operator commands and button intents waiting for the next step (an e-stop waits apart
/// and is never dropped).
const OPERATOR_QUEUE: usize = 8;
/// Bisection steps of the attitude fallback (see [`Watchdog::verify_attitude`]).
const ATTITUDE_BISECTIONS: u32 = 12;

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
    attitude: AttitudeLimits,
    stale_ns: u64,
    park_after_stale_ns: u64,
    persistent_breaches: u32,
    gross_factor: f64,
    soft_start_s: f64,
    parking_speed_m_s: f64,
    driver_input_stale_ns: u64,
    start_request_ns: u64,
    start_plc_tolerance_m: f64,
    plc_status_max_age_ns: u64,
    plc_not_following_ns: u64,
    plc_status_frozen_ns: u64,
    plc_echo_lag_datagrams: u32,
    following_error_m: f64,
    following_error_ns: u64,
    supervisor_timeout_ns: u64,
}

/// What the watchdog knows of the supervisor that started it.
#[derive(Debug, Clone, Copy)]
struct SupervisorWatch {
    /// Publish time of its newest heartbeat, ns.
    last_beat_ns: Option<u64>,
    /// When supervision began (the grace before the first beat counts from here), ns.
    since_ns: u64,
    /// Its death was noticed (parent-death signal or parent pid).
    gone: bool,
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
    /// Forward kinematics of the approved path, and the attitude its strokes make now.
    path_attitude: Attitude,
    path_state: Option<AttitudeState>,
    /// Forward kinematics of the commands (its own warm start).
    command_attitude: Attitude,
    /// The last command that passed every check.
    last_good: Option<ActuatorCommand>,
    /// The last command seen at all (for tick ordering).
    last_seen_tick: Option<u64>,
    last_good_ns: u64,
    breach_streak: u32,
    /// When the pending start was requested (it expires).
    start_requested_ns: Option<u64>,
    start_refusal: StartRefusal,
    /// Operator intents not yet applied, oldest first (an e-stop always first).
    queue: [OperatorCommandKind; OPERATOR_QUEUE],
    queue_len: usize,
    operator_dropped: u32,
    /// The driver's buttons of the last input and that input's publisher sequence: an
    /// edge counts only between consecutive inputs of one publisher.
    last_buttons: Option<(u32, u32)>,
    /// The PLC as plc-udp last reported it (state while the link is live, actual
    /// strokes); `None` until the first status (replays and benches have no PLC).
    plc: Option<PlcStatus>,
    /// An operator reset is being carried to a PLC that still reports e-stop or fault.
    reset_pending: bool,
    soft_start_from_m: [f64; MAX_ACTUATORS],
    soft_start_elapsed_s: f64,
    /// The path's own time since the watchdog left live motion (soft start or active),
    /// until its path arrived at the middle: the time it needed to park, published.
    park_path_s: f64,
    /// True while `park_path_s` counts (left live motion, not yet at the middle).
    park_timing: bool,
    last_step_ns: Option<u64>,
    /// The origin time the last setpoint was stamped with (the stream's clock), ns.
    last_stamp_ns: Option<u64>,
    /// Since when the watchdog has been running without a gap longer than the freshness
    /// limit (its own stalls do not count against upstream).
    awake_since_ns: u64,
    /// When a stall of the watchdog's own was last forgiven (`awake_since_ns` moved), ns.
    last_forgiven_ns: Option<u64>,
    plc_not_following_since_ns: Option<u64>,
    /// The PLC's status sequence last seen and since when it has been that (armed by the
    /// first non-zero one: a PLC that counts its status datagrams).
    plc_sequence_seen: Option<(u32, u64)>,
    /// plc-udp's counts of out-of-order statuses and status restarts last seen.
    plc_counts_seen: Option<(u64, u64)>,
    /// Since when the PLC's actual strokes have been beyond the following error.
    following_since_ns: Option<u64>,
    /// Since when the PLC has reported active while the watchdog is parked.
    plc_active_while_parked_since_ns: Option<u64>,
    limit_hits: [u64; LIMIT_KIND_SLOTS],
    commands_received: u64,
    ticks_without_command: u64,
    transitions: u64,
    t_last_transition_ns: u64,
    last_header: SampleHeader,
    /// Publish time of the newest driver input seen, ns; `None` before the first (the
    /// driver-input check is armed by it: a replay of recorded motion has no driver).
    driver_input_published_ns: Option<u64>,
    /// `None` unless a supervisor started this watchdog ([`Self::supervise`]).
    supervisor: Option<SupervisorWatch>,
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
    /// A watchdog for the configured rig, parked at the middle. Fails when the rig's
    /// geometry has no forward kinematics at the middle (the config check refuses such a
    /// rig before anything starts).
    pub fn new(
        params: &WatchdogParams,
        platform: &PlatformParams,
        tick_period_s: f64,
    ) -> Result<Self, IkError> {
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
            attitude: AttitudeLimits {
                tilt_rad: params.max_tilt_rad(),
                roll_rate_rad_s: params.max_roll_rate_deg_s.to_radians(),
                pitch_rate_rad_s: params.max_pitch_rate_deg_s.to_radians(),
                tilt_acceleration_rad_s2: params.max_tilt_acceleration_deg_s2.to_radians(),
            },
            stale_ns: (params.stale_after_ms * 1e6) as u64,
            park_after_stale_ns: (params.park_after_stale_ms * 1e6) as u64,
            persistent_breaches: params.persistent_breach_commands,
            gross_factor: params.gross_breach_factor,
            soft_start_s: params.soft_start_s,
            parking_speed_m_s: params.parking_speed_m_s,
            driver_input_stale_ns: (params.driver_input_stale_ms * 1e6) as u64,
            start_request_ns: (params.start_request_timeout_ms * 1e6) as u64,
            start_plc_tolerance_m: params.start_plc_tolerance_m,
            plc_status_max_age_ns: (params.plc_status_max_age_ms * 1e6) as u64,
            plc_not_following_ns: (params.plc_not_following_ms * 1e6) as u64,
            supervisor_timeout_ns: (params.supervisor_timeout_ms * 1e6) as u64,
            plc_status_frozen_ns: (params.plc_status_frozen_ms * 1e6) as u64,
            plc_echo_lag_datagrams: (params.plc_echo_lag_ms * 1e-3 / tick_period_s).ceil() as u32,
            following_error_m: params.following_error_m,
            following_error_ns: (params.following_error_ms * 1e6) as u64,
        };
        let mut axes = [Axis::default(); MAX_ACTUATORS];
        for axis in axes.iter_mut().take(limits.actuator_count) {
            axis.position_m = middle_m;
        }
        let mut path_attitude = Attitude::new(platform)?;
        let path_state = path_attitude.solve(&[middle_m; MAX_ACTUATORS]);
        if path_state.is_none() {
            return Err(IkError::FkNotConverged {
                iterations: 0,
                residual_m: f64::NAN,
            });
        }
        Ok(Self {
            limits,
            path_attitude,
            path_state,
            command_attitude: Attitude::new(platform)?,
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
            start_requested_ns: None,
            start_refusal: StartRefusal::None,
            queue: [OperatorCommandKind::Park; OPERATOR_QUEUE],
            queue_len: 0,
            operator_dropped: 0,
            last_buttons: None,
            plc: None,
            reset_pending: false,
            soft_start_from_m: [middle_m; MAX_ACTUATORS],
            soft_start_elapsed_s: 0.0,
            park_path_s: 0.0,
            park_timing: false,
            last_step_ns: None,
            last_stamp_ns: None,
            awake_since_ns: 0,
            last_forgiven_ns: None,
            plc_not_following_since_ns: None,
            plc_sequence_seen: None,
            plc_counts_seen: None,
            following_since_ns: None,
            plc_active_while_parked_since_ns: None,
            limit_hits: [0; LIMIT_KIND_SLOTS],
            commands_received: 0,
            ticks_without_command: 0,
            transitions: 0,
            t_last_transition_ns: 0,
            last_header: SampleHeader::default(),
            driver_input_published_ns: None,
            supervisor: None,
        })
    }

    /// A supervisor started this watchdog (at `now_ns`): from now on a supervisor that
    /// dies ([`Self::note_supervisor_gone`]) or beats no more for
    /// `watchdog.supervisor_timeout_ms` ([`Self::note_supervisor_beat`]) parks the
    /// platform (`supervisor-lost`), and no start is accepted until it beats again.
    pub fn supervise(&mut self, now_ns: u64) {
        self.supervisor = Some(SupervisorWatch {
            last_beat_ns: None,
            since_ns: now_ns,
            gone: false,
        });
    }

    /// A heartbeat of the supervisor, published at `t_publish_ns`.
    pub fn note_supervisor_beat(&mut self, t_publish_ns: u64) {
        if let Some(watch) = &mut self.supervisor {
            watch.last_beat_ns = Some(
                watch
                    .last_beat_ns
                    .map_or(t_publish_ns, |t| t.max(t_publish_ns)),
            );
        }
    }

    /// The supervisor died (its parent-death signal, or the parent pid changed).
    pub fn note_supervisor_gone(&mut self) {
        if let Some(watch) = &mut self.supervisor {
            watch.gone = true;
        }
    }

    /// True when the supervisor that started this watchdog is dead, or silent for longer
    /// than its timeout (a stall of the watchdog itself does not count against it).
    fn supervisor_lost(&self, now_ns: u64) -> bool {
        let Some(watch) = &self.supervisor else {
            return false;
        };
        let heard_ns = watch
            .last_beat_ns
            .unwrap_or(0)
            .max(watch.since_ns)
            .max(self.awake_since_ns);
        watch.gone || now_ns.saturating_sub(heard_ns) > self.limits.supervisor_timeout_ns
    }

    /// A lost supervisor parks live motion (and a pending start is refused in
    /// [`Self::start_allowed`]).
    fn check_supervisor(&mut self, now_ns: u64) {
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        if live && self.supervisor_lost(now_ns) {
            self.transition(
                now_ns,
                WatchdogState::Parking,
                TransitionReason::SupervisorLost,
            );
        }
    }

    /// True when the watchdog may leave after its supervisor died: the supervisor is gone
    /// and the approved path is at rest where it must be — parked at the middle, or (in
    /// e-stop, stopped, or holding for a PLC in its own fault) standing still where it
    /// holds. A fault's path still driving to the middle is not at rest.
    pub fn may_leave(&self) -> bool {
        if !self.supervisor.is_some_and(|w| w.gone) {
            return false;
        }
        let still = self.axes[..self.limits.actuator_count]
            .iter()
            .all(|axis| axis.velocity_m_s.abs() <= ARRIVED_SPEED_M_S);
        let holds = matches!(self.state, WatchdogState::EStop | WatchdogState::Stopped)
            || (self.state == WatchdogState::Fault && self.plc_state() == Some(PlcState::Fault));
        self.at_middle() && matches!(self.state, WatchdogState::Parked | WatchdogState::Fault)
            || (holds && still)
    }

    /// The attitude the approved strokes make now (forward kinematics).
    pub fn approved_pose(&self) -> Option<Pose6> {
        self.path_state.map(|state| state.pose)
    }

    /// The current state.
    pub fn state(&self) -> WatchdogState {
        self.state
    }

    /// Hits of one limit so far.
    pub fn limit_hits(&self, kind: LimitKind) -> u64 {
        self.limit_hits[kind.code() as usize]
    }

    /// A driver input arrived (the shell calls this for every one it takes off its
    /// subscriber). From the first one on, the newest must stay younger than
    /// `watchdog.driver_input_stale_ms` (by its publish time) while soft-starting or
    /// active, else the watchdog faults ([`LimitKind::DriverInputStale`]).
    ///
    /// Rising edges of its buttons are operator intents (e-stop first). An edge counts
    /// only against the previous input of the same publisher (its header sequence one
    /// less): a restarted input process, or a second publisher, whose first input holds
    /// START does not start motion by itself.
    pub fn note_driver_input(&mut self, input: &DriverInput) {
        let published_ns = input.header.t_publish_ns;
        let newest = self
            .driver_input_published_ns
            .map_or(published_ns, |n| n.max(published_ns));
        self.driver_input_published_ns = Some(newest);
        let sequence = input.header.sequence;
        let pressed = match self.last_buttons {
            Some((previous, last_sequence)) if sequence == last_sequence.wrapping_add(1) => {
                input.buttons & !previous
            }
            _ => 0,
        };
        self.last_buttons = Some((input.buttons, sequence));
        for (bit, kind) in [
            (buttons::ESTOP, OperatorCommandKind::EStop),
            (buttons::PARK, OperatorCommandKind::Park),
            (buttons::RESET, OperatorCommandKind::Reset),
            (buttons::START, OperatorCommandKind::Start),
        ] {
            if pressed & bit != 0 {
                self.push_operator(kind);
            }
        }
    }

    /// Queue an operator command (from the operator, the supervisor or a button edge);
    /// applied at the next step in arrival order. An e-stop is never lost: it supersedes
    /// whatever was queued before it (a start or reset that arrived earlier can never
    /// release it), it stays first, and the commands after it wait for the step after the
    /// one that applies it (so the e-stop always goes out). When the queue is full, the
    /// oldest other command is dropped and counted.
    pub fn push_operator(&mut self, kind: OperatorCommandKind) {
        if kind == OperatorCommandKind::EStop {
            self.queue[0] = kind;
            self.queue_len = 1;
            return;
        }
        if self.queue_len == OPERATOR_QUEUE {
            let keep = usize::from(self.queue[0] == OperatorCommandKind::EStop);
            self.queue.copy_within(keep + 1.., keep);
            self.queue_len -= 1;
            self.operator_dropped = self.operator_dropped.saturating_add(1);
        }
        self.queue[self.queue_len] = kind;
        self.queue_len += 1;
    }

    /// The PLC's status as plc-udp published it: its state counts while the link is live
    /// (a lost or silent link is a PLC that does not follow), its actual strokes decide
    /// whether a start is allowed and where the soft start begins.
    pub fn note_plc_status(&mut self, status: &PlcStatus) {
        self.plc = Some(*status);
    }

    /// True while operator commands wait for the next step (the shell then steps at
    /// once instead of waiting for its clock).
    pub fn operator_pending(&self) -> bool {
        self.queue_len > 0
    }

    /// The PLC's state as far as the watchdog can trust it: the state plc-udp reports
    /// while its link is live and its sample is fresh; a sample older than
    /// `plc_status_max_age_ms` (plc-udp frozen or dead) is a PLC that does not follow.
    fn plc_state(&self) -> Option<PlcState> {
        let status = self.plc.as_ref()?;
        let now_ns = self.last_step_ns.unwrap_or(0);
        if now_ns.saturating_sub(status.header.t_publish_ns) > self.limits.plc_status_max_age_ns {
            return Some(PlcState::Off);
        }
        if self.plc_status_frozen(now_ns) {
            return Some(PlcState::Off);
        }
        Some(plc_state_from_status(status))
    }

    /// True when the PLC's status sequence has not advanced for
    /// `watchdog.plc_status_frozen_ms` of the watchdog's own waking time.
    fn plc_status_frozen(&self, now_ns: u64) -> bool {
        self.plc_sequence_seen.is_some_and(|(_, since_ns)| {
            now_ns.saturating_sub(since_ns.max(self.awake_since_ns))
                > self.limits.plc_status_frozen_ns
        })
    }

    fn apply_queued_operator(&mut self, now_ns: u64) {
        let mut applied = 0;
        while applied < self.queue_len {
            let kind = self.queue[applied];
            applied += 1;
            self.apply_operator(now_ns, kind);
            if kind == OperatorCommandKind::EStop {
                break;
            }
        }
        self.queue.copy_within(applied.., 0);
        self.queue_len -= applied;
    }

    /// One step at monotonic time `now_ns`: an operator command if one arrived, the newest
    /// actuator command if one arrived since the last step, and the PLC's state if known.
    /// The shell calls this for every command and, without commands, about every period.
    pub fn step(
        &mut self,
        now_ns: u64,
        operator: Option<OperatorCommandKind>,
        command: Option<&ActuatorCommand>,
        plc: Option<&PlcStatus>,
    ) -> WatchdogOutput {
        let gap_ns = match self.last_step_ns {
            Some(last) => now_ns.saturating_sub(last),
            None => 0,
        };
        // If the watchdog itself did not run for longer than the freshness limit (the
        // whole machine stalled), the silence it did not see is not the upstream's fault:
        // upstream gets the full park-after-stale time from now to deliver. Forgiven once
        // per silence only: a stall is forgiven again only after a good command came since
        // the last forgiveness, so periodic starvation of the watchdog (stalls of 11–49 ms
        // with a dead upstream) still faults within park-after-stale plus one stall.
        if gap_ns > self.limits.stale_ns
            && self
                .last_forgiven_ns
                .is_none_or(|forgiven| self.last_good_ns > forgiven)
        {
            self.awake_since_ns = now_ns;
            self.last_forgiven_ns = Some(now_ns);
        }
        self.last_step_ns = Some(now_ns);

        if let Some(status) = plc {
            self.note_plc_status(status);
        }
        if let Some(kind) = operator {
            self.push_operator(kind);
        }
        self.apply_queued_operator(now_ns);
        self.check_plc(now_ns);
        self.check_supervisor(now_ns);

        match command {
            Some(command) => self.accept_command(now_ns, command),
            None => self.ticks_without_command += 1,
        }
        self.check_freshness(now_ns);
        self.check_driver_input(now_ns);

        // The setpoint's time stamp: the accepted command's origin (the vehicle tick), or
        // the watchdog's own clock when no command was accepted, so that the stream's time
        // keeps advancing while upstream is silent or refused; never earlier than the last
        // stamp (a late command after a step on the watchdog's own clock).
        let accepted = command.is_some_and(|c| c.header == self.last_header);
        let origin_ns = if accepted {
            self.last_header.t_origin_ns
        } else {
            now_ns
        };
        // Strictly increasing: a repeated stamp has no time for a judge to divide by
        // (plc-sim then falls back to the nominal period, and a path paused between two
        // equal stamps looked like a stop and a restart: ±37 m/s² in the cruise case).
        let stamp_ns = self
            .last_stamp_ns
            .map_or(origin_ns, |last| origin_ns.max(last + MIN_STAMP_STEP_NS));
        let stamp_gap_ns = self.last_stamp_ns.map(|last| stamp_ns - last);
        self.last_stamp_ns = Some(stamp_ns);

        // The path follows its stamps: every step covers exactly the time its stamp is
        // after the last one — the accepted command's origin, or the watchdog's own clock
        // when upstream is silent or refused — integrated in sub-steps of at most one
        // period, so the setpoints carry the times their path was integrated over and a
        // judge on the stamps (a PLC, plc-sim) sees the path's own speed, acceleration and
        // jerk, however the stamps jitter and whatever stalled (covering min(wall gap,
        // stamp gap) put 65 m/s² on the stamps of a jittered stream, and 43 m/s² at
        // plc-sim in the cruise case; covering at most ten periods put 25 m/s² on the
        // stamps after a 20 ms stall of the watchdog at 0.5 m/s, and one violation at
        // plc-sim when the machine stalled while the cruise case braked). After a stall
        // the path is where its own speed-, acceleration- and jerk-limited tracking took
        // it over the stall, as if it had run through it unheard: the PLC, which heard
        // nothing for that long, gets one setpoint that far ahead, within the speed limit
        // over the time since the last one. The stamps cannot outrun the clock: an
        // accepted command's origin is at most 1 ms ahead of it, and a stamp never goes
        // back. A step covers at most MAX_CATCH_UP_S: a longer stall is longer than
        // the PLC's communication timeout, after which the PLC has parked by itself and
        // follows nothing before it is sent park.
        let catch_up_periods = catch_up_periods(self.tick_period_s);
        let stamp_s = stamp_gap_ns.map_or(self.tick_period_s, |gap| gap as f64 * 1e-9);
        let covered_s = stamp_s.min(f64::from(catch_up_periods) * self.tick_period_s);
        if covered_s > 0.0 {
            let substeps =
                ((covered_s / self.tick_period_s).ceil() as u32).clamp(1, catch_up_periods);
            let dt_s = covered_s / f64::from(substeps);
            for _ in 0..substeps {
                self.advance_state(now_ns, dt_s);
            }
        }
        self.output(now_ns, stamp_ns)
    }

    fn apply_operator(&mut self, now_ns: u64, kind: OperatorCommandKind) {
        match kind {
            OperatorCommandKind::Start => {
                if self.state == WatchdogState::Parked {
                    self.start_requested_ns = Some(now_ns);
                    self.start_refusal = StartRefusal::None;
                    self.forget_upstream();
                } else if self.state != WatchdogState::SoftStart
                    && self.state != WatchdogState::Active
                {
                    self.start_refusal = StartRefusal::NotParked;
                }
            }
            OperatorCommandKind::Park => {
                self.start_requested_ns = None;
                if matches!(
                    self.state,
                    WatchdogState::SoftStart | WatchdogState::Active | WatchdogState::Stopped
                ) {
                    self.transition(
                        now_ns,
                        WatchdogState::Parking,
                        TransitionReason::ParkCommand,
                    );
                }
            }
            OperatorCommandKind::EStop => {
                self.start_requested_ns = None;
                self.reset_pending = false;
                if self.state != WatchdogState::EStop {
                    self.transition(now_ns, WatchdogState::EStop, TransitionReason::EStopCommand);
                }
            }
            OperatorCommandKind::Reset => {
                if matches!(self.state, WatchdogState::Fault | WatchdogState::EStop) {
                    self.fault_limit = None;
                    self.breach_streak = 0;
                    self.forget_upstream();
                    // A reset never starts motion: at the middle it is parked, elsewhere
                    // it stays still until a park command. A PLC in e-stop or fault is
                    // told to leave it by the reset mode, never by anything else.
                    let next = if self.at_middle() {
                        WatchdogState::Parked
                    } else {
                        WatchdogState::Stopped
                    };
                    self.reset_pending = true;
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

    /// Every check, in order; every failing check is counted. Returned: the first gross
    /// breach if any (the one that faults at once, so the fault is named by it: a repeated
    /// tick that is also a jump faults as a spike, not as a sequence error), else the first.
    pub fn check(&mut self, now_ns: u64, command: &ActuatorCommand) -> Option<Breach> {
        let limits = self.limits;
        let n = limits.actuator_count;
        let mut first: Option<Breach> = None;
        let mut first_gross: Option<LimitKind> = None;
        let mut hit = |hits: &mut [u64; LIMIT_KIND_SLOTS], kind: LimitKind, gross: bool| {
            hits[kind.code() as usize] += 1;
            if gross && first_gross.is_none() {
                first_gross = Some(kind);
            }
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
        if command.header.t_origin_ns > now_ns.saturating_add(FUTURE_ORIGIN_TOLERANCE_NS) {
            hit(&mut self.limit_hits, LimitKind::FutureOrigin, false);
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
        // Tilt and tilt rate of what the strokes make, not of what the command reports;
        // a reported pose that the strokes do not make is a breach of its own.
        let limits_attitude = limits.attitude;
        match self.command_attitude.solve(strokes) {
            Some(state) => {
                let tilt = state.tilt_rad();
                if tilt > limits_attitude.tilt_rad {
                    hit(
                        &mut self.limit_hits,
                        LimitKind::Tilt,
                        tilt > limits.gross_factor * limits_attitude.tilt_rad,
                    );
                }
                match self.command_attitude.tilt_rate(&state, velocities) {
                    Some(made) => {
                        let rate_ratio = (made.roll_rad_s.abs() / limits_attitude.roll_rate_rad_s)
                            .max(made.pitch_rad_s.abs() / limits_attitude.pitch_rate_rad_s);
                        if rate_ratio > 1.0 {
                            hit(
                                &mut self.limit_hits,
                                LimitKind::TiltRate,
                                rate_ratio > limits.gross_factor,
                            );
                        }
                    }
                    None => hit(&mut self.limit_hits, LimitKind::Unreachable, true),
                }
                let mismatch = ((pose.roll_rad - state.pose.roll_rad).abs() / POSE_MISMATCH_RAD)
                    .max((pose.pitch_rad - state.pose.pitch_rad).abs() / POSE_MISMATCH_RAD)
                    .max((pose.heave_m - state.pose.heave_m).abs() / POSE_MISMATCH_M);
                if mismatch > 1.0 {
                    hit(
                        &mut self.limit_hits,
                        LimitKind::PoseMismatch,
                        mismatch > 10.0,
                    );
                }
            }
            // Strokes that make no pose of this rig.
            None => hit(&mut self.limit_hits, LimitKind::Unreachable, true),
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
            // The time between the two commands by their origins, but never more than
            // the watchdog's own clock saw pass: an origin in the future must not buy a
            // larger jump.
            let origin_elapsed_ns = command
                .header
                .t_origin_ns
                .saturating_sub(last.header.t_origin_ns);
            let wall_elapsed_ns = now_ns.saturating_sub(self.last_good_ns);
            let elapsed_s =
                (origin_elapsed_ns.min(wall_elapsed_ns) as f64 * 1e-9).max(self.tick_period_s);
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
        first_gross
            .map(|kind| Breach { kind, gross: true })
            .or(first)
    }

    fn fresh(&self, now_ns: u64) -> bool {
        self.last_good.is_some() && now_ns.saturating_sub(self.last_good_ns) <= self.limits.stale_ns
    }

    /// The PLC's own e-stop is an e-stop here, in every state, and its fault a fault: the
    /// watchdog then never sends anything but e-stop (or park) to it, so only an
    /// operator reset can clear either (ISO 13850: the host must not release it). While
    /// the watchdog drives, a PLC that keeps parking (or parked, or off) for longer than
    /// `watchdog.plc_not_following_ms` — plc-udp told it to park after a silence, or it timed
    /// out by itself — faults too, so the watchdog parks its own path instead of driving
    /// a platform that no longer follows.
    fn check_plc(&mut self, now_ns: u64) {
        self.check_plc_status(now_ns);
        self.check_following(now_ns);
        let plc_state = self.plc_state();
        if self.reset_pending && !matches!(plc_state, Some(PlcState::EStop | PlcState::Fault)) {
            self.reset_pending = false;
        }
        match plc_state {
            Some(PlcState::EStop) if !self.reset_pending && self.state != WatchdogState::EStop => {
                self.start_requested_ns = None;
                self.transition(now_ns, WatchdogState::EStop, TransitionReason::PlcEStop);
            }
            Some(PlcState::Fault)
                if !self.reset_pending
                    && !matches!(self.state, WatchdogState::Fault | WatchdogState::EStop) =>
            {
                self.start_requested_ns = None;
                self.transition(now_ns, WatchdogState::Fault, TransitionReason::PlcFault);
            }
            _ => {}
        }
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        if !live {
            self.plc_not_following_since_ns = None;
            return;
        }
        match plc_state {
            Some(PlcState::Parking | PlcState::Parked | PlcState::Off) => {
                let since = *self.plc_not_following_since_ns.get_or_insert(now_ns);
                if now_ns.saturating_sub(since) > self.limits.plc_not_following_ns {
                    self.plc_not_following_since_ns = None;
                    self.transition(now_ns, WatchdogState::Fault, TransitionReason::PlcFault);
                }
            }
            _ => self.plc_not_following_since_ns = None,
        }
    }

    /// A `plc-status` fault (in every state but fault and e-stop): plc-udp dropped a status
    /// from the PLC's address whose sequence did not advance (frozen, replayed, spoofed)
    /// or accepted a restart of it (a power cycle); or, while the watchdog drives, the
    /// echoed accepted sequence is ahead of what was sent, or lags it by more than
    /// `watchdog.plc_echo_lag_ms` of datagrams. Also tracks when the sequence advanced.
    fn check_plc_status(&mut self, now_ns: u64) {
        let Some(status) = self.plc else {
            return;
        };
        if status.status_sequence != 0
            && self
                .plc_sequence_seen
                .is_none_or(|(sequence, _)| sequence != status.status_sequence)
        {
            self.plc_sequence_seen = Some((status.status_sequence, now_ns));
        }
        let counts = (status.status_out_of_order, status.status_restarts);
        let seen = *self.plc_counts_seen.get_or_insert(counts);
        self.plc_counts_seen = Some(counts);
        let mut untrusted = counts.0 > seen.0 || counts.1 > seen.1;
        let live = matches!(self.state, WatchdogState::SoftStart | WatchdogState::Active);
        let link_ok = PlcLinkState::from_code(status.link_state) == Some(PlcLinkState::Ok);
        if live && link_ok && status.last_sent_sequence != 0 {
            let lag = status
                .last_sent_sequence
                .wrapping_sub(status.last_accepted_sequence);
            // Ahead of what was sent (a wrapped-around lag) or too far behind.
            untrusted |= lag > self.limits.plc_echo_lag_datagrams;
        }
        if untrusted && !matches!(self.state, WatchdogState::Fault | WatchdogState::EStop) {
            self.start_requested_ns = None;
            self.transition(now_ns, WatchdogState::Fault, TransitionReason::PlcStatus);
        }
    }

    /// The following-error monitor: while the watchdog drives, parks or is parked and
    /// the PLC reports active, parking or parked, its actual strokes must stay within
    /// `watchdog.following_error_m` of the approved path; beyond it for longer than
    /// `watchdog.following_error_ms` is a `following-error` fault. A PLC that keeps
    /// reporting active while the watchdog is parked (it ignored park) for longer than
    /// `watchdog.plc_not_following_ms` is one too.
    fn check_following(&mut self, now_ns: u64) {
        let watched = matches!(
            self.state,
            WatchdogState::SoftStart
                | WatchdogState::Active
                | WatchdogState::Parking
                | WatchdogState::Parked
        );
        let plc_state = self.plc_state();
        let following = matches!(
            plc_state,
            Some(PlcState::Active | PlcState::Parking | PlcState::Parked)
        );
        let (Some(status), true, true) = (self.plc, watched, following) else {
            self.following_since_ns = None;
            self.plc_active_while_parked_since_ns = None;
            return;
        };
        let n = self.limits.actuator_count;
        let away = (0..n).any(|i| {
            (status.actual_stroke_m[i] - self.axes[i].position_m).abs()
                > self.limits.following_error_m
        });
        let since_awake = |since: u64| since.max(self.awake_since_ns);
        if away {
            let since = *self.following_since_ns.get_or_insert(now_ns);
            if now_ns.saturating_sub(since_awake(since)) > self.limits.following_error_ns {
                self.following_since_ns = None;
                self.transition(
                    now_ns,
                    WatchdogState::Fault,
                    TransitionReason::FollowingError,
                );
                return;
            }
        } else {
            self.following_since_ns = None;
        }
        if self.state == WatchdogState::Parked && plc_state == Some(PlcState::Active) {
            let since = *self.plc_active_while_parked_since_ns.get_or_insert(now_ns);
            if now_ns.saturating_sub(since_awake(since)) > self.limits.plc_not_following_ns {
                self.plc_active_while_parked_since_ns = None;
                self.transition(
                    now_ns,
                    WatchdogState::Fault,
                    TransitionReason::FollowingError,
                );
            }
        } else {
            self.plc_active_while_parked_since_ns = None;
        }
    }

    /// Whether a pending start may begin now: a fresh command, and a PLC that reports
    /// parked with its actual strokes at the middle (when a PLC is known: replays and
    /// benches run without one). Records why not.
    fn start_allowed(&mut self, fresh: bool) -> bool {
        if self.supervisor_lost(self.last_step_ns.unwrap_or(0)) {
            self.start_refusal = StartRefusal::SupervisorLost;
            return false;
        }
        let plc_state = self.plc_state();
        if let Some(status) = &self.plc {
            if plc_state != Some(PlcState::Parked) {
                self.start_refusal = StartRefusal::PlcNotParked;
                return false;
            }
            let n = self.limits.actuator_count;
            let off_middle = status.actual_stroke_m[..n]
                .iter()
                .any(|s| (s - self.limits.middle_m).abs() > self.limits.start_plc_tolerance_m);
            if off_middle {
                self.start_refusal = StartRefusal::PlcNotAtMiddle;
                return false;
            }
        }
        if !fresh {
            self.start_refusal = StartRefusal::Expired;
            return false;
        }
        self.start_refusal = StartRefusal::None;
        true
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
        let live = |state| matches!(state, WatchdogState::SoftStart | WatchdogState::Active);
        if live(self.state) && !live(next) {
            self.park_path_s = 0.0;
            self.park_timing = true;
        } else if live(next) {
            self.park_timing = false;
        }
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
        if let Some(requested_ns) = self.start_requested_ns {
            if self.state != WatchdogState::Parked {
                self.start_requested_ns = None;
            } else if self.start_allowed(fresh) {
                self.start_requested_ns = None;
                // The soft start begins where the PLC reports the actuators are (within
                // the start tolerance of the middle, so within one step of the path).
                if let Some(status) = self.plc {
                    for i in 0..n {
                        self.axes[i].position_m = status.actual_stroke_m[i];
                    }
                    self.path_state = self.path_attitude.solve(&status.actual_stroke_m[..n]);
                }
                self.transition(
                    now_ns,
                    WatchdogState::SoftStart,
                    TransitionReason::StartCommand,
                );
            } else if now_ns.saturating_sub(requested_ns) > self.limits.start_request_ns {
                // Too late: dropped, with the last reason kept in the status.
                self.start_requested_ns = None;
            }
        }
        let mut target = [self.limits.middle_m; MAX_ACTUATORS];
        let mut feed_forward = [0.0; MAX_ACTUATORS];
        let mut speed_limit = self.limits.speed_m_s;
        let hold = matches!(self.state, WatchdogState::EStop | WatchdogState::Stopped)
            || (self.state == WatchdogState::Fault && self.plc_state() == Some(PlcState::Fault));
        match self.state {
            // Hold: the path decelerates to rest where it is (in e-stop the PLC drove
            // off; a PLC in its own fault holds too).
            WatchdogState::EStop | WatchdogState::Stopped | WatchdogState::Fault if hold => {
                for i in 0..n {
                    target[i] = self.axes[i].position_m;
                }
            }
            WatchdogState::Parked
            | WatchdogState::Parking
            | WatchdogState::Fault
            | WatchdogState::EStop
            | WatchdogState::Stopped => {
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
        let limits = self.limits;
        let mut wanted_m_s = [0.0; MAX_ACTUATORS];
        for i in 0..n {
            let target_m = target[i].clamp(limits.stroke_low_m, limits.stroke_high_m);
            wanted_m_s[i] = wanted_velocity(
                &self.axes[i],
                target_m,
                feed_forward[i],
                speed_limit,
                &limits,
                dt_s,
            );
        }
        // The roll and pitch rates the path wants are limited on the strokes' own
        // attitude; the speed and margin caps hold again after that change.
        if let Some(state) = &self.path_state {
            if self
                .path_attitude
                .limit_wanted(state, &limits.attitude, &mut wanted_m_s)
            {
                for i in 0..n {
                    wanted_m_s[i] =
                        cap_velocity(&self.axes[i], wanted_m_s[i], speed_limit, &limits);
                }
            }
        }
        let previous = self.axes;
        for i in 0..n {
            self.axes[i] = track(self.axes[i], wanted_m_s[i], &limits, dt_s);
        }
        self.verify_attitude(&previous, dt_s);
        if self.park_timing {
            self.park_path_s += dt_s;
            if self.at_middle() {
                self.park_timing = false;
            }
        }
        if matches!(self.state, WatchdogState::Parking) && self.at_middle() {
            self.transition(now_ns, WatchdogState::Parked, TransitionReason::ParkDone);
        }
    }

    /// The path's own time from leaving live motion to arriving at the middle, s (still
    /// counting while it drives there; 0 before the first time it left live motion).
    pub fn park_path_time_s(&self) -> f64 {
        self.park_path_s
    }

    /// The new path strokes must keep the tilt and the roll and pitch rates (finite
    /// differences of forward kinematics) within the limits. The wanted-velocity limit
    /// before the step nearly always ensures it; when it did not (the axes lagged, or the
    /// strokes have no pose), the step is shortened, by bisection along the straight
    /// line from the previous strokes, to the longest part that holds, and the fallback
    /// is counted ([`LimitKind::PathAttitude`]). The tilt limits win over the stroke
    /// acceleration limit there.
    fn verify_attitude(&mut self, previous: &[Axis; MAX_ACTUATORS], dt_s: f64) {
        let n = self.limits.actuator_count;
        let limits = self.limits.attitude;
        let mut strokes = [0.0; MAX_ACTUATORS];
        for i in 0..n {
            strokes[i] = self.axes[i].position_m;
        }
        let Some(from) = self.path_state else {
            // No attitude to start from (cannot happen after a successful `new`).
            self.path_state = self.path_attitude.solve(&strokes[..n]);
            return;
        };
        if let Some(to) = self.path_attitude.solve(&strokes[..n]) {
            if Attitude::step_within(&from, &to, dt_s, &limits) {
                self.path_state = Some(to);
                return;
            }
        }
        self.limit_hits[LimitKind::PathAttitude.code() as usize] += 1;
        let mut good = (0.0, from);
        let mut bad = 1.0;
        let mut candidate = [0.0; MAX_ACTUATORS];
        for _ in 0..ATTITUDE_BISECTIONS {
            let mid = 0.5 * (good.0 + bad);
            for i in 0..n {
                candidate[i] = previous[i].position_m + mid * (strokes[i] - previous[i].position_m);
            }
            match self.path_attitude.solve(&candidate[..n]) {
                Some(state) if Attitude::step_within(&from, &state, dt_s, &limits) => {
                    good = (mid, state);
                }
                _ => bad = mid,
            }
        }
        let (fraction, state) = good;
        for i in 0..n {
            let position_m =
                previous[i].position_m + fraction * (strokes[i] - previous[i].position_m);
            let velocity_m_s = (position_m - previous[i].position_m) / dt_s;
            self.axes[i] = Axis {
                position_m,
                velocity_m_s,
                acceleration_m_s2: (velocity_m_s - previous[i].velocity_m_s) / dt_s,
            };
        }
        self.path_state = Some(state);
    }

    fn output(&self, now_ns: u64, t_origin_ns: u64) -> WatchdogOutput {
        let n = self.limits.actuator_count;
        let mode = match self.state {
            _ if self.reset_pending => SetpointMode::Reset,
            WatchdogState::Parked => SetpointMode::Park,
            WatchdogState::EStop => SetpointMode::EStop,
            WatchdogState::Stopped => SetpointMode::Hold,
            // A PLC in its own fault is sent hold (it ignores everything but the reset;
            // park would be an attempt to release it), and the path holds with it.
            WatchdogState::Fault if self.plc_state() == Some(PlcState::Fault) => SetpointMode::Hold,
            WatchdogState::Fault if self.at_middle() => SetpointMode::Park,
            // A PLC that is not following (off after a reset, parking or parked) parks
            // by itself; active setpoints would have to start from its actual strokes,
            // and a PLC that parked on its own timeout refuses them until it is sent
            // park. The watchdog is the one that decides this (plc-udp only reports the
            // PLC's state): while parking, and in a fault (the plc-fault of a PLC that
            // parked by itself, or any other while the PLC parks).
            WatchdogState::Parking | WatchdogState::Fault
                if matches!(
                    self.plc_state(),
                    Some(PlcState::Off | PlcState::Parking | PlcState::Parked)
                ) =>
            {
                SetpointMode::Park
            }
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
            start_refusal: self.start_refusal.code(),
            operator_commands_dropped: self.operator_dropped,
            park_path_time_ns: (self.park_path_s * 1e9) as u64,
        };
        WatchdogOutput { setpoint, status }
    }
}

/// The speed one axis of the path wants toward `target_m` with velocity feed-forward:
/// a position correction capped by the stopping distance at the acceleration limit (so
/// the path brakes in time instead of overshooting), then [`cap_velocity`].
fn wanted_velocity(
    axis: &Axis,
    target_m: f64,
    feed_forward_m_s: f64,
    speed_limit_m_s: f64,
    limits: &Limits,
    dt_s: f64,
) -> f64 {
    // Error against where feed-forward alone would take the axis this step, so that a
    // smoothly moving target is met at its current sample, not one step ahead or behind.
    let error_m = target_m - axis.position_m - feed_forward_m_s * dt_s;
    let braking_m_s = (2.0 * BRAKING_FRACTION * limits.acceleration_m_s2 * error_m.abs()).sqrt();
    let correction_m_s = (FOLLOW_GAIN_1_S * error_m).clamp(-braking_m_s, braking_m_s);
    cap_velocity(
        axis,
        feed_forward_m_s + correction_m_s,
        speed_limit_m_s,
        limits,
    )
}

/// The speed limit, and the stroke margins as the same braking law: toward a margin the
/// axis never goes faster than it can stop before it (at [`BRAKING_FRACTION`] of the
/// acceleration limit, which leaves room for the jerk limit's build-up). So a command
/// that cruises into the margin, goes stale or faults there is followed by a path that
/// brakes, never by one that stops dead at the margin.
fn cap_velocity(axis: &Axis, wanted_m_s: f64, speed_limit_m_s: f64, limits: &Limits) -> f64 {
    let braking =
        |room_m: f64| (2.0 * BRAKING_FRACTION * limits.acceleration_m_s2 * room_m.max(0.0)).sqrt();
    let up_m_s = braking(limits.stroke_high_m - axis.position_m).min(speed_limit_m_s);
    let down_m_s = braking(axis.position_m - limits.stroke_low_m).min(speed_limit_m_s);
    wanted_m_s.clamp(-down_m_s, up_m_s)
}

/// The most whole periods of `tick_period_s` one step may cover: [`MAX_CATCH_UP_S`].
fn catch_up_periods(tick_period_s: f64) -> u32 {
    // Less a hair, so that 0.25 s / 1 ms is 250 periods, not 251 by rounding.
    ((MAX_CATCH_UP_S / tick_period_s) - 1e-6).ceil().max(1.0) as u32
}

/// One step of the acceleration- and jerk-limited tracking of a wanted speed.
fn track(axis: Axis, wanted_m_s: f64, limits: &Limits, dt_s: f64) -> Axis {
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
