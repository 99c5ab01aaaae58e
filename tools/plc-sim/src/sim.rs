//! The simulated PLC: judges every datagram, runs the state machine and the actuators.
//!
//! Clock-free: [`PlcSim::step`] advances the simulation by one fixed 1 ms step and a
//! datagram handed to [`PlcSim::on_datagram`] is taken as received at the current step.
//! The shell ([`crate::serve`]) binds both to a socket and a real clock; tests drive them
//! by hand. Nothing here allocates after [`PlcSim::new`].
//!
//! What the simulated PLC does (docs/plc-protocol.md):
//! - starts parked at the middle;
//! - mode active: follows the setpoints (state active); mode hold: holds where it is
//!   (state active, or parked if parked); mode park: drives to the middle at the parking
//!   speed (parking, then parked within `parked_tolerance_m`); mode e-stop: stops where
//!   it is (state e-stop), and only mode reset (4) leaves e-stop or fault, standing
//!   still (parked at the middle, else off);
//! - without an accepted datagram for `comm_timeout_ms` while active, parks by itself.
//!
//! What it judges (each counted by kind, the first ten kept in detail): malformed
//! datagrams (dropped), sequence gaps, repeats and steps back (repeats and steps back are
//! dropped, except as the restart of a link silent for the comm timeout), the actuator
//! count, the stroke range, the speed and acceleration the stream implies, a switch to
//! active away from the actual position, leaving e-stop or fault other than by reset, non-zero
//! reserved fields and origin times that go back between active datagrams (equal times are
//! allowed: the host may send several setpoints for one tick; the interval is then the
//! nominal period). An active setpoint with the
//! wrong count or out of range is not applied (the last one stays); hold, park and
//! e-stop are obeyed whatever their strokes, because refusing them would be less safe.
//! The tilt and tilt rate of active strokes are judged by the simulator's own 3-RPS
//! kinematics ([`crate::attitude`]); leaving e-stop or fault takes the reset mode.

use std::collections::BTreeMap;

use efds_config::platform::Mechanism;
use efds_config::plc_sim::JudgeTimeBase;
use efds_config::{Config, ConfigError, PlatformParams, PlcFormat, PlcSimParams};
use efds_ride::rig4post;

use crate::attitude::Attitude;
use serde::{Deserialize, Serialize};

use crate::actuator::{ActuatorModel, ActuatorState};
use crate::posts::{post_stroke_m, PostRig, POSTS};
use crate::wire::{self, Malformed, Mode, Setpoint, State, Status, SLOTS, STATUS_LEN, UNIT_M};

/// The fixed simulation step, ns.
pub const STEP_NS: u64 = 1_000_000;
/// How many violations are kept in detail.
pub const FIRST_VIOLATIONS_KEPT: usize = 10;

/// The bits of a status datagram's fault word as the simulator sets them.
/// The tilt the 0.01 mm quantisation of three strokes can make on the rig, rad
/// (one unit over half a metre, a conservative lever for the default rig's 1.2–1.6 m).
const TILT_QUANTUM_RAD: f64 = UNIT_M / 0.5;

pub mod fault_bits {
    /// Parked by itself after the comm timeout; latched: active setpoints are refused
    /// until the host acknowledges with a park datagram, which clears it.
    pub const COMM_TIMEOUT: u32 = 1 << 0;
    /// The last active setpoint was refused (count, range, e-stop); cleared by the next
    /// accepted one.
    pub const SETPOINT_REFUSED: u32 = 1 << 1;
    /// A speed, acceleration or jump violation was seen since start (latched).
    pub const LIMIT_VIOLATION: u32 = 1 << 2;
    /// Powered up (the `power_cycle_at_s` test event); latched like [`COMM_TIMEOUT`]:
    /// active setpoints are refused until a park datagram acknowledges it.
    pub const POWERED_UP: u32 = 1 << 3;
    /// A drive fault (the `drive_fault_at_s` test event); state fault until a reset.
    pub const DRIVE_FAULT: u32 = 1 << 16;
}

mod history;
mod judge;
mod report;
mod settings;
mod violation;

use history::{History, Sample};
pub use report::{ParkCause, ParkingRecord, SimReport};
pub use settings::{SettingsError, SimSettings, WireFormat};
pub use violation::{Disposition, SequenceError, Violation, ViolationKind};

#[derive(Debug, Clone, Default)]
struct Counters {
    received: u64,
    accepted: u64,
    dropped: u64,
    malformed: [u64; Malformed::ALL.len()],
    sequence: [u64; SequenceError::ALL.len()],
    missing: u64,
    restarts: u64,
    violations: [u64; ViolationKind::ALL.len()],
    comm_timeouts: u64,
    refused_after_timeout: u64,
    refused_in_own_stop: u64,
    mode_changes: u64,
    state_changes: u64,
    events: StatusEventCounts,
}

/// Status datagrams kept for the replay test event: the oldest is 32 periods old.
const REPLAY_RING: usize = 32;

/// What the status and park test events did (`plc_sim.status_freeze_at_s` etc.).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StatusEventCounts {
    /// Status datagrams sent frozen (the same bytes as the last real one).
    pub status_frozen: u64,
    /// Old status datagrams replayed.
    pub status_replayed: u64,
    /// Spoofed status datagrams sent.
    pub status_spoofed: u64,
    /// Park datagrams taken as hold.
    pub parks_ignored: u64,
    /// Power cycles.
    pub power_cycles: u64,
}

/// The simulated PLC.
#[derive(Debug, Clone)]
pub struct PlcSim {
    settings: SimSettings,
    model: ActuatorModel,
    middle_m: f64,
    comm_timeout_steps: u64,
    status_period_steps: u64,
    acceleration_half_window: usize,
    /// Until this step, datagrams refused in a PLC's own e-stop or fault are not the
    /// host's violation (it has not heard of it yet).
    own_stop_grace_until_step: u64,
    /// The judge's own kinematics of the rig (rps3 and post4; other mechanisms: no tilt
    /// check).
    attitude: Option<Attitude>,
    /// post4: the hydraulic posts with the car on them, in place of `model`'s lag.
    posts: Option<Box<PostRig>>,
    actuators: [ActuatorState; SLOTS],
    target_m: [f64; SLOTS],
    state: State,
    /// In state active: holding still (mode hold) rather than following setpoints.
    holding: bool,
    steps: u64,
    any_datagram: bool,
    last_accepted_step: u64,
    last_sequence: Option<(u32, u64)>,
    last_accepted_sequence: u32,
    last_mode: Option<Mode>,
    fault_bits: u32,
    history: History,
    counters: Counters,
    first_violations: Vec<Violation>,
    last_parking: Option<ParkingRecord>,
    /// The status sequence of the last status datagram sent (0: none yet).
    status_sequence: u32,
    /// The last status datagrams sent, oldest first once full (for the replay event).
    status_ring: [[u8; STATUS_LEN]; REPLAY_RING],
    status_ring_next: usize,
    status_ring_len: usize,
    /// The datagram repeated while the freeze event lasts.
    frozen_status: Option<[u8; STATUS_LEN]>,
}

impl PlcSim {
    /// A PLC parked at the middle of the stroke, at rest.
    pub fn new(settings: SimSettings) -> Result<Self, SettingsError> {
        if !(1..=SLOTS).contains(&settings.actuator_count) {
            return Err(SettingsError::ActuatorCount(settings.actuator_count));
        }
        if !(settings.stroke_min_m.is_finite()
            && settings.stroke_max_m.is_finite()
            && settings.stroke_min_m < settings.stroke_max_m)
        {
            return Err(SettingsError::StrokeRange {
                min_m: settings.stroke_min_m,
                max_m: settings.stroke_max_m,
            });
        }
        if settings.nominal_period_ns == 0 {
            return Err(SettingsError::NominalPeriod);
        }
        settings.params.validate()?;
        let middle_m = 0.5 * (settings.stroke_min_m + settings.stroke_max_m);
        let posts = if settings.platform.mechanism == Mechanism::Post4 {
            let stroke_m = settings.stroke_max_m - settings.stroke_min_m;
            if settings.actuator_count != POSTS || (stroke_m - post_stroke_m()).abs() > 1e-9 {
                return Err(SettingsError::Posts {
                    actuator_count: settings.actuator_count,
                    stroke_m,
                    post_stroke_m: post_stroke_m(),
                });
            }
            Some(Box::new(PostRig::new(
                rig4post::car_on_rig(),
                middle_m,
                settings.params.post4_velocity_feedforward,
            )))
        } else {
            None
        };
        let params = &settings.params;
        let step_s = STEP_NS as f64 * 1e-9;
        let model = ActuatorModel::new(
            params.actuator_time_constant_s,
            params.max_speed_m_s,
            params.max_acceleration_m_s2,
            step_s,
        );
        let steps_for = |ms: u32| (u64::from(ms) * 1_000_000).div_ceil(STEP_NS).max(1);
        let acceleration_half_window = params.acceleration_window_datagrams as usize;
        let mut actuators = [ActuatorState::at_rest(0.0); SLOTS];
        let mut target_m = [0.0; SLOTS];
        for (actuator, target) in actuators
            .iter_mut()
            .zip(target_m.iter_mut())
            .take(settings.actuator_count)
        {
            *actuator = ActuatorState::at_rest(middle_m);
            *target = middle_m;
        }
        Ok(Self {
            comm_timeout_steps: steps_for(params.comm_timeout_ms),
            status_period_steps: steps_for(params.status_period_ms),
            // Deep enough for the acceleration windows and the receive-time speed check.
            history: History::with_capacity(
                (2 * acceleration_half_window + 1).max(judge::RECEIVE_REACH_DEPTH + 1),
            ),
            acceleration_half_window,
            own_stop_grace_until_step: 0,
            attitude: Attitude::new(&settings.platform),
            posts,
            settings,
            model,
            middle_m,
            actuators,
            target_m,
            state: State::Parked,
            holding: false,
            steps: 0,
            any_datagram: false,
            last_accepted_step: 0,
            last_sequence: None,
            last_accepted_sequence: 0,
            last_mode: None,
            fault_bits: 0,
            counters: Counters::default(),
            first_violations: Vec::with_capacity(FIRST_VIOLATIONS_KEPT),
            last_parking: None,
            status_sequence: 0,
            status_ring: [[0; STATUS_LEN]; REPLAY_RING],
            status_ring_next: 0,
            status_ring_len: 0,
            frozen_status: None,
        })
    }

    /// The settings it runs with.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The last parking, if any.
    pub fn last_parking(&self) -> Option<ParkingRecord> {
        self.last_parking
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Actual stroke of actuator `index`, m (0.0 past the rig's count).
    pub fn stroke_m(&self, index: usize) -> f64 {
        self.actuators.get(index).map_or(0.0, |a| a.stroke_m)
    }

    /// Simulation time, s.
    pub fn sim_time_s(&self) -> f64 {
        self.steps as f64 * STEP_NS as f64 * 1e-9
    }

    /// Violations of `kind` so far.
    pub fn violations(&self, kind: ViolationKind) -> u64 {
        self.counters
            .violations
            .get(kind.index())
            .copied()
            .unwrap_or(0)
    }

    /// Malformed datagrams of `kind` so far.
    pub fn malformed(&self, kind: Malformed) -> u64 {
        self.counters
            .malformed
            .get(kind.index())
            .copied()
            .unwrap_or(0)
    }

    /// Sequence errors of `kind` so far.
    pub fn sequence_errors(&self, kind: SequenceError) -> u64 {
        self.counters
            .sequence
            .get(kind.index())
            .copied()
            .unwrap_or(0)
    }

    /// Self-parkings after the comm timeout so far.
    pub fn comm_timeouts(&self) -> u64 {
        self.counters.comm_timeouts
    }

    /// The violations kept in detail (the first [`FIRST_VIOLATIONS_KEPT`]).
    pub fn first_violations(&self) -> &[Violation] {
        &self.first_violations
    }

    /// The status the PLC reports now.
    pub fn status(&self) -> Status {
        let mut actual_stroke_m = [0.0; SLOTS];
        for (out, actuator) in actual_stroke_m
            .iter_mut()
            .zip(self.actuators.iter())
            .take(self.settings.actuator_count)
        {
            *out = actuator.stroke_m;
        }
        Status {
            state: self.state,
            last_accepted_sequence: self.last_accepted_sequence,
            fault_bits: self.fault_bits,
            actual_stroke_m,
            status_sequence: self.status_sequence,
        }
    }

    /// Encode the current status datagram into `out` (with the status sequence of the
    /// last one sent; [`Self::next_status_datagrams`] advances it).
    pub fn encode_status(&self, out: &mut [u8; STATUS_LEN]) {
        wire::encode_status(&self.status(), out);
    }

    /// What the status and park test events did so far.
    pub fn status_events(&self) -> StatusEventCounts {
        self.counters.events
    }

    /// True while the test event that starts at `at_s` lasts (`event_duration_s`).
    fn event_on(&self, at_s: f64) -> bool {
        let now_s = self.sim_time_s();
        at_s >= 0.0 && now_s >= at_s && now_s < at_s + self.settings.params.event_duration_s
    }

    /// The status datagrams due now (call when [`Self::step`] says one is due): the real
    /// one with the next status sequence (or, while the freeze event lasts, the last one
    /// again), then, during the replay or spoof events, one more. Returns how many of
    /// `out` to send, in order.
    pub fn next_status_datagrams(&mut self, out: &mut [[u8; STATUS_LEN]; 2]) -> usize {
        let params = &self.settings.params;
        let (freeze_at_s, replay_at_s, spoof_at_s) = (
            params.status_freeze_at_s,
            params.status_replay_at_s,
            params.status_spoof_at_s,
        );
        if self.event_on(freeze_at_s) && self.status_ring_len > 0 {
            let last = (self.status_ring_next + REPLAY_RING - 1) % REPLAY_RING;
            let frozen = *self.frozen_status.get_or_insert(self.status_ring[last]);
            out[0] = frozen;
            self.counters.events.status_frozen += 1;
            return 1;
        }
        self.frozen_status = None;
        self.status_sequence = self.status_sequence.wrapping_add(1);
        let mut real = [0; STATUS_LEN];
        self.encode_status(&mut real);
        out[0] = real;
        let oldest = if self.status_ring_len == REPLAY_RING {
            Some(self.status_ring[self.status_ring_next])
        } else {
            None
        };
        self.status_ring[self.status_ring_next] = real;
        self.status_ring_next = (self.status_ring_next + 1) % REPLAY_RING;
        self.status_ring_len = (self.status_ring_len + 1).min(REPLAY_RING);
        if self.event_on(replay_at_s) {
            if let Some(old) = oldest {
                out[1] = old;
                self.counters.events.status_replayed += 1;
                return 2;
            }
        }
        if self.event_on(spoof_at_s) {
            let mut spoof = self.status();
            spoof.state = State::Parked;
            spoof.fault_bits = 0;
            spoof.status_sequence = self.status_sequence.wrapping_add(1);
            for slot in spoof
                .actual_stroke_m
                .iter_mut()
                .take(self.settings.actuator_count)
            {
                *slot = self.middle_m;
            }
            wire::encode_status(&spoof, &mut out[1]);
            self.counters.events.status_spoofed += 1;
            return 2;
        }
        1
    }

    /// The power cycle test event: off, status sequence from 1, the setpoint sequence
    /// forgotten, actuators where they are, active refused until a park.
    fn power_cycle(&mut self) {
        self.counters.events.power_cycles += 1;
        self.history.clear();
        self.holding = false;
        for actuator in self.actuators.iter_mut() {
            actuator.velocity_m_s = 0.0;
        }
        self.status_sequence = 0;
        self.status_ring_len = 0;
        self.status_ring_next = 0;
        self.last_sequence = None;
        self.last_accepted_sequence = 0;
        self.fault_bits = fault_bits::POWERED_UP;
        self.set_state(State::Off);
    }

    /// True while park datagrams are taken as hold (the ignore-park test event); counts.
    pub(crate) fn ignoring_park(&mut self) -> bool {
        let on = self.event_on(self.settings.params.ignore_park_at_s);
        if on {
            self.counters.events.parks_ignored += 1;
        }
        on
    }

    /// Advance the simulation by one step ([`STEP_NS`]); returns whether a status
    /// datagram is due now.
    pub fn step(&mut self) -> bool {
        self.steps += 1;
        // Test events: the PLC's own e-stop button, a drive fault.
        let now_s = self.sim_time_s();
        let step_s = STEP_NS as f64 * 1e-9;
        let due = |at_s: f64| at_s >= 0.0 && now_s >= at_s && now_s - step_s < at_s;
        if due(self.settings.params.estop_at_s) {
            self.history.clear();
            self.holding = false;
            for actuator in self.actuators.iter_mut() {
                actuator.velocity_m_s = 0.0;
            }
            self.set_state(State::EStop);
            self.own_stop_grace_until_step = self.steps + self.comm_timeout_steps;
        }
        if due(self.settings.params.drive_fault_at_s) && self.state != State::EStop {
            self.own_stop_grace_until_step = self.steps + self.comm_timeout_steps;
            self.history.clear();
            self.holding = false;
            for actuator in self.actuators.iter_mut() {
                actuator.velocity_m_s = 0.0;
            }
            self.fault_bits |= fault_bits::DRIVE_FAULT;
            self.set_state(State::Fault);
        }
        if due(self.settings.params.power_cycle_at_s) {
            self.power_cycle();
        }
        if self.state == State::Active
            && self.steps - self.last_accepted_step >= self.comm_timeout_steps
        {
            self.counters.comm_timeouts += 1;
            self.fault_bits |= fault_bits::COMM_TIMEOUT;
            self.start_parking(ParkCause::CommTimeout);
        }
        if self.posts.is_some() {
            self.step_posts();
        } else {
            self.step_actuators();
        }
        // On the clock's own multiples of the period, not relative to the first datagram.
        self.any_datagram && self.steps.checked_rem(self.status_period_steps) == Some(0)
    }

    /// Every actuator within the parked tolerance of the middle.
    pub(crate) fn at_middle(&self) -> bool {
        let tolerance_m = self.settings.params.parked_tolerance_m;
        self.actuators
            .iter()
            .take(self.settings.actuator_count)
            .all(|a| (a.stroke_m - self.middle_m).abs() <= tolerance_m)
    }

    /// Parking reached the middle: state parked.
    fn check_parked(&mut self) {
        if self.state == State::Parking && self.at_middle() {
            let parked_s = self.sim_time_s();
            if let Some(record) = self.last_parking.as_mut() {
                record.parked_s = Some(parked_s);
            }
            self.set_state(State::Parked);
        }
    }

    /// One step of the four-post rig.
    fn step_posts(&mut self) {
        let Some(posts) = self.posts.as_mut() else {
            return;
        };
        let step_s = STEP_NS as f64 * 1e-9;
        match self.state {
            State::Active => posts.follow(&self.target_m, step_s),
            State::Parking | State::Parked => {
                posts.park(self.settings.params.parking_speed_m_s, step_s);
            }
            State::EStop | State::Off | State::Fault => posts.stop(step_s),
        }
        posts.write_actuators(&mut self.actuators);
        if matches!(self.state, State::Parking) {
            self.check_parked();
        }
    }

    /// One step of the lagged actuators.
    fn step_actuators(&mut self) {
        let n = self.settings.actuator_count;
        let params = &self.settings.params;
        match self.state {
            State::Active => {
                for (actuator, target_m) in self.actuators.iter_mut().zip(self.target_m).take(n) {
                    self.model.step(actuator, target_m, params.max_speed_m_s);
                }
            }
            State::Parking | State::Parked => {
                for actuator in self.actuators.iter_mut().take(n) {
                    self.model
                        .step(actuator, self.middle_m, params.parking_speed_m_s);
                }
                self.check_parked();
            }
            State::EStop | State::Off | State::Fault => {
                for actuator in self.actuators.iter_mut() {
                    actuator.velocity_m_s = 0.0;
                }
            }
        }
    }

    /// post4: the simulated rig (the car's body motion, the posts); `None` otherwise.
    pub fn post_rig(&self) -> Option<&PostRig> {
        self.posts.as_deref()
    }

    /// Judge and obey one received datagram, taken as received at the current step.
    pub fn on_datagram(&mut self, datagram: &[u8]) -> Disposition {
        self.counters.received += 1;
        self.any_datagram = true;
        let decoded = match self.settings.format {
            WireFormat::V1 => wire::decode_setpoint_v1(datagram),
            WireFormat::Bare => wire::decode_bare(datagram, self.settings.actuator_count),
        };
        let setpoint = match decoded {
            Ok(setpoint) => setpoint,
            Err(kind) => {
                if let Some(count) = self.counters.malformed.get_mut(kind.index()) {
                    *count += 1;
                }
                return Disposition::Malformed(kind);
            }
        };
        if !self.sequence_admits(&setpoint) {
            self.counters.dropped += 1;
            return Disposition::Dropped;
        }
        if let Some(last_mode) = self.last_mode {
            if last_mode != setpoint.mode {
                self.counters.mode_changes += 1;
            }
        }
        self.last_mode = Some(setpoint.mode);
        let disposition = self.judge_and_obey(&setpoint);
        match disposition {
            Disposition::Accepted => {
                self.counters.accepted += 1;
                self.last_accepted_step = self.steps;
                self.last_accepted_sequence = setpoint.sequence.unwrap_or(0);
                if setpoint.mode == Mode::Park || self.settings.format == WireFormat::Bare {
                    self.fault_bits &= !(fault_bits::COMM_TIMEOUT | fault_bits::POWERED_UP);
                }
            }
            Disposition::Dropped | Disposition::Malformed(_) => self.counters.dropped += 1,
        }
        disposition
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
