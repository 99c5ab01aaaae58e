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

use efds_config::plc_sim::JudgeTimeBase;
use efds_config::{Config, ConfigError, PlatformParams, PlcFormat, PlcSimParams};

use crate::attitude::RpsAttitude;
use serde::Serialize;

use crate::actuator::{ActuatorModel, ActuatorState};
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
    /// A drive fault (the `drive_fault_at_s` test event); state fault until a reset.
    pub const DRIVE_FAULT: u32 = 1 << 16;
}

/// The datagram format the simulator listens for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireFormat {
    /// Protocol v1.
    V1,
    /// The dissertation's bare strokes.
    Bare,
}

impl WireFormat {
    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            WireFormat::V1 => "v1",
            WireFormat::Bare => "bare",
        }
    }
}

/// Everything the simulator needs to know about the rig and the link.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// The datagram format.
    pub format: WireFormat,
    /// The rig's actuators, 1..=6.
    pub actuator_count: usize,
    /// Stroke at the retracted end, m.
    pub stroke_min_m: f64,
    /// Stroke at the extended end, m.
    pub stroke_max_m: f64,
    /// The host's nominal datagram period, ns.
    pub nominal_period_ns: u64,
    /// The simulator's own parameters.
    pub params: PlcSimParams,
    /// The rig's geometry (for the judge's own attitude of the strokes).
    pub platform: PlatformParams,
}

impl SimSettings {
    /// From a validated config: `[plc].format`, `[platform]`, `pipeline.tick_period_us`,
    /// `[plc_sim]`.
    pub fn from_config(config: &Config) -> Self {
        Self {
            format: match config.plc.format {
                PlcFormat::V1 => WireFormat::V1,
                PlcFormat::Bare => WireFormat::Bare,
            },
            actuator_count: config.platform.actuator_count(),
            stroke_min_m: config.platform.stroke_min_m,
            stroke_max_m: config.platform.stroke_max_m,
            nominal_period_ns: u64::from(config.pipeline.tick_period_us) * 1_000,
            params: config.plc_sim.clone(),
            platform: config.platform.clone(),
        }
    }
}

/// Settings the simulator cannot run with.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// Not 1..=6 actuators.
    #[error("actuator count {0} is outside 1..=6")]
    ActuatorCount(usize),
    /// The stroke range is empty or not finite.
    #[error("stroke range {min_m}..{max_m} m is not a finite, non-empty range")]
    StrokeRange {
        /// Retracted end, m.
        min_m: f64,
        /// Extended end, m.
        max_m: f64,
    },
    /// A zero nominal period.
    #[error("nominal datagram period must be positive")]
    NominalPeriod,
    /// `[plc_sim]` is out of range.
    #[error(transparent)]
    Params(#[from] ConfigError),
}

/// The kinds of violation the simulator counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViolationKind {
    /// The datagram's actuator count is not the rig's.
    ActuatorCount,
    /// An active stroke outside `[stroke_min, stroke_max]`.
    StrokeRange,
    /// The speed implied by two consecutive setpoints is above the limit.
    Speed,
    /// The acceleration implied by the setpoints is above the limit.
    Acceleration,
    /// A switch to active with a setpoint away from the actual stroke.
    ModeJump,
    /// A mode other than park or e-stop while in e-stop.
    EStopExit,
    /// A reserved word or an unused stroke slot is not 0.
    Reserved,
    /// `t_origin_ns` went back from one active datagram to the next.
    OriginTime,
    /// The roll or pitch the active strokes make (the judge's own 3-RPS kinematics) is
    /// beyond `plc_sim.max_tilt_deg`.
    Tilt,
    /// The roll or pitch rate of the active strokes is beyond `plc_sim.max_tilt_rate_deg_s`.
    TiltRate,
}

impl ViolationKind {
    /// Every kind.
    pub const ALL: [ViolationKind; 10] = [
        ViolationKind::ActuatorCount,
        ViolationKind::StrokeRange,
        ViolationKind::Speed,
        ViolationKind::Acceleration,
        ViolationKind::ModeJump,
        ViolationKind::EStopExit,
        ViolationKind::Reserved,
        ViolationKind::OriginTime,
        ViolationKind::Tilt,
        ViolationKind::TiltRate,
    ];

    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            ViolationKind::ActuatorCount => "actuator-count",
            ViolationKind::StrokeRange => "stroke-range",
            ViolationKind::Speed => "speed",
            ViolationKind::Acceleration => "acceleration",
            ViolationKind::ModeJump => "mode-jump",
            ViolationKind::EStopExit => "e-stop-exit",
            ViolationKind::Reserved => "reserved",
            ViolationKind::OriginTime => "origin-time",
            ViolationKind::Tilt => "tilt",
            ViolationKind::TiltRate => "tilt-rate",
        }
    }

    fn index(self) -> usize {
        match self {
            ViolationKind::ActuatorCount => 0,
            ViolationKind::StrokeRange => 1,
            ViolationKind::Speed => 2,
            ViolationKind::Acceleration => 3,
            ViolationKind::ModeJump => 4,
            ViolationKind::EStopExit => 5,
            ViolationKind::Reserved => 6,
            ViolationKind::OriginTime => 7,
            ViolationKind::Tilt => 8,
            ViolationKind::TiltRate => 9,
        }
    }
}

impl Serialize for ViolationKind {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

/// The kinds of sequence error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceError {
    /// Datagrams missing (the datagram is accepted).
    Gap,
    /// The same sequence again (dropped).
    Repeat,
    /// A sequence before the last one (dropped).
    Backwards,
}

impl SequenceError {
    /// Every kind.
    pub const ALL: [SequenceError; 3] = [
        SequenceError::Gap,
        SequenceError::Repeat,
        SequenceError::Backwards,
    ];

    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            SequenceError::Gap => "gap",
            SequenceError::Repeat => "repeat",
            SequenceError::Backwards => "backwards",
        }
    }

    fn index(self) -> usize {
        match self {
            SequenceError::Gap => 0,
            SequenceError::Repeat => 1,
            SequenceError::Backwards => 2,
        }
    }
}

/// One violation in detail.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Violation {
    /// The datagram's number among all received, from 1.
    pub datagram: u64,
    /// Its sequence (v1 only).
    pub sequence: Option<u32>,
    /// The kind.
    pub kind: ViolationKind,
    /// Simulation time of receipt, s.
    pub sim_time_s: f64,
    /// The actuator concerned (the worst one), from 0.
    pub actuator: Option<usize>,
    /// The offending value (m, m/s, m/s², a count or a mode word, by kind).
    pub value: f64,
    /// The limit it broke, in the same unit (with the tolerances applied).
    pub limit: Option<f64>,
}

/// What became of one datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Disposition {
    /// Decoded, judged and obeyed.
    Accepted,
    /// Decoded but not obeyed (repeat, step back, refused active setpoint).
    Dropped,
    /// Not decodable.
    Malformed(Malformed),
}

/// A fixed-capacity ring of the latest accepted active setpoints, for the speed and
/// acceleration checks.
#[derive(Debug, Clone)]
struct History {
    samples: Vec<Sample>,
    newest: usize,
    len: usize,
}

#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    /// Judge time (origin or nominal), ns; only differences matter.
    t_ns: u64,
    sequence: Option<u32>,
    t_origin_ns: Option<u64>,
    stroke_m: [f64; SLOTS],
    /// (roll, pitch) the strokes make, rad, when the judge knows the mechanism.
    tilt_rad: Option<(f64, f64)>,
}

impl History {
    fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: vec![Sample::default(); capacity.max(1)],
            newest: 0,
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn push(&mut self, sample: Sample) {
        let capacity = self.samples.len();
        self.newest = (self.newest + 1) % capacity;
        if let Some(slot) = self.samples.get_mut(self.newest) {
            *slot = sample;
        }
        self.len = (self.len + 1).min(capacity);
    }

    /// The sample `age` pushes ago (0 = newest), if held.
    fn back(&self, age: usize) -> Option<&Sample> {
        let capacity = self.samples.len();
        if age >= self.len {
            return None;
        }
        self.samples.get((self.newest + capacity - age) % capacity)
    }
}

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
    /// The judge's own kinematics of the rig (rps3 only; other mechanisms: no tilt check).
    attitude: Option<RpsAttitude>,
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
}

/// Why the PLC started to park.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParkCause {
    /// A datagram with mode park.
    ParkCommand,
    /// No accepted datagram for the comm timeout while active.
    CommTimeout,
}

/// The last parking, for the report: how far and how fast the actuators were when it
/// began, how long after the last accepted datagram, and when they were parked, so that
/// a test can hold the time to park against the bound its limits allow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParkingRecord {
    /// Why it parked.
    pub cause: ParkCause,
    /// Simulation time at which parking began, s.
    pub started_s: f64,
    /// Simulation time of the last accepted datagram before that, s.
    pub last_accepted_before_s: f64,
    /// The largest distance of an actuator from the middle when parking began, m.
    pub start_offset_m: f64,
    /// The largest actuator speed when parking began, m/s.
    pub start_speed_m_s: f64,
    /// Simulation time at which every actuator was within the parked tolerance, s
    /// (None: not parked yet).
    pub parked_s: Option<f64>,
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
        let params = &settings.params;
        let step_s = STEP_NS as f64 * 1e-9;
        let model = ActuatorModel::new(
            params.actuator_time_constant_s,
            params.max_speed_m_s,
            params.max_acceleration_m_s2,
            step_s,
        );
        let middle_m = 0.5 * (settings.stroke_min_m + settings.stroke_max_m);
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
            history: History::with_capacity(2 * acceleration_half_window + 1),
            acceleration_half_window,
            own_stop_grace_until_step: 0,
            attitude: RpsAttitude::new(&settings.platform),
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
        }
    }

    /// Encode the current status datagram into `out`.
    pub fn encode_status(&self, out: &mut [u8; STATUS_LEN]) {
        wire::encode_status(&self.status(), out);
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
        if self.state == State::Active
            && self.steps - self.last_accepted_step >= self.comm_timeout_steps
        {
            self.counters.comm_timeouts += 1;
            self.fault_bits |= fault_bits::COMM_TIMEOUT;
            self.start_parking(ParkCause::CommTimeout);
        }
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
                let tolerance_m = params.parked_tolerance_m;
                let at_middle = self
                    .actuators
                    .iter()
                    .take(n)
                    .all(|a| (a.stroke_m - self.middle_m).abs() <= tolerance_m);
                if self.state == State::Parking && at_middle {
                    let parked_s = self.sim_time_s();
                    if let Some(record) = self.last_parking.as_mut() {
                        record.parked_s = Some(parked_s);
                    }
                    self.set_state(State::Parked);
                }
            }
            State::EStop | State::Off | State::Fault => {
                for actuator in self.actuators.iter_mut() {
                    actuator.velocity_m_s = 0.0;
                }
            }
        }
        // On the clock's own multiples of the period, not relative to the first datagram.
        self.any_datagram && self.steps.checked_rem(self.status_period_steps) == Some(0)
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
                    self.fault_bits &= !fault_bits::COMM_TIMEOUT;
                }
            }
            Disposition::Dropped | Disposition::Malformed(_) => self.counters.dropped += 1,
        }
        disposition
    }

    /// Sequence check: counts gaps (admitted), repeats and steps back (not admitted,
    /// unless the link was silent for the comm timeout: then it is a restart).
    fn sequence_admits(&mut self, setpoint: &Setpoint) -> bool {
        let Some(sequence) = setpoint.sequence else {
            return true;
        };
        let Some((last, last_step)) = self.last_sequence else {
            self.last_sequence = Some((sequence, self.steps));
            return true;
        };
        let delta = sequence.wrapping_sub(last);
        let link_was_silent = self.steps - last_step >= self.comm_timeout_steps;
        let error = match delta {
            1 => None,
            0 => Some(SequenceError::Repeat),
            d if d > u32::MAX / 2 => Some(SequenceError::Backwards),
            _ => Some(SequenceError::Gap),
        };
        match error {
            Some(SequenceError::Repeat | SequenceError::Backwards) if link_was_silent => {
                self.counters.restarts += 1;
            }
            Some(kind) => {
                if let Some(count) = self.counters.sequence.get_mut(kind.index()) {
                    *count += 1;
                }
                if kind == SequenceError::Gap {
                    self.counters.missing += u64::from(delta - 1);
                } else {
                    return false;
                }
            }
            None => {}
        }
        self.last_sequence = Some((sequence, self.steps));
        true
    }

    fn judge_and_obey(&mut self, setpoint: &Setpoint) -> Disposition {
        let n = self.settings.actuator_count;
        if setpoint.reserved_nonzero {
            self.violation(setpoint, ViolationKind::Reserved, None, 1.0, None);
        }
        let count_matches = usize::from(setpoint.actuator_count) == n;
        if !count_matches {
            self.violation(
                setpoint,
                ViolationKind::ActuatorCount,
                None,
                f64::from(setpoint.actuator_count),
                Some(n as f64),
            );
        }
        match setpoint.mode {
            Mode::Active => self.obey_active(setpoint, count_matches),
            Mode::Hold => {
                self.history.clear();
                match self.state {
                    State::EStop => {
                        return self.refuse_in_stop(setpoint, Mode::Hold);
                    }
                    State::Parked | State::Off | State::Fault => {}
                    State::Active | State::Parking => {
                        if !(self.state == State::Active && self.holding) {
                            for (target, actuator) in self.target_m.iter_mut().zip(self.actuators) {
                                *target = actuator.stroke_m;
                            }
                        }
                        self.holding = true;
                        self.set_state(State::Active);
                    }
                }
                Disposition::Accepted
            }
            Mode::Park => {
                // Only the reset leaves an e-stop or a fault: a host that parks instead
                // would release it by itself.
                if matches!(self.state, State::EStop | State::Fault) {
                    return self.refuse_in_stop(setpoint, Mode::Park);
                }
                if !matches!(self.state, State::Parked | State::Parking) {
                    self.start_parking(ParkCause::ParkCommand);
                }
                Disposition::Accepted
            }
            Mode::Reset => {
                // Leave e-stop or fault and stay still: parked at the middle, else off
                // (drives held) until a park or an active setpoint from here.
                if matches!(self.state, State::EStop | State::Fault) {
                    self.history.clear();
                    self.holding = false;
                    for actuator in self.actuators.iter_mut() {
                        actuator.velocity_m_s = 0.0;
                    }
                    self.fault_bits &= !fault_bits::DRIVE_FAULT;
                    let tolerance_m = self.settings.params.parked_tolerance_m;
                    let at_middle = self
                        .actuators
                        .iter()
                        .take(n)
                        .all(|a| (a.stroke_m - self.middle_m).abs() <= tolerance_m);
                    self.set_state(if at_middle { State::Parked } else { State::Off });
                }
                Disposition::Accepted
            }
            Mode::EStop => {
                self.history.clear();
                self.holding = false;
                for actuator in self.actuators.iter_mut() {
                    actuator.velocity_m_s = 0.0;
                }
                self.set_state(State::EStop);
                Disposition::Accepted
            }
        }
    }

    fn obey_active(&mut self, setpoint: &Setpoint, count_matches: bool) -> Disposition {
        let n = self.settings.actuator_count;
        let refuse = |sim: &mut Self| {
            sim.fault_bits |= fault_bits::SETPOINT_REFUSED;
            Disposition::Dropped
        };
        if !count_matches {
            return refuse(self);
        }
        // After parking by itself on the comm timeout, a PLC must not be driven again
        // until the host has acknowledged with park: the host's setpoints may come from
        // wherever its path was, far from where the PLC parked to. (The bare format has no
        // park to acknowledge with: there the next setpoint resumes, judged for a jump.)
        if self.fault_bits & fault_bits::COMM_TIMEOUT != 0 && self.settings.format == WireFormat::V1
        {
            self.counters.refused_after_timeout += 1;
            return refuse(self);
        }
        if matches!(self.state, State::EStop | State::Fault) {
            self.refuse_in_stop(setpoint, Mode::Active);
            return refuse(self);
        }
        let half_unit_m = 0.5 * UNIT_M;
        let low_m = self.settings.stroke_min_m - half_unit_m;
        let high_m = self.settings.stroke_max_m + half_unit_m;
        for index in 0..n {
            let stroke_m = setpoint.stroke_m(index);
            if !(low_m..=high_m).contains(&stroke_m) {
                let limit_m = if stroke_m < low_m {
                    self.settings.stroke_min_m
                } else {
                    self.settings.stroke_max_m
                };
                self.violation(
                    setpoint,
                    ViolationKind::StrokeRange,
                    Some(index),
                    stroke_m,
                    Some(limit_m),
                );
                return refuse(self);
            }
        }
        let mut stroke_m = [0.0; SLOTS];
        for (index, value) in stroke_m.iter_mut().enumerate().take(n) {
            *value = setpoint.stroke_m(index);
        }
        let following = self.state == State::Active && !self.holding;
        if following {
            self.push_and_check_kinematics(setpoint, stroke_m);
        } else {
            self.check_mode_jump(setpoint, &stroke_m);
            self.history.clear();
            let tilt_rad = self.tilt_of(&stroke_m);
            self.history.push(Sample {
                t_ns: 0,
                sequence: setpoint.sequence,
                t_origin_ns: setpoint.t_origin_ns,
                stroke_m,
                tilt_rad,
            });
        }
        self.target_m = stroke_m;
        self.holding = false;
        self.fault_bits &= !fault_bits::SETPOINT_REFUSED;
        self.set_state(State::Active);
        Disposition::Accepted
    }

    fn tilt_of(&mut self, stroke_m: &[f64; SLOTS]) -> Option<(f64, f64)> {
        let attitude = self.attitude.as_mut()?;
        attitude.roll_pitch(&[stroke_m[0], stroke_m[1], stroke_m[2]])
    }

    /// Tilt of the newest active setpoint, and the roll and pitch rates over the
    /// acceleration half-window (so the 0.01 mm quantisation does not swamp them), by the
    /// judge's own kinematics.
    fn check_tilt(&mut self, setpoint: &Setpoint) {
        let Some(newest) = self.history.back(0).copied() else {
            return;
        };
        let Some((roll, pitch)) = newest.tilt_rad else {
            return;
        };
        let params = &self.settings.params;
        let relative = 1.0 + params.limit_tolerance_ratio;
        let tilt_limit_rad = params.max_tilt_deg.to_radians() * relative + TILT_QUANTUM_RAD;
        let rate_limit_deg_s = params.max_tilt_rate_deg_s;
        let tilt = roll.abs().max(pitch.abs());
        if tilt > tilt_limit_rad {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Tilt,
                None,
                tilt,
                Some(tilt_limit_rad),
            );
        }
        let half = self.acceleration_half_window;
        let Some(older) = self.history.back(half).copied() else {
            return;
        };
        let (Some((roll0, pitch0)), true) = (older.tilt_rad, newest.t_ns > older.t_ns) else {
            return;
        };
        let window_s = (newest.t_ns - older.t_ns) as f64 * 1e-9;
        let rate_limit_rad_s =
            rate_limit_deg_s.to_radians() * relative + 2.0 * TILT_QUANTUM_RAD / window_s;
        let rate = ((roll - roll0) / window_s)
            .abs()
            .max(((pitch - pitch0) / window_s).abs());
        if rate > rate_limit_rad_s {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::TiltRate,
                None,
                rate,
                Some(rate_limit_rad_s),
            );
        }
    }

    /// A datagram other than e-stop or reset while in e-stop or fault: refused. It is a
    /// violation (`e-stop-exit`) unless the PLC entered the state by itself less than one
    /// communication timeout ago: the host learns of the PLC's own e-stop or fault only
    /// from the next status datagrams, and until then goes on with what it sent.
    fn refuse_in_stop(&mut self, setpoint: &Setpoint, mode: Mode) -> Disposition {
        if self.steps < self.own_stop_grace_until_step {
            self.counters.refused_in_own_stop += 1;
        } else {
            self.violation(
                setpoint,
                ViolationKind::EStopExit,
                None,
                f64::from(mode.word()),
                None,
            );
        }
        Disposition::Dropped
    }

    fn check_mode_jump(&mut self, setpoint: &Setpoint, stroke_m: &[f64; SLOTS]) {
        let worst = self
            .actuators
            .iter()
            .zip(stroke_m)
            .take(self.settings.actuator_count)
            .map(|(actuator, target_m)| (target_m - actuator.stroke_m).abs())
            .enumerate()
            .fold((0, 0.0_f64), |best, (index, distance_m)| {
                if distance_m > best.1 {
                    (index, distance_m)
                } else {
                    best
                }
            });
        let tolerance_m = self.settings.params.mode_change_tolerance_m;
        if worst.1 > tolerance_m {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::ModeJump,
                Some(worst.0),
                worst.1,
                Some(tolerance_m),
            );
        }
    }

    /// The time from the previous sample to this setpoint by the configured time base, ns.
    fn interval_ns(&self, previous: &Sample, setpoint: &Setpoint) -> u64 {
        if self.settings.params.time_base == JudgeTimeBase::Origin {
            if let (Some(now_ns), Some(before_ns)) = (setpoint.t_origin_ns, previous.t_origin_ns) {
                if now_ns > before_ns {
                    return now_ns - before_ns;
                }
            }
        }
        let datagrams = match (setpoint.sequence, previous.sequence) {
            (Some(now), Some(before)) => {
                let delta = now.wrapping_sub(before);
                if delta == 0 || delta > u32::MAX / 2 {
                    1
                } else {
                    u64::from(delta)
                }
            }
            _ => 1,
        };
        self.settings.nominal_period_ns.saturating_mul(datagrams)
    }

    fn push_and_check_kinematics(&mut self, setpoint: &Setpoint, stroke_m: [f64; SLOTS]) {
        let Some(previous) = self.history.back(0).copied() else {
            let tilt_rad = self.tilt_of(&stroke_m);
            self.history.push(Sample {
                t_ns: 0,
                sequence: setpoint.sequence,
                t_origin_ns: setpoint.t_origin_ns,
                stroke_m,
                tilt_rad,
            });
            return;
        };
        if let (Some(now_ns), Some(before_ns)) = (setpoint.t_origin_ns, previous.t_origin_ns) {
            if now_ns < before_ns {
                let interval_s = -((before_ns - now_ns) as f64 * 1e-9);
                self.violation(
                    setpoint,
                    ViolationKind::OriginTime,
                    None,
                    interval_s,
                    Some(0.0),
                );
            }
        }
        let interval_ns = self.interval_ns(&previous, setpoint);
        let tilt_rad = self.tilt_of(&stroke_m);
        self.history.push(Sample {
            t_ns: previous.t_ns.saturating_add(interval_ns),
            sequence: setpoint.sequence,
            t_origin_ns: setpoint.t_origin_ns,
            stroke_m,
            tilt_rad,
        });
        let n = self.settings.actuator_count;
        let relative = 1.0 + self.settings.params.limit_tolerance_ratio;
        let max_speed_m_s = self.settings.params.max_speed_m_s;
        let max_acceleration_m_s2 = self.settings.params.max_acceleration_m_s2;

        // Speed: two roundings of at most half a unit each.
        let dt_s = interval_ns as f64 * 1e-9;
        let speed_limit_m_s = max_speed_m_s * relative + UNIT_M / dt_s;
        let speeds = stroke_m
            .iter()
            .zip(previous.stroke_m)
            .map(|(now_m, before_m)| (now_m - before_m) / dt_s);
        if let Some((index, speed_m_s)) = worst_above(speeds.take(n), speed_limit_m_s) {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Speed,
                Some(index),
                speed_m_s,
                Some(speed_limit_m_s),
            );
        }

        self.check_tilt(setpoint);

        // Acceleration: the second difference over two half-windows, whose rounding
        // error is at most one unit per half-window speed.
        let half = self.acceleration_half_window;
        let (Some(newest), Some(middle), Some(oldest)) = (
            self.history.back(0).copied(),
            self.history.back(half).copied(),
            self.history.back(2 * half).copied(),
        ) else {
            return;
        };
        let late_s = (newest.t_ns - middle.t_ns) as f64 * 1e-9;
        let early_s = (middle.t_ns - oldest.t_ns) as f64 * 1e-9;
        let centre_s = 0.5 * (late_s + early_s);
        let acceleration_limit_m_s2 =
            max_acceleration_m_s2 * relative + UNIT_M * (1.0 / late_s + 1.0 / early_s) / centre_s;
        let accelerations = (0..n).map(|index| {
            let x2 = newest.stroke_m.get(index).copied().unwrap_or(0.0);
            let x1 = middle.stroke_m.get(index).copied().unwrap_or(0.0);
            let x0 = oldest.stroke_m.get(index).copied().unwrap_or(0.0);
            ((x2 - x1) / late_s - (x1 - x0) / early_s) / centre_s
        });
        if let Some((index, acceleration_m_s2)) =
            worst_above(accelerations, acceleration_limit_m_s2)
        {
            self.fault_bits |= fault_bits::LIMIT_VIOLATION;
            self.violation(
                setpoint,
                ViolationKind::Acceleration,
                Some(index),
                acceleration_m_s2,
                Some(acceleration_limit_m_s2),
            );
        }
    }

    fn start_parking(&mut self, cause: ParkCause) {
        let n = self.settings.actuator_count;
        let middle_m = self.middle_m;
        let (start_offset_m, start_speed_m_s) = self.actuators.iter().take(n).fold(
            (0.0_f64, 0.0_f64),
            |(offset_m, speed_m_s), actuator| {
                (
                    offset_m.max((actuator.stroke_m - middle_m).abs()),
                    speed_m_s.max(actuator.velocity_m_s.abs()),
                )
            },
        );
        self.last_parking = Some(ParkingRecord {
            cause,
            started_s: self.sim_time_s(),
            last_accepted_before_s: self.last_accepted_step as f64 * STEP_NS as f64 * 1e-9,
            start_offset_m,
            start_speed_m_s,
            parked_s: None,
        });
        self.history.clear();
        self.holding = false;
        self.set_state(State::Parking);
    }

    fn set_state(&mut self, state: State) {
        if state != self.state {
            self.counters.state_changes += 1;
            self.state = state;
        }
    }

    fn violation(
        &mut self,
        setpoint: &Setpoint,
        kind: ViolationKind,
        actuator: Option<usize>,
        value: f64,
        limit: Option<f64>,
    ) {
        if let Some(count) = self.counters.violations.get_mut(kind.index()) {
            *count += 1;
        }
        if self.first_violations.len() < FIRST_VIOLATIONS_KEPT {
            self.first_violations.push(Violation {
                datagram: self.counters.received,
                sequence: setpoint.sequence,
                kind,
                sim_time_s: self.sim_time_s(),
                actuator,
                value,
                limit,
            });
        }
    }

    /// Everything counted so far, for the JSON report.
    pub fn report(&self) -> SimReport {
        let counters = &self.counters;
        let named = |names: &[&'static str], counts: &[u64]| -> BTreeMap<&'static str, u64> {
            names.iter().copied().zip(counts.iter().copied()).collect()
        };
        let malformed_names = Malformed::ALL.map(Malformed::name);
        let sequence_names = SequenceError::ALL.map(SequenceError::name);
        let violation_names = ViolationKind::ALL.map(ViolationKind::name);
        SimReport {
            format: self.settings.format.name(),
            actuator_count: self.settings.actuator_count,
            sim_time_s: self.sim_time_s(),
            datagrams_received: counters.received,
            datagrams_accepted: counters.accepted,
            datagrams_dropped: counters.dropped,
            datagrams_malformed: named(&malformed_names, &counters.malformed),
            sequence_errors: counters.sequence.iter().sum(),
            sequence_errors_by_kind: named(&sequence_names, &counters.sequence),
            missing_datagrams: counters.missing,
            sequence_restarts: counters.restarts,
            violations: counters.violations.iter().sum(),
            violations_by_kind: named(&violation_names, &counters.violations),
            first_violations: self.first_violations.clone(),
            final_state: self.state.name(),
            final_strokes_m: self
                .actuators
                .iter()
                .take(self.settings.actuator_count)
                .map(|a| a.stroke_m)
                .collect(),
            fault_bits: self.fault_bits,
            last_accepted_sequence: self.last_accepted_sequence,
            comm_timeouts: counters.comm_timeouts,
            refused_after_timeout: counters.refused_after_timeout,
            refused_in_own_stop: counters.refused_in_own_stop,
            mode_changes: counters.mode_changes,
            state_changes: counters.state_changes,
            last_parking: self.last_parking,
        }
    }
}

/// The index and value of the element with the largest magnitude above `limit`, if any.
fn worst_above(values: impl Iterator<Item = f64>, limit: f64) -> Option<(usize, f64)> {
    values
        .enumerate()
        .filter(|(_, value)| value.abs() > limit)
        .fold(
            None,
            |worst: Option<(usize, f64)>, (index, value)| match worst {
                Some((_, best)) if best.abs() >= value.abs() => worst,
                _ => Some((index, value)),
            },
        )
}

/// What the simulator counted, as written to the JSON report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimReport {
    /// `"v1"` or `"bare"`.
    pub format: &'static str,
    /// The rig's actuators.
    pub actuator_count: usize,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Every datagram received.
    pub datagrams_received: u64,
    /// Datagrams decoded, judged and obeyed.
    pub datagrams_accepted: u64,
    /// Datagrams decoded but not obeyed (repeat, step back, refused active setpoint).
    pub datagrams_dropped: u64,
    /// Undecodable datagrams by kind (size, magic, version, crc, mode).
    pub datagrams_malformed: BTreeMap<&'static str, u64>,
    /// Sequence errors of every kind.
    pub sequence_errors: u64,
    /// Sequence errors by kind (gap, repeat, backwards).
    pub sequence_errors_by_kind: BTreeMap<&'static str, u64>,
    /// Datagrams missing in the gaps.
    pub missing_datagrams: u64,
    /// Repeats or steps back accepted as a restart after a silent link.
    pub sequence_restarts: u64,
    /// Violations of every kind.
    pub violations: u64,
    /// Violations by kind.
    pub violations_by_kind: BTreeMap<&'static str, u64>,
    /// The first violations in detail.
    pub first_violations: Vec<Violation>,
    /// The state at the end.
    pub final_state: &'static str,
    /// The actual strokes at the end, m.
    pub final_strokes_m: Vec<f64>,
    /// The fault bits at the end.
    pub fault_bits: u32,
    /// The last accepted sequence.
    pub last_accepted_sequence: u32,
    /// Self-parkings after the comm timeout.
    pub comm_timeouts: u64,
    /// Active setpoints refused because the comm timeout was not yet acknowledged by park.
    pub refused_after_timeout: u64,
    /// Datagrams refused while the PLC was in its own e-stop or fault, before the host
    /// could have heard of it (within one communication timeout): not violations.
    pub refused_in_own_stop: u64,
    /// Changes of the mode word between consecutive admitted datagrams.
    pub mode_changes: u64,
    /// Changes of the PLC's state.
    pub state_changes: u64,
    /// The last parking (None: it never parked).
    pub last_parking: Option<ParkingRecord>,
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::test_support::{setpoint_v1, status_fields};

    const MIDDLE_UNITS: i32 = 17_500;

    fn settings() -> SimSettings {
        SimSettings {
            format: WireFormat::V1,
            actuator_count: 3,
            stroke_min_m: 0.0,
            stroke_max_m: 0.35,
            nominal_period_ns: 1_000_000,
            params: PlcSimParams::default(),
            platform: PlatformParams::default(),
        }
    }

    fn sim() -> PlcSim {
        PlcSim::new(settings()).unwrap()
    }

    /// An active setpoint with all three actuators at `units`, at t = sequence ms.
    fn active(sequence: u32, units: i32) -> [u8; 52] {
        setpoint_v1(
            Mode::Active,
            sequence,
            u64::from(sequence) * 1_000_000,
            3,
            [units, units, units, 0, 0, 0],
        )
    }

    fn of_mode(mode: Mode, sequence: u32) -> [u8; 52] {
        let units = [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0];
        setpoint_v1(mode, sequence, u64::from(sequence) * 1_000_000, 3, units)
    }

    /// Send `units(k)` for k = 1..=count, one datagram per step; returns the next sequence.
    fn stream(sim: &mut PlcSim, first: u32, count: u32, units: impl Fn(u32) -> i32) -> u32 {
        for k in 0..count {
            let sequence = first + k;
            assert_eq!(
                sim.on_datagram(&active(sequence, units(k))),
                Disposition::Accepted
            );
            sim.step();
        }
        first + count
    }

    fn resealed(mut bytes: [u8; 52]) -> [u8; 52] {
        let crc = crate::test_support::bitwise_crc32(&bytes[..48]);
        bytes[48..].copy_from_slice(&crc.to_le_bytes());
        bytes
    }

    /// The foreign publisher of the safety review, as the PLC sees it: strokes 2 and 3
    /// move apart at 0.9 m/s (each within the speed limit) and tilt the platform at ~85 °/s
    /// to beyond 7°: tilt-rate and tilt violations, by the judge's own kinematics. The
    /// same stroke speed on all three (heave) tilts nothing.
    #[test]
    fn strokes_moving_apart_are_tilt_rate_and_tilt_violations() {
        let mut sim = sim();
        let mut first_rate = None;
        for k in 0..300u32 {
            let d = 90 * k as i32; // 0.9 mm per ms = 0.9 m/s
            let units = [
                MIDDLE_UNITS,
                MIDDLE_UNITS + d.min(15_000),
                MIDDLE_UNITS - d.min(15_000),
                0,
                0,
                0,
            ];
            let sequence = k + 1;
            let datagram = setpoint_v1(
                Mode::Active,
                sequence,
                u64::from(sequence) * 1_000_000,
                3,
                units,
            );
            sim.on_datagram(&datagram);
            sim.step();
            if first_rate.is_none() && sim.violations(ViolationKind::TiltRate) > 0 {
                first_rate = Some(k);
            }
        }
        assert!(
            first_rate.is_some_and(|k| k <= 2 * sim.acceleration_half_window as u32 + 1),
            "{first_rate:?}"
        );
        assert!(sim.violations(ViolationKind::Tilt) > 0);
        // Heave at the same stroke speed: no tilt at all.
        let mut heave = PlcSim::new(settings()).unwrap();
        stream(&mut heave, 1, 150, |k| MIDDLE_UNITS + 90 * k as i32);
        assert_eq!(heave.violations(ViolationKind::TiltRate), 0);
        assert_eq!(heave.violations(ViolationKind::Tilt), 0);
    }

    /// The judge's kinematics and the host's (efds_ik, independent code) agree on the
    /// roll and pitch of random strokes of the default rig.
    #[test]
    fn the_judges_attitude_agrees_with_the_hosts_forward_kinematics() {
        use rand::{Rng, SeedableRng};
        let platform = PlatformParams::default();
        let mut judge = RpsAttitude::new(&platform).unwrap();
        let mut host = efds_ik::Ik::new(&platform).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            let strokes: [f64; 3] = [
                rng.gen_range(0.08..0.27),
                rng.gen_range(0.08..0.27),
                rng.gen_range(0.08..0.27),
            ];
            let (roll, pitch) = judge.roll_pitch(&strokes).unwrap();
            let pose = host.forward(&strokes).unwrap().pose;
            assert!(
                (roll - pose.roll_rad).abs() < 1e-7,
                "{strokes:?}: roll {roll} vs {}",
                pose.roll_rad
            );
            assert!(
                (pitch - pose.pitch_rad).abs() < 1e-7,
                "{strokes:?}: pitch {pitch} vs {}",
                pose.pitch_rad
            );
        }
    }

    #[test]
    fn starts_parked_at_the_middle_and_is_silent_until_a_datagram_arrives() {
        let mut sim = sim();
        assert_eq!(sim.state(), State::Parked);
        assert_eq!(sim.stroke_m(0), 0.175);
        for _ in 0..30 {
            assert!(!sim.step());
        }
        // Status every 10 steps from then on (steps 40, 50, 60).
        sim.on_datagram(&active(1, MIDDLE_UNITS));
        let due_steps: Vec<u32> = (31..=65).filter(|_| sim.step()).collect();
        assert_eq!(due_steps, vec![40, 50, 60]);
    }

    #[test]
    fn each_malformed_kind_is_counted_and_dropped() {
        let mut sim = sim();
        let good = active(1, MIDDLE_UNITS);
        let mut magic = good;
        magic[0] = b'X';
        let mut version = good;
        version[4] = 2;
        let mut crc = good;
        crc[49] ^= 0x01;
        let mut mode = good;
        mode[6] = 9;
        let cases: [(&[u8], Malformed); 6] = [
            (&good[..40], Malformed::Size),
            (&[], Malformed::Size),
            (&resealed(magic), Malformed::Magic),
            (&resealed(version), Malformed::Version),
            (&crc, Malformed::Crc),
            (&resealed(mode), Malformed::Mode),
        ];
        for (datagram, kind) in cases {
            assert_eq!(sim.on_datagram(datagram), Disposition::Malformed(kind));
        }
        assert_eq!(sim.malformed(Malformed::Size), 2);
        for kind in [
            Malformed::Magic,
            Malformed::Version,
            Malformed::Crc,
            Malformed::Mode,
        ] {
            assert_eq!(sim.malformed(kind), 1, "{}", kind.name());
        }
        let report = sim.report();
        assert_eq!(report.datagrams_received, 6);
        assert_eq!(report.datagrams_accepted, 0);
        assert_eq!(report.violations, 0);
        assert_eq!(sim.state(), State::Parked);
    }

    #[test]
    fn half_a_millimetre_in_one_millisecond_is_within_the_speed_limit() {
        // 0.5 mm / 1 ms = 0.5 m/s < 1 m/s.
        let mut sim = sim();
        stream(&mut sim, 1, 2, |k| MIDDLE_UNITS + 50 * k as i32);
        assert_eq!(sim.violations(ViolationKind::Speed), 0);
        assert_eq!(sim.report().violations, 0);
    }

    #[test]
    fn two_millimetres_in_one_millisecond_is_a_speed_violation() {
        // 2 mm / 1 ms = 2 m/s > 1 m/s × 1.01 + 0.01 mm / 1 ms = 1.02 m/s.
        let mut sim = sim();
        stream(&mut sim, 1, 2, |k| MIDDLE_UNITS + 200 * k as i32);
        assert_eq!(sim.violations(ViolationKind::Speed), 1);
        let violation = sim.first_violations()[0];
        assert_eq!(violation.kind, ViolationKind::Speed);
        assert_eq!(violation.sequence, Some(2));
        assert_eq!(violation.datagram, 2);
        assert!((violation.value - 2.0).abs() < 1e-9, "{}", violation.value);
        assert!((violation.limit.unwrap() - 1.02).abs() < 1e-9);
        assert_ne!(sim.status().fault_bits & fault_bits::LIMIT_VIOLATION, 0);
    }

    #[test]
    fn nominal_time_base_divides_by_the_tick_period() {
        // Origin times 10 ms apart would make 2 mm only 0.2 m/s; the nominal 1 ms
        // period makes it 2 m/s.
        let mut settings = settings();
        settings.params.time_base = JudgeTimeBase::Nominal;
        let mut sim = PlcSim::new(settings).unwrap();
        let spaced = |sequence: u32, units: i32| {
            let strokes = [units, units, units, 0, 0, 0];
            setpoint_v1(
                Mode::Active,
                sequence,
                u64::from(sequence) * 10_000_000,
                3,
                strokes,
            )
        };
        sim.on_datagram(&spaced(1, MIDDLE_UNITS));
        sim.on_datagram(&spaced(2, MIDDLE_UNITS + 200));
        assert_eq!(sim.violations(ViolationKind::Speed), 1);
        let mut origin = self::sim();
        origin.on_datagram(&spaced(1, MIDDLE_UNITS));
        origin.on_datagram(&spaced(2, MIDDLE_UNITS + 200));
        assert_eq!(origin.violations(ViolationKind::Speed), 0);
    }

    #[test]
    fn acceleration_above_the_bound_is_detected_and_below_it_is_not() {
        // x = ½·a·t² at 1 ms: the windowed second difference of a parabola is exactly a,
        // up to 0.8 m/s² of 0.01 mm rounding (5-datagram half-windows). Speed stays
        // below 1 m/s for the 30 datagrams (30 m/s² × 30 ms = 0.9 m/s).
        let parabola = |a_m_s2: f64| {
            move |k: u32| {
                let t_s = f64::from(k) * 1e-3;
                MIDDLE_UNITS + (0.5 * a_m_s2 * t_s * t_s * 1e5).round() as i32
            }
        };
        let mut gentle = sim();
        stream(&mut gentle, 1, 30, parabola(10.0));
        assert_eq!(
            gentle.report().violations,
            0,
            "{:?}",
            gentle.first_violations()
        );

        let mut hard = sim();
        stream(&mut hard, 1, 30, parabola(30.0));
        // Datagrams 11..=30 complete a window: 20 violations, no speed violation.
        assert_eq!(hard.violations(ViolationKind::Acceleration), 20);
        assert_eq!(hard.violations(ViolationKind::Speed), 0);
        let first = hard.first_violations()[0];
        assert_eq!(first.sequence, Some(11));
        assert!((first.value - 30.0).abs() <= 0.8, "{}", first.value);
        assert!((first.limit.unwrap() - (19.6 * 1.01 + 0.8)).abs() < 1e-9);
    }

    #[test]
    fn origin_time_must_not_go_back_between_active_datagrams() {
        let mut sim = sim();
        let at = |sequence: u32, t_ns: u64| {
            let strokes = [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0];
            setpoint_v1(Mode::Active, sequence, t_ns, 3, strokes)
        };
        sim.on_datagram(&at(1, 5_000_000));
        sim.on_datagram(&at(2, 5_000_000));
        sim.on_datagram(&at(3, 4_000_000));
        assert_eq!(sim.violations(ViolationKind::OriginTime), 1);
        assert!((sim.first_violations()[0].value + 0.001).abs() < 1e-12);
        // Park datagrams may repeat the last tick's time: no violation.
        sim.on_datagram(&setpoint_v1(Mode::Park, 4, 4_000_000, 3, [MIDDLE_UNITS; 6]));
        assert_eq!(sim.violations(ViolationKind::OriginTime), 1);
    }

    #[test]
    fn switching_to_active_away_from_the_actual_stroke_is_a_jump() {
        let mut sim = sim();
        // 5 mm from the parked middle, beyond the 1 mm tolerance.
        sim.on_datagram(&active(1, MIDDLE_UNITS + 500));
        assert_eq!(sim.violations(ViolationKind::ModeJump), 1);
        let violation = sim.first_violations()[0];
        assert!((violation.value - 0.005).abs() < 1e-12);
        assert_eq!(sim.state(), State::Active);

        // Hold, then active from where it holds: no jump.
        let mut sim = self::sim();
        stream(&mut sim, 1, 10, |_| MIDDLE_UNITS);
        sim.on_datagram(&of_mode(Mode::Hold, 11));
        sim.step();
        let here = crate::wire::m_to_units(sim.stroke_m(0));
        sim.on_datagram(&active(12, here));
        assert_eq!(sim.violations(ViolationKind::ModeJump), 0);
        assert_eq!(sim.report().mode_changes, 2);
    }

    #[test]
    fn park_drives_to_the_middle_at_the_parking_speed_and_reports_parked() {
        let mut sim = sim();
        // Out to 0.2 m on a half cosine over 300 ms (peak 0.13 m/s, 1.4 m/s²), then
        // 200 ms there to settle.
        let next = stream(&mut sim, 1, 301, |k| {
            let phase = std::f64::consts::PI * f64::from(k) / 300.0;
            MIDDLE_UNITS + (2_500.0 * 0.5 * (1.0 - phase.cos())).round() as i32
        });
        let next = stream(&mut sim, next, 200, |_| 20_000);
        assert!((sim.stroke_m(1) - 0.2).abs() < 1e-6);
        assert_eq!(sim.report().violations, 0, "{:?}", sim.first_violations());
        sim.on_datagram(&of_mode(Mode::Park, next));
        assert_eq!(sim.state(), State::Parking);
        // 24.9 mm to go at no more than 0.05 m/s: at least 498 steps.
        let mut steps = 0;
        while sim.state() == State::Parking && steps < 2_000 {
            sim.step();
            steps += 1;
        }
        assert_eq!(sim.state(), State::Parked);
        assert!((498..=700).contains(&steps), "{steps} steps");
        for index in 0..3 {
            assert!((sim.stroke_m(index) - 0.175).abs() <= 0.000_1);
        }
        // No comm timeout while parked, however long it is silent.
        for _ in 0..1_000 {
            sim.step();
        }
        assert_eq!(sim.state(), State::Parked);
        assert_eq!(sim.comm_timeouts(), 0);
        let mut bytes = [0_u8; STATUS_LEN];
        sim.encode_status(&mut bytes);
        let fields = status_fields(&bytes);
        assert_eq!(fields.state, 2);
        assert_eq!(fields.last_accepted_sequence, next);
        assert!(fields.crc_ok);
        for units in &fields.stroke_units[..3] {
            assert!((units - MIDDLE_UNITS).abs() <= 10, "{units}");
        }
    }

    #[test]
    fn the_last_parking_is_recorded_with_its_cause_and_timing() {
        let mut sim = sim();
        // A 0.05 m/s ramp to 10 mm above the middle, then held there until settled.
        let next = stream(&mut sim, 1, 200, |k| MIDDLE_UNITS + 5 * k as i32);
        stream(&mut sim, next, 200, |_| MIDDLE_UNITS + 1_000);
        assert!((sim.stroke_m(0) - 0.185).abs() < 1e-6);
        while sim.state() != State::Parked {
            sim.step();
            assert!(sim.sim_time_s() < 5.0, "never parked");
        }
        let record = sim.last_parking().unwrap();
        assert_eq!(record.cause, ParkCause::CommTimeout);
        // Parks exactly the comm timeout (100 ms) after the last accepted datagram.
        let reaction_s = record.started_s - record.last_accepted_before_s;
        assert!((reaction_s - 0.100).abs() < 1e-9, "{reaction_s}");
        assert!((record.start_offset_m - 0.010).abs() < 1e-6);
        // 9 mm at the parking speed (0.18 s) until the lag takes over at v·τ = 1 mm, then
        // the lag from 1 mm to the 0.1 mm tolerance: τ·ln 10 = 46 ms; ≈ 0.226 s.
        let park_s = record.parked_s.unwrap() - record.started_s;
        let expected_s = 0.009 / 0.05 + 0.02 * 10_f64.ln();
        assert!(
            (park_s - expected_s).abs() < 0.005,
            "{park_s} vs {expected_s}"
        );
        assert_eq!(sim.report().last_parking, Some(record));
        // A park command while parked (the host acknowledging) starts no new parking.
        sim.on_datagram(&of_mode(Mode::Park, 500));
        assert_eq!(sim.last_parking(), Some(record));
    }

    #[test]
    fn comm_timeout_parks_by_itself() {
        let mut sim = sim();
        stream(&mut sim, 1, 50, |k| MIDDLE_UNITS + 20 * k as i32);
        assert_eq!(sim.state(), State::Active);
        // The last datagram came at step 49; 100 ms later, at step 149, it parks.
        for _ in 51..149 {
            sim.step();
            assert_eq!(sim.state(), State::Active);
        }
        sim.step();
        assert_eq!(sim.state(), State::Parking);
        assert_eq!(sim.comm_timeouts(), 1);
        assert_ne!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
        for _ in 0..2_000 {
            sim.step();
        }
        assert_eq!(sim.state(), State::Parked);
        assert_eq!(sim.report().final_state, "parked");
        // Latched: an active setpoint is refused (not a violation) and the PLC stays parked...
        sim.on_datagram(&active(51, MIDDLE_UNITS + 900));
        assert_eq!(sim.state(), State::Parked);
        assert_eq!(sim.report().refused_after_timeout, 1);
        assert_ne!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
        // ...until the host acknowledges with park; then active from the middle is fine.
        sim.on_datagram(&of_mode(Mode::Park, 52));
        assert_eq!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
        sim.on_datagram(&active(53, MIDDLE_UNITS));
        assert_eq!(sim.state(), State::Active);
        assert_eq!(sim.violations(ViolationKind::ModeJump), 0);
    }

    #[test]
    fn sequence_gaps_repeats_and_steps_back_are_counted() {
        let mut sim = sim();
        assert_eq!(
            sim.on_datagram(&active(1, MIDDLE_UNITS)),
            Disposition::Accepted
        );
        assert_eq!(
            sim.on_datagram(&active(4, MIDDLE_UNITS)),
            Disposition::Accepted
        );
        assert_eq!(
            sim.on_datagram(&active(4, MIDDLE_UNITS)),
            Disposition::Dropped
        );
        assert_eq!(
            sim.on_datagram(&active(3, MIDDLE_UNITS)),
            Disposition::Dropped
        );
        assert_eq!(
            sim.on_datagram(&active(5, MIDDLE_UNITS)),
            Disposition::Accepted
        );
        assert_eq!(sim.sequence_errors(SequenceError::Gap), 1);
        assert_eq!(sim.sequence_errors(SequenceError::Repeat), 1);
        assert_eq!(sim.sequence_errors(SequenceError::Backwards), 1);
        let report = sim.report();
        assert_eq!(report.sequence_errors, 3);
        assert_eq!(report.missing_datagrams, 2);
        assert_eq!(report.last_accepted_sequence, 5);

        // Wrapping from u32::MAX to 0 is no error.
        let mut wrap = self::sim();
        wrap.on_datagram(&active(u32::MAX, MIDDLE_UNITS));
        wrap.on_datagram(&active(0, MIDDLE_UNITS));
        assert_eq!(wrap.report().sequence_errors, 0);

        // After a silence of the comm timeout, starting over is a restart, not an error
        // (the host acknowledges the latched timeout with park first).
        let mut restart = self::sim();
        restart.on_datagram(&active(500, MIDDLE_UNITS));
        for _ in 0..100 {
            restart.step();
        }
        assert_eq!(
            restart.on_datagram(&of_mode(Mode::Park, 1)),
            Disposition::Accepted
        );
        assert_eq!(
            restart.on_datagram(&active(2, MIDDLE_UNITS)),
            Disposition::Accepted
        );
        assert_eq!(restart.report().sequence_errors, 0);
        assert_eq!(restart.report().sequence_restarts, 1);
    }

    #[test]
    fn wrong_count_and_out_of_range_strokes_are_refused() {
        let mut sim = sim();
        stream(&mut sim, 1, 5, |_| MIDDLE_UNITS);
        let two = setpoint_v1(
            Mode::Active,
            6,
            6_000_000,
            2,
            [MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0, 0],
        );
        assert_eq!(sim.on_datagram(&two), Disposition::Dropped);
        assert_eq!(sim.violations(ViolationKind::ActuatorCount), 1);
        let beyond = setpoint_v1(
            Mode::Active,
            7,
            7_000_000,
            3,
            [MIDDLE_UNITS, 35_001, MIDDLE_UNITS, 0, 0, 0],
        );
        assert_eq!(sim.on_datagram(&beyond), Disposition::Dropped);
        let below = setpoint_v1(
            Mode::Active,
            8,
            8_000_000,
            3,
            [-1, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0],
        );
        assert_eq!(sim.on_datagram(&below), Disposition::Dropped);
        assert_eq!(sim.violations(ViolationKind::StrokeRange), 2);
        let detail = sim.first_violations()[1];
        assert_eq!(
            (detail.actuator, detail.value, detail.limit),
            (Some(1), 0.350_01, Some(0.35))
        );
        assert_ne!(sim.status().fault_bits & fault_bits::SETPOINT_REFUSED, 0);
        // The ends themselves are fine.
        let ends = setpoint_v1(
            Mode::Active,
            9,
            9_000_000,
            3,
            [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0],
        );
        assert_eq!(sim.on_datagram(&ends), Disposition::Accepted);
        for _ in 0..50 {
            sim.step();
        }
        assert!((sim.stroke_m(1) - 0.175).abs() < 1e-9);
        assert_eq!(sim.status().last_accepted_sequence, 9);
        // A park with the wrong count is still obeyed.
        let park_two = setpoint_v1(Mode::Park, 10, 10_000_000, 2, [0; 6]);
        assert_eq!(sim.on_datagram(&park_two), Disposition::Accepted);
        assert_eq!(sim.violations(ViolationKind::ActuatorCount), 2);
    }

    #[test]
    fn e_stop_stops_where_it_is_and_only_the_reset_leaves_it() {
        let mut sim = sim();
        let next = stream(&mut sim, 1, 20, |k| MIDDLE_UNITS + 50 * k as i32);
        assert!(sim.stroke_m(0) > 0.175);
        sim.on_datagram(&of_mode(Mode::EStop, next));
        let frozen_m = sim.stroke_m(0);
        for _ in 0..500 {
            sim.step();
        }
        assert_eq!(sim.state(), State::EStop);
        assert_eq!(sim.stroke_m(0), frozen_m);
        assert_eq!(sim.comm_timeouts(), 0);
        assert_eq!(
            sim.on_datagram(&active(next + 1, MIDDLE_UNITS)),
            Disposition::Dropped
        );
        assert_eq!(
            sim.on_datagram(&of_mode(Mode::Hold, next + 2)),
            Disposition::Dropped
        );
        // Park does not release it either (the host must not clear an e-stop by itself).
        assert_eq!(
            sim.on_datagram(&of_mode(Mode::Park, next + 3)),
            Disposition::Dropped
        );
        assert_eq!(sim.violations(ViolationKind::EStopExit), 3);
        assert_eq!(sim.state(), State::EStop);
        // The operator's reset: still, off (not at the middle); then park drives home.
        assert_eq!(
            sim.on_datagram(&of_mode(Mode::Reset, next + 4)),
            Disposition::Accepted
        );
        assert_eq!(sim.state(), State::Off);
        for _ in 0..100 {
            sim.step();
        }
        assert_eq!(sim.stroke_m(0), frozen_m, "a reset never moves");
        sim.on_datagram(&of_mode(Mode::Park, next + 5));
        assert_eq!(sim.state(), State::Parking);
        assert_eq!(sim.violations(ViolationKind::EStopExit), 3);
    }

    #[test]
    fn bare_datagrams_are_active_setpoints() {
        let mut settings = settings();
        settings.format = WireFormat::Bare;
        let mut sim = PlcSim::new(settings).unwrap();
        let bare = |units: i32| {
            let mut bytes = [0_u8; 12];
            for chunk in bytes.chunks_exact_mut(4) {
                chunk.copy_from_slice(&units.to_le_bytes());
            }
            bytes
        };
        for k in 0..10 {
            assert_eq!(
                sim.on_datagram(&bare(MIDDLE_UNITS + 10 * k)),
                Disposition::Accepted
            );
            sim.step();
        }
        assert_eq!(sim.state(), State::Active);
        assert_eq!(
            sim.on_datagram(&bare(MIDDLE_UNITS)[..8]),
            Disposition::Malformed(Malformed::Size)
        );
        // 2 mm after the nominal 1 ms: 2 m/s.
        sim.on_datagram(&bare(MIDDLE_UNITS + 90 + 200));
        assert_eq!(sim.violations(ViolationKind::Speed), 1);
        let report = sim.report();
        assert_eq!(report.format, "bare");
        assert_eq!(report.sequence_errors, 0);
    }

    #[test]
    fn report_has_the_documented_keys() {
        let mut sim = sim();
        stream(&mut sim, 1, 3, |_| MIDDLE_UNITS);
        let value = serde_json::to_value(sim.report()).unwrap();
        for key in [
            "datagrams_received",
            "datagrams_malformed",
            "sequence_errors",
            "violations",
            "violations_by_kind",
            "first_violations",
            "final_state",
            "final_strokes_m",
            "comm_timeouts",
            "mode_changes",
        ] {
            assert!(value.get(key).is_some(), "{key}");
        }
        for kind in ["size", "magic", "version", "crc"] {
            assert_eq!(value["datagrams_malformed"][kind], 0);
        }
        assert_eq!(value["final_state"], "active");
        assert_eq!(value["final_strokes_m"].as_array().unwrap().len(), 3);
        assert_eq!(value["datagrams_received"], 3);
    }
}
