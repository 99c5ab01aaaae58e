//! The violation and sequence-error taxonomy, and what became of a datagram.

use super::*;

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
    /// An active setpoint farther from one of the last ones received than the speed limit
    /// allows over the time between their **arrivals** (the 1 ms steps of their kernel
    /// receive stamps, plus one step and `plc_sim.receive_jitter_ms`): a burst, or a jump
    /// that the origin stamps hide.
    ReceiveSpeed,
}

impl ViolationKind {
    /// Every kind.
    pub const ALL: [ViolationKind; 11] = [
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
        ViolationKind::ReceiveSpeed,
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
            ViolationKind::ReceiveSpeed => "receive-speed",
        }
    }

    pub(crate) fn index(self) -> usize {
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
            ViolationKind::ReceiveSpeed => 10,
        }
    }
}

impl Serialize for ViolationKind {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ViolationKind {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        ViolationKind::ALL
            .into_iter()
            .find(|kind| kind.name() == name)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown violation kind `{name}`")))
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

    pub(crate) fn index(self) -> usize {
        match self {
            SequenceError::Gap => 0,
            SequenceError::Repeat => 1,
            SequenceError::Backwards => 2,
        }
    }
}

/// One violation in detail.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
