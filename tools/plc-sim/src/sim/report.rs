//! The report: what the simulator counted, and the last parking.

use super::*;

/// Why the PLC started to park.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
    /// Everything counted so far, for the JSON report.
    pub fn report(&self) -> SimReport {
        let counters = &self.counters;
        let named = |names: &[&'static str], counts: &[u64]| -> BTreeMap<String, u64> {
            names
                .iter()
                .map(|name| name.to_string())
                .zip(counts.iter().copied())
                .collect()
        };
        let malformed_names = Malformed::ALL.map(Malformed::name);
        let sequence_names = SequenceError::ALL.map(SequenceError::name);
        let violation_names = ViolationKind::ALL.map(ViolationKind::name);
        SimReport {
            format: self.settings.format.name().to_string(),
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
            final_state: self.state.name().to_string(),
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
            status_events: counters.events,
            post4_rig: self.posts.as_ref().map(|p| p.summary()),
        }
    }
}

/// What the simulator counted, as written to the JSON report (flattened into plc-sim's
/// report file) and read back by whoever judges a run (the supervisor): every field is
/// required, so a renamed or missing count is an error, never a zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    /// `"v1"` or `"bare"`.
    pub format: String,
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
    pub datagrams_malformed: BTreeMap<String, u64>,
    /// Sequence errors of every kind.
    pub sequence_errors: u64,
    /// Sequence errors by kind (gap, repeat, backwards).
    pub sequence_errors_by_kind: BTreeMap<String, u64>,
    /// Datagrams missing in the gaps.
    pub missing_datagrams: u64,
    /// Repeats or steps back accepted as a restart after a silent link.
    pub sequence_restarts: u64,
    /// Violations of every kind.
    pub violations: u64,
    /// Violations by kind.
    pub violations_by_kind: BTreeMap<String, u64>,
    /// The first violations in detail.
    pub first_violations: Vec<Violation>,
    /// The state at the end.
    pub final_state: String,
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
    /// What the status and park test events did.
    pub status_events: StatusEventCounts,
    /// post4: what the simulated four-post rig did (null for the other mechanisms).
    pub post4_rig: Option<crate::posts::PostRigSummary>,
}
