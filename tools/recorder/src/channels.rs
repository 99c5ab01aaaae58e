//! The recorded channels: one per service of the pipeline, named by the service (below the
//! prefix), carrying its sample type as JSON with a JSON schema made from the sample's
//! doc comments (Foxglove, the mcap CLI and any JSON reader open them).

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, DriverInput, LaneDepartureWarning, OperatorCommand,
    PlatformPose, PlcStatus, ServiceSpec, StageHeartbeat, VehicleMotion, WatchdogStatus,
    WheelFeedback, ACTUATOR_COMMAND, APPROVED_SETPOINT, DRIVER_INPUT, LANE_DEPARTURE_WARNING,
    OPERATOR_COMMAND, OPERATOR_ESTOP, PLATFORM_POSE, PLC_STATUS, STAGE_HEARTBEAT,
    SUPERVISOR_HEARTBEAT, VEHICLE_MOTION, VEHICLE_MOTION_EXTERNAL, WATCHDOG_STATUS, WHEEL_FEEDBACK,
};

/// The sample type a channel carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SampleKind {
    /// [`DriverInput`].
    DriverInput,
    /// [`VehicleMotion`].
    VehicleMotion,
    /// [`PlatformPose`].
    PlatformPose,
    /// [`ActuatorCommand`].
    ActuatorCommand,
    /// [`ApprovedSetpoint`].
    ApprovedSetpoint,
    /// [`WatchdogStatus`].
    WatchdogStatus,
    /// [`PlcStatus`].
    PlcStatus,
    /// [`OperatorCommand`].
    OperatorCommand,
    /// [`StageHeartbeat`].
    StageHeartbeat,
    /// [`LaneDepartureWarning`].
    LaneDepartureWarning,
    /// [`WheelFeedback`].
    WheelFeedback,
}

impl SampleKind {
    /// The schema name: the sample's iceoryx2 type name with its layout version.
    pub fn schema_name(self) -> &'static str {
        match self {
            Self::DriverInput => "efds::DriverInput.v2",
            Self::VehicleMotion => "efds::VehicleMotion.v3",
            Self::PlatformPose => "efds::PlatformPose.v2",
            Self::ActuatorCommand => "efds::ActuatorCommand.v2",
            Self::ApprovedSetpoint => "efds::ApprovedSetpoint.v2",
            Self::WatchdogStatus => "efds::WatchdogStatus.v4",
            Self::PlcStatus => "efds::PlcStatus.v4",
            Self::OperatorCommand => "efds::OperatorCommand.v2",
            Self::StageHeartbeat => "efds::StageHeartbeat.v2",
            Self::LaneDepartureWarning => "efds::LaneDepartureWarning.v1",
            Self::WheelFeedback => "efds::WheelFeedback.v1",
        }
    }

    /// The JSON schema (draft 2020-12, every sub-structure inline so that readers without
    /// `$ref` support see every field) of the sample type.
    pub fn json_schema(self) -> String {
        match self {
            Self::DriverInput => schema_of::<DriverInput>(),
            Self::VehicleMotion => schema_of::<VehicleMotion>(),
            Self::PlatformPose => schema_of::<PlatformPose>(),
            Self::ActuatorCommand => schema_of::<ActuatorCommand>(),
            Self::ApprovedSetpoint => schema_of::<ApprovedSetpoint>(),
            Self::WatchdogStatus => schema_of::<WatchdogStatus>(),
            Self::PlcStatus => schema_of::<PlcStatus>(),
            Self::OperatorCommand => schema_of::<OperatorCommand>(),
            Self::StageHeartbeat => schema_of::<StageHeartbeat>(),
            Self::LaneDepartureWarning => schema_of::<LaneDepartureWarning>(),
            Self::WheelFeedback => schema_of::<WheelFeedback>(),
        }
    }
}

fn schema_of<T: JsonSchema>() -> String {
    let generator = SchemaSettings::draft2020_12()
        .with(|s| s.inline_subschemas = true)
        .into_generator();
    let schema = generator.into_root_schema_for::<T>();
    schema.as_value().to_string()
}

/// One recorded channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordedChannel {
    /// The service it records.
    pub service: ServiceSpec,
    /// The sample type.
    pub kind: SampleKind,
    /// The topic: `/` and the service's name below the prefix (`/vehicle_motion`), the
    /// form Foxglove's message paths take (`/vehicle_motion.roll_rad`).
    pub topic: &'static str,
}

impl RecordedChannel {
    /// The topic (`/vehicle_motion`, ...).
    pub fn topic(&self) -> &'static str {
        self.topic
    }
}

/// A topic without its leading `/` (`vehicle_motion`): the service's name, and the name
/// of its CSV file.
pub fn service_name_of(topic: &str) -> &str {
    topic.trim_start_matches('/')
}

/// Every service of a pipeline with its sample type, in `shared_types::ALL_SERVICES` order.
pub const RECORDED: &[RecordedChannel] = &[
    RecordedChannel {
        service: DRIVER_INPUT,
        kind: SampleKind::DriverInput,
        topic: "/driver_input",
    },
    RecordedChannel {
        service: VEHICLE_MOTION,
        kind: SampleKind::VehicleMotion,
        topic: "/vehicle_motion",
    },
    RecordedChannel {
        service: PLATFORM_POSE,
        kind: SampleKind::PlatformPose,
        topic: "/platform_pose",
    },
    RecordedChannel {
        service: ACTUATOR_COMMAND,
        kind: SampleKind::ActuatorCommand,
        topic: "/actuator_command",
    },
    RecordedChannel {
        service: APPROVED_SETPOINT,
        kind: SampleKind::ApprovedSetpoint,
        topic: "/approved_setpoint",
    },
    RecordedChannel {
        service: WATCHDOG_STATUS,
        kind: SampleKind::WatchdogStatus,
        topic: "/watchdog_status",
    },
    RecordedChannel {
        service: PLC_STATUS,
        kind: SampleKind::PlcStatus,
        topic: "/plc_status",
    },
    RecordedChannel {
        service: OPERATOR_COMMAND,
        kind: SampleKind::OperatorCommand,
        topic: "/operator_command",
    },
    RecordedChannel {
        service: STAGE_HEARTBEAT,
        kind: SampleKind::StageHeartbeat,
        topic: "/stage_heartbeat",
    },
    RecordedChannel {
        service: VEHICLE_MOTION_EXTERNAL,
        kind: SampleKind::VehicleMotion,
        topic: "/vehicle_motion_external",
    },
    RecordedChannel {
        service: SUPERVISOR_HEARTBEAT,
        kind: SampleKind::StageHeartbeat,
        topic: "/supervisor_heartbeat",
    },
    RecordedChannel {
        service: OPERATOR_ESTOP,
        kind: SampleKind::OperatorCommand,
        topic: "/operator_estop",
    },
    RecordedChannel {
        service: LANE_DEPARTURE_WARNING,
        kind: SampleKind::LaneDepartureWarning,
        topic: "/lane_departure_warning",
    },
    RecordedChannel {
        service: WHEEL_FEEDBACK,
        kind: SampleKind::WheelFeedback,
        topic: "/wheel_feedback",
    },
];

/// The recorded channel of a topic, with or without its leading `/`.
pub fn by_topic(topic: &str) -> Option<&'static RecordedChannel> {
    RECORDED
        .iter()
        .find(|c| service_name_of(c.topic) == service_name_of(topic))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    #[test]
    fn every_service_of_a_pipeline_is_recorded_once() {
        let topics: Vec<&str> = RECORDED.iter().map(RecordedChannel::topic).collect();
        let services: Vec<String> = shared_types::ALL_SERVICES
            .iter()
            .map(|s| format!("/{}", s.name))
            .collect();
        assert_eq!(topics, services);
        for channel in RECORDED {
            assert_eq!(service_name_of(channel.topic), channel.service.name);
            assert_eq!(by_topic(channel.service.name), Some(channel));
        }
    }

    #[allow(unsafe_code)]
    fn type_name_of<T: ZeroCopySend>() -> &'static str {
        // SAFETY: only unsafe because implementors must keep it unique.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn schema_names_are_the_iceoryx2_type_names() {
        let pairs = [
            (SampleKind::DriverInput, type_name_of::<DriverInput>()),
            (SampleKind::VehicleMotion, type_name_of::<VehicleMotion>()),
            (SampleKind::PlatformPose, type_name_of::<PlatformPose>()),
            (
                SampleKind::ActuatorCommand,
                type_name_of::<ActuatorCommand>(),
            ),
            (
                SampleKind::ApprovedSetpoint,
                type_name_of::<ApprovedSetpoint>(),
            ),
            (SampleKind::WatchdogStatus, type_name_of::<WatchdogStatus>()),
            (SampleKind::PlcStatus, type_name_of::<PlcStatus>()),
            (
                SampleKind::OperatorCommand,
                type_name_of::<OperatorCommand>(),
            ),
            (SampleKind::StageHeartbeat, type_name_of::<StageHeartbeat>()),
            (
                SampleKind::LaneDepartureWarning,
                type_name_of::<LaneDepartureWarning>(),
            ),
            (SampleKind::WheelFeedback, type_name_of::<WheelFeedback>()),
        ];
        for (kind, name) in pairs {
            assert_eq!(kind.schema_name(), name);
        }
    }

    /// The schema names every field a serialised sample has, inline, with the doc
    /// comment (and so the unit) as its description.
    #[test]
    fn a_schema_describes_every_field_of_the_json_message() {
        let schema: serde_json::Value =
            serde_json::from_str(&SampleKind::VehicleMotion.json_schema()).unwrap();
        let message = serde_json::to_value(VehicleMotion::default()).unwrap();
        let properties = schema["properties"].as_object().unwrap();
        for key in message.as_object().unwrap().keys() {
            assert!(properties.contains_key(key), "{key} missing in the schema");
        }
        let header = &properties["header"];
        assert!(header["properties"]["t_publish_ns"].is_object(), "{header}");
        let force = properties["specific_force_head_m_s2"]["description"]
            .as_str()
            .unwrap();
        assert!(force.contains("m/s²"), "{force}");
        assert!(!schema.to_string().contains("$ref"), "inline subschemas");
        assert_eq!(properties["angular_velocity_rad_s"]["maxItems"], 3);
    }
}
