//! The service names and the one place that says which service carries which sample,
//! with the QoS every process creates or opens it with.
//!
//! A full service name is `<prefix>/<name>`; the prefix comes from the config
//! (`[pipeline] service_prefix`) so that several pipelines, and parallel tests, never
//! collide. Every publish-subscribe service is paired with an event service of the same
//! name that wakes the next stage.

use crate::samples::*;

/// The quality of service of one publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSpec {
    /// The name below the prefix.
    pub name: &'static str,
    /// Maximum number of publishers on a production rig. 1 wherever one process owns the
    /// stream; the approved setpoints: only the watchdog.
    pub max_publishers: usize,
    /// Publishers admitted beyond [`Self::max_publishers`] on a test rig
    /// (`[pipeline] fault_injection_publishers = true`): 1 on the model services, where the
    /// fault-injection tests add a buggy upstream; 0 everywhere else.
    pub fault_injection_publishers: usize,
    /// Maximum number of subscribers.
    pub max_subscribers: usize,
    /// Samples a late-joining subscriber receives.
    pub history_size: usize,
    /// Samples a stage's subscriber buffer holds; with safe overflow the oldest is dropped.
    pub subscriber_buffer_size: usize,
    /// The service's largest subscriber buffer (its `subscriber_max_buffer_size`), taken
    /// by the recorder and the live view, which poll every few milliseconds off the 1 ms
    /// path: [`RECORDER_BUFFER_SIZE`] on every service.
    pub subscriber_max_buffer_size: usize,
    /// Maximum number of listeners of the paired event service.
    pub max_listeners: usize,
    /// Maximum number of notifiers of the paired event service.
    pub max_notifiers: usize,
}

impl ServiceSpec {
    /// The publisher count of this service in a pipeline with or without the
    /// fault-injection publishers (`[pipeline] fault_injection_publishers`).
    pub const fn publishers(&self, fault_injection: bool) -> usize {
        if fault_injection {
            self.max_publishers + self.fault_injection_publishers
        } else {
            self.max_publishers
        }
    }

    /// The full service name under a prefix.
    pub fn full_name(&self, prefix: &str) -> String {
        format!("{}/{}", prefix.trim_end_matches('/'), self.name)
    }
}

/// Ties a sample type to the one service that carries it.
pub trait Carried: Sample {
    /// The service that carries this sample.
    const SERVICE: ServiceSpec;
}

const fn spec(
    name: &'static str,
    max_publishers: usize,
    max_subscribers: usize,
    subscriber_buffer_size: usize,
) -> ServiceSpec {
    ServiceSpec {
        name,
        max_publishers,
        fault_injection_publishers: 0,
        max_subscribers,
        history_size: 1,
        subscriber_buffer_size,
        subscriber_max_buffer_size: RECORDER_BUFFER_SIZE,
        max_listeners: max_subscribers,
        max_notifiers: max_publishers,
    }
}

/// The recorder's subscriber buffer on every service: 256 samples, a quarter of a second
/// of a 1 kHz stream, so that a recorder polling every 10 ms on a normal-priority thread
/// misses nothing unless it stalls for 250 ms. Costs shared memory only (at most
/// 6 subscribers × 256 samples × 328 bytes = 0.5 MB per service), no time on the path.
pub const RECORDER_BUFFER_SIZE: usize = 256;

/// A model service: one publisher, one more on a test rig for a buggy upstream.
const fn model(name: &'static str) -> ServiceSpec {
    let mut spec = spec(name, 1, 6, 4);
    spec.fault_injection_publishers = 1;
    spec.max_notifiers = 2;
    spec
}

// Subscriber counts leave room for monitors and test probes besides the next stage.
// Publisher counts are 1 where one process owns the stream; the model services admit a
// second one only on a test rig (`[pipeline] fault_injection_publishers`). Their event
// services always admit two notifiers: a notifier cannot inject a sample, and one event
// QoS for both kinds of rig keeps every opener's event settings equal.

/// Driver input: input → vehicle, watchdog (buttons), monitors.
pub const DRIVER_INPUT: ServiceSpec = model("driver_input");
/// Vehicle motion: vehicle → mca, input (path-following driver), monitors.
pub const VEHICLE_MOTION: ServiceSpec = model("vehicle_motion");
/// Platform pose: mca → ik, monitors.
pub const PLATFORM_POSE: ServiceSpec = model("platform_pose");
/// Actuator command: ik → watchdog, monitors.
pub const ACTUATOR_COMMAND: ServiceSpec = model("actuator_command");
/// Approved setpoint: watchdog → plc-udp, monitors. Exactly one publisher: safety has one door.
pub const APPROVED_SETPOINT: ServiceSpec = spec("approved_setpoint", 1, 6, 4);
/// Watchdog status: watchdog → supervisor, monitors.
pub const WATCHDOG_STATUS: ServiceSpec = spec("watchdog_status", 1, 6, 4);
/// PLC status: plc-udp → watchdog, supervisor, monitors.
pub const PLC_STATUS: ServiceSpec = spec("plc_status", 1, 6, 4);
/// Operator commands: supervisor (and operator tools) → watchdog.
pub const OPERATOR_COMMAND: ServiceSpec = spec("operator_command", 4, 4, 16);
/// Heartbeats: every stage → supervisor.
pub const STAGE_HEARTBEAT: ServiceSpec = spec("stage_heartbeat", 8, 4, 64);
/// Vehicle motion from an external process (`[vehicle] source = "external"`, e.g.
/// python/examples/vehicle_model.py) → the vehicle stage, which relays the newest sample
/// onto [`VEHICLE_MOTION`] every tick of its clock. It carries [`VehicleMotion`] too, so it
/// is no [`Carried::SERVICE`]: it is opened by this spec. Two publishers: a restarted
/// external process finds a slot while the dead one's is not cleaned up yet.
pub const VEHICLE_MOTION_EXTERNAL: ServiceSpec = spec("vehicle_motion_external", 2, 4, 4);
/// The supervisor's own liveness: supervisor → watchdog, every 20 ms. It carries
/// [`StageHeartbeat`] (with `stage` = [`SUPERVISOR_STAGE_CODE`]) and is opened by this spec.
/// A watchdog started by a supervisor that hears nothing on it for
/// `watchdog.supervisor_timeout_ms` parks the platform (a stopped or hung supervisor).
pub const SUPERVISOR_HEARTBEAT: ServiceSpec = spec("supervisor_heartbeat", 1, 4, 4);
/// Emergency stops of the operator (efds-operator estop) → watchdog, apart from every
/// other operator command: it carries [`OperatorCommand`] (kind e-stop only) and is opened
/// by this spec. A flood of other commands fills `operator_command`'s buffer (the oldest
/// samples are dropped on overflow) but can never push an e-stop out of this one, which
/// the watchdog drains first.
pub const OPERATOR_ESTOP: ServiceSpec = spec("operator_estop", 4, 4, 16);
/// Lane departure warnings: input → monitors (the recording's events), one per warning.
pub const LANE_DEPARTURE_WARNING: ServiceSpec = spec("lane_departure_warning", 1, 6, 16);
/// The force on the driver's wheel: the input process's haptics loop → monitors.
pub const WHEEL_FEEDBACK: ServiceSpec = spec("wheel_feedback", 1, 6, 4);
/// The `stage` code of the supervisor's heartbeats (not a [`crate::StageId`]).
pub const SUPERVISOR_STAGE_CODE: u32 = 100;

impl Carried for DriverInput {
    const SERVICE: ServiceSpec = DRIVER_INPUT;
}
impl Carried for VehicleMotion {
    const SERVICE: ServiceSpec = VEHICLE_MOTION;
}
impl Carried for PlatformPose {
    const SERVICE: ServiceSpec = PLATFORM_POSE;
}
impl Carried for ActuatorCommand {
    const SERVICE: ServiceSpec = ACTUATOR_COMMAND;
}
impl Carried for ApprovedSetpoint {
    const SERVICE: ServiceSpec = APPROVED_SETPOINT;
}
impl Carried for WatchdogStatus {
    const SERVICE: ServiceSpec = WATCHDOG_STATUS;
}
impl Carried for PlcStatus {
    const SERVICE: ServiceSpec = PLC_STATUS;
}
impl Carried for OperatorCommand {
    const SERVICE: ServiceSpec = OPERATOR_COMMAND;
}
impl Carried for StageHeartbeat {
    const SERVICE: ServiceSpec = STAGE_HEARTBEAT;
}
impl Carried for LaneDepartureWarning {
    const SERVICE: ServiceSpec = LANE_DEPARTURE_WARNING;
}
impl Carried for WheelFeedback {
    const SERVICE: ServiceSpec = WHEEL_FEEDBACK;
}

/// Every service of a pipeline, for the supervisor that creates them all.
pub const ALL_SERVICES: &[ServiceSpec] = &[
    DRIVER_INPUT,
    VEHICLE_MOTION,
    PLATFORM_POSE,
    ACTUATOR_COMMAND,
    APPROVED_SETPOINT,
    WATCHDOG_STATUS,
    PLC_STATUS,
    OPERATOR_COMMAND,
    STAGE_HEARTBEAT,
    VEHICLE_MOTION_EXTERNAL,
    SUPERVISOR_HEARTBEAT,
    OPERATOR_ESTOP,
    LANE_DEPARTURE_WARNING,
    WHEEL_FEEDBACK,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_prefixed() {
        let mut names: Vec<_> = ALL_SERVICES.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ALL_SERVICES.len());
        assert_eq!(
            VEHICLE_MOTION.full_name("efds/test1/"),
            "efds/test1/vehicle_motion"
        );
    }

    #[test]
    fn approved_setpoints_admit_exactly_one_publisher() {
        let spec = <ApprovedSetpoint as Carried>::SERVICE;
        assert_eq!(spec.max_publishers, 1);
        assert_eq!(spec.max_notifiers, 1);
        // Not even on a test rig.
        assert_eq!(spec.publishers(true), 1);
    }

    #[test]
    fn model_services_admit_one_publisher_and_a_second_only_on_a_test_rig() {
        for spec in [
            DRIVER_INPUT,
            VEHICLE_MOTION,
            PLATFORM_POSE,
            ACTUATOR_COMMAND,
        ] {
            assert_eq!(spec.publishers(false), 1, "{}", spec.name);
            assert_eq!(spec.publishers(true), 2, "{}", spec.name);
        }
        for spec in ALL_SERVICES {
            assert!(spec.max_notifiers >= spec.publishers(true), "{}", spec.name);
            assert!(
                spec.subscriber_max_buffer_size >= spec.subscriber_buffer_size,
                "{}",
                spec.name
            );
        }
    }
}
