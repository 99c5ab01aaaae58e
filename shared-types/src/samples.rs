//! The sample layouts. Every sample starts with a [`SampleHeader`].
//!
//! Times are `CLOCK_MONOTONIC` nanoseconds of the machine the pipeline runs on.
//!
//! Every sample is also `serde` (the recorder's JSON messages, read back by `replay
//! --from-mcap`) and carries a JSON schema (`schemars`) whose descriptions are these
//! doc comments: a recording names every field and unit as this file does.

use iceoryx2::prelude::ZeroCopySend;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{LIMIT_KIND_SLOTS, MAX_ACTUATORS};

/// Implemented by every sample: its layout version and the header accessors.
pub trait Sample: Copy + Default + core::fmt::Debug + ZeroCopySend + 'static {
    /// The layout version, also part of the type name given to iceoryx2.
    const LAYOUT_VERSION: u32;
    /// The header of this sample.
    fn header(&self) -> &SampleHeader;
    /// The header of this sample, mutable.
    fn header_mut(&mut self) -> &mut SampleHeader;
}

/// The header every sample starts with.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::SampleHeader.v2")]
pub struct SampleHeader {
    /// The vehicle tick this sample derives from (1 ms ticks since the vehicle started;
    /// the input process uses the last vehicle tick it saw, 0 before the first).
    pub tick: u64,
    /// Monotonic time of the deadline of that vehicle tick, ns.
    pub t_origin_ns: u64,
    /// Monotonic time at which this sample was published, ns.
    pub t_publish_ns: u64,
    /// The `t_publish_ns` of the input sample this one was computed from, ns (0: none).
    /// For the vehicle, whose input is its timer, 0; with `t_input_receive_ns` it gives the
    /// hop latency from the upstream stage to this one without any extra message.
    pub t_input_publish_ns: u64,
    /// Monotonic time at which this stage took that input off its subscriber, ns (0: none).
    /// For the vehicle: when its timer woke for this tick (minus `t_origin_ns`: the timer's
    /// lateness).
    pub t_input_receive_ns: u64,
    /// Per-publisher sequence number, +1 per sample published, starting at 1.
    pub sequence: u32,
    /// The layout version of the sample (equals its `Sample::LAYOUT_VERSION`).
    pub layout_version: u32,
}

impl SampleHeader {
    /// A header for a sample of type `S`.
    pub fn for_sample<S: Sample>(tick: u64, t_origin_ns: u64) -> Self {
        Self {
            tick,
            t_origin_ns,
            t_publish_ns: 0,
            t_input_publish_ns: 0,
            t_input_receive_ns: 0,
            sequence: 0,
            layout_version: S::LAYOUT_VERSION,
        }
    }

    /// The header of a sample of type `O` that a stage made from `input`, which it took at
    /// `received_ns`: the input's tick and origin, the input's publish time and the receive
    /// time (the hop's two ends), and `O`'s own layout version. Sequence and publish time
    /// are the publisher's to stamp. Every relaying stage, latency-bench and replay use
    /// this one function.
    pub fn relayed<O: Sample>(input: &SampleHeader, received_ns: u64) -> Self {
        Self {
            t_input_publish_ns: input.t_publish_ns,
            t_input_receive_ns: received_ns,
            ..Self::for_sample::<O>(input.tick, input.t_origin_ns)
        }
    }
}

macro_rules! impl_sample {
    ($ty:ty, $version:expr, $size:expr) => {
        impl Sample for $ty {
            const LAYOUT_VERSION: u32 = $version;
            fn header(&self) -> &SampleHeader {
                &self.header
            }
            fn header_mut(&mut self) -> &mut SampleHeader {
                &mut self.header
            }
        }
        // Compile-time layout checks: a size change without a version bump fails to build.
        const _: () = assert!(core::mem::size_of::<$ty>() == $size);
        const _: () = assert!(core::mem::align_of::<$ty>() == 8);
    };
}

/// The driver's controls, every 20 ms, from the input process.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::DriverInput.v2")]
pub struct DriverInput {
    /// Common header.
    pub header: SampleHeader,
    /// Time of the driver input since its source started, s (the scenario clock).
    pub t_input_s: f64,
    /// Steering-wheel angle, rad, positive to the left (counter-clockwise), ±2π typical.
    pub steering_wheel_angle_rad: f64,
    /// Throttle pedal, 0 (released) … 1 (floored).
    pub throttle_ratio: f64,
    /// Brake pedal, 0 (released) … 1 (full braking).
    pub brake_ratio: f64,
    /// Clutch pedal, 0 (engaged) … 1 (disengaged); 0 for the automatic drivetrain.
    pub clutch_ratio: f64,
    /// Selected gear: −1 reverse, 0 neutral, 1… forward; 1 for a single-ratio drivetrain.
    pub gear: i32,
    /// Buttons, bits of [`crate::buttons`].
    pub buttons: u32,
    /// Where the input comes from, [`crate::InputSource`] code.
    pub source: u32,
    /// 1 when the scripted manoeuvre or the playback has reached its end, else 0.
    pub finished: u32,
}
impl_sample!(DriverInput, 2, 104);

/// The vehicle's motion at the driver's head, every 1 ms, from the vehicle process.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::VehicleMotion.v3")]
pub struct VehicleMotion {
    /// Common header.
    pub header: SampleHeader,
    /// Simulated time since the vehicle started, s.
    pub t_s: f64,
    /// Specific force at the driver's head, vehicle frame (x fwd, y left, z up), m/s².
    /// Standing still and level: (0, 0, +9.81). Excludes the road-induced vibration.
    pub specific_force_head_m_s2: [f64; 3],
    /// Angular velocity of the body in the vehicle frame (p, q, r), rad/s.
    pub angular_velocity_rad_s: [f64; 3],
    /// Angular acceleration of the body in the vehicle frame, rad/s².
    pub angular_acceleration_rad_s2: [f64; 3],
    /// Body roll angle relative to the road, rad, positive right side down.
    pub roll_rad: f64,
    /// Body pitch angle relative to the road, rad, positive nose down.
    pub pitch_rad: f64,
    /// Heading (yaw) in the world frame, rad, positive to the left.
    pub yaw_rad: f64,
    /// Speed over ground along the vehicle's x axis, m/s.
    pub speed_m_s: f64,
    /// Position of the centre of gravity in the world frame (x, y), m.
    pub position_world_m: [f64; 2],
    /// Sideslip angle at the centre of gravity, rad.
    pub sideslip_rad: f64,
    /// Road-induced vertical acceleration at the driver's head, m/s², kept apart so that
    /// the MCA can treat it as vibration.
    pub road_vertical_acceleration_m_s2: f64,
    /// Front-wheel steer angle, rad, positive to the left.
    pub front_steer_angle_rad: f64,
    /// The torque the steering wheel exerts on the driver's hands (what a force-feedback
    /// motor must produce), N·m, positive counter-clockwise like the steering angle: steering
    /// left at speed it is negative, the wheel pulling back to the centre. From the front
    /// tyres' aligning moments through the steering system (docs/wheel.md), 0 with hands off;
    /// from a game's telemetry 0 (the game drives its own wheel); from an external publisher
    /// whatever it sets.
    pub steering_wheel_torque_nm: f64,
    /// 1 when the vehicle model is standing still (speed below 0.1 m/s), else 0.
    pub standstill: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
impl_sample!(VehicleMotion, 3, 216);

/// A pose of the platform relative to its neutral pose.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::Pose6.v1")]
pub struct Pose6 {
    /// Surge (x), m. Zero on a 3-DOF rig.
    pub surge_m: f64,
    /// Sway (y), m. Zero on a 3-DOF rig.
    pub sway_m: f64,
    /// Heave (z) above neutral, m.
    pub heave_m: f64,
    /// Roll about x, rad, positive right side down.
    pub roll_rad: f64,
    /// Pitch about y, rad, positive nose down.
    pub pitch_rad: f64,
    /// Yaw about z, rad, positive left. Zero on a 3-DOF rig.
    pub yaw_rad: f64,
}

/// The rates of a [`Pose6`].
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::PoseRate6.v1")]
pub struct PoseRate6 {
    /// Surge rate, m/s.
    pub surge_m_s: f64,
    /// Sway rate, m/s.
    pub sway_m_s: f64,
    /// Heave rate, m/s.
    pub heave_m_s: f64,
    /// Roll rate (Euler angle rate), rad/s.
    pub roll_rad_s: f64,
    /// Pitch rate (Euler angle rate), rad/s.
    pub pitch_rad_s: f64,
    /// Yaw rate (Euler angle rate), rad/s.
    pub yaw_rad_s: f64,
}

/// The wanted platform pose, from the MCA, every 1 ms.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::PlatformPose.v2")]
pub struct PlatformPose {
    /// Common header.
    pub header: SampleHeader,
    /// Wanted pose relative to neutral.
    pub pose: Pose6,
    /// Rates of the wanted pose.
    pub rate: PoseRate6,
    /// Tilt-coordination part of roll and pitch (roll, pitch), rad, for monitoring.
    pub tilt_coordination_rad: [f64; 2],
    /// Bits set when the MCA limited its output this tick: bit 0 tilt rate limit,
    /// bit 1 tilt angle cap, bit 2 heave limit, bit 3 asin argument saturated.
    pub limit_flags: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
impl_sample!(PlatformPose, 2, 168);

/// MCA limit flags (bits of [`PlatformPose::limit_flags`]).
pub mod mca_flags {
    /// The tilt-coordination rate limiter was active.
    pub const TILT_RATE_LIMITED: u32 = 1 << 0;
    /// The tilt angle was capped.
    pub const TILT_CAPPED: u32 = 1 << 1;
    /// The heave was limited to the workspace.
    pub const HEAVE_LIMITED: u32 = 1 << 2;
    /// The tilt-coordination `asin` argument was saturated.
    pub const ASIN_SATURATED: u32 = 1 << 3;
}

/// The actuator strokes for the wanted pose, from the IK, every 1 ms.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::ActuatorCommand.v2")]
pub struct ActuatorCommand {
    /// Common header.
    pub header: SampleHeader,
    /// The pose the strokes realise (the MCA's wanted pose plus the parasitic motion the
    /// mechanism forces, e.g. x, y, yaw of a 3-RPS).
    pub pose: Pose6,
    /// Rates of that pose.
    pub rate: PoseRate6,
    /// Stroke of each actuator from its retracted end, m; slots ≥ `actuator_count` are 0.
    pub stroke_m: [f64; MAX_ACTUATORS],
    /// Stroke velocity of each actuator, m/s.
    pub stroke_velocity_m_s: [f64; MAX_ACTUATORS],
    /// Condition number of the Jacobian at this pose (1 = isotropic; large = near singular).
    pub condition_number: f64,
    /// Number of actuators in use (1..=6).
    pub actuator_count: u32,
    /// 1 when the IK found the pose reachable within the stroke limits, else 0.
    pub reachable: u32,
}
impl_sample!(ActuatorCommand, 2, 256);

/// The setpoint the watchdog approved, the only thing plc-udp will ever encode.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::ApprovedSetpoint.v2")]
pub struct ApprovedSetpoint {
    /// Common header (tick and origin of the command it answers; in states without a
    /// live command, the last command's tick and the watchdog's own clock).
    pub header: SampleHeader,
    /// Approved stroke of each actuator from its retracted end, m.
    pub stroke_m: [f64; MAX_ACTUATORS],
    /// Approved stroke velocity of each actuator, m/s.
    pub stroke_velocity_m_s: [f64; MAX_ACTUATORS],
    /// Mode for the PLC, [`crate::SetpointMode`] code.
    pub mode: u32,
    /// Watchdog state when approved, [`crate::WatchdogState`] code.
    pub watchdog_state: u32,
    /// Number of actuators in use (1..=6).
    pub actuator_count: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
impl_sample!(ApprovedSetpoint, 2, 160);

/// The watchdog's state, counters and last transition, every tick it runs.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::WatchdogStatus.v4")]
pub struct WatchdogStatus {
    /// Common header.
    pub header: SampleHeader,
    /// Hits of each limit, indexed by [`crate::LimitKind`] code.
    pub limit_hits: [u64; LIMIT_KIND_SLOTS],
    /// Commands received from the IK.
    pub commands_received: u64,
    /// Ticks the watchdog ran without a fresh command.
    pub ticks_without_command: u64,
    /// Number of state transitions so far.
    pub transitions: u64,
    /// Monotonic time of the last transition, ns.
    pub t_last_transition_ns: u64,
    /// Current state, [`crate::WatchdogState`] code.
    pub state: u32,
    /// State before the last transition, [`crate::WatchdogState`] code.
    pub previous_state: u32,
    /// Reason of the last transition, [`crate::TransitionReason`] code.
    pub reason: u32,
    /// The limit that caused the latched fault, [`crate::LimitKind`] code, or u32::MAX.
    pub fault_limit: u32,
    /// Why the last start request was refused, [`crate::StartRefusal`] code.
    pub start_refusal: u32,
    /// Operator commands and button intents dropped because the queue was full (an
    /// e-stop is never dropped).
    pub operator_commands_dropped: u32,
    /// The approved path's own time since the watchdog last left live motion (soft start
    /// or active) until the path arrived at the middle, ns: the time it needed to park
    /// (still counting while it drives there; 0 before it first left live motion).
    pub park_path_time_ns: u64,
}
impl_sample!(WatchdogStatus, 4, 240);

/// The PLC's status as plc-udp last received it, plus the link's own counters.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::PlcStatus.v4")]
pub struct PlcStatus {
    /// Common header (tick of the last approved setpoint sent).
    pub header: SampleHeader,
    /// Actual strokes the PLC reported, m.
    pub actual_stroke_m: [f64; MAX_ACTUATORS],
    /// Setpoint datagrams sent.
    pub datagrams_sent: u64,
    /// Valid status datagrams received from the configured PLC address.
    pub status_received: u64,
    /// Status datagrams dropped as malformed (size, magic, version, CRC).
    pub status_malformed: u64,
    /// Datagrams dropped because they came from another address or port.
    pub status_foreign: u64,
    /// Approved setpoints plc-udp refused to encode (its own re-check failed).
    pub setpoints_rejected: u64,
    /// Setpoints not sent before the next tick's deadline.
    pub send_deadline_misses: u64,
    /// Datagrams whose `send` failed (EAGAIN, ENETUNREACH, ...): counted, never fatal.
    pub send_errors: u64,
    /// End-to-end latency over the last report interval (vehicle tick deadline to `send`
    /// returned), 50th percentile, ns.
    pub e2e_latency_p50_ns: u64,
    /// Same, 99th percentile, ns.
    pub e2e_latency_p99_ns: u64,
    /// Same, maximum, ns.
    pub e2e_latency_max_ns: u64,
    /// End-to-end latency since plc-udp started, 50th percentile, ns.
    pub e2e_total_p50_ns: u64,
    /// Same, 99th percentile, ns.
    pub e2e_total_p99_ns: u64,
    /// Same, 99.9th percentile, ns.
    pub e2e_total_p999_ns: u64,
    /// Same, maximum, ns.
    pub e2e_total_max_ns: u64,
    /// Monotonic time the last valid status datagram arrived, ns (0: none yet).
    pub t_last_status_ns: u64,
    /// The PLC's state, [`crate::PlcState`] code.
    pub plc_state: u32,
    /// Link state, [`crate::PlcLinkState`] code.
    pub link_state: u32,
    /// Last sequence the PLC accepted.
    pub last_accepted_sequence: u32,
    /// The PLC's fault bits.
    pub fault_bits: u32,
    /// The PLC's status sequence (offset 40 of its status datagram) of the last status
    /// plc-udp accepted; +1 per status datagram, from 1 after the PLC's power-up.
    pub status_sequence: u32,
    /// The wire sequence of the last setpoint datagram plc-udp sent.
    pub last_sent_sequence: u32,
    /// Status datagrams from the PLC's own address whose status sequence did not
    /// advance (a repeat or a step back: frozen, replayed or spoofed), dropped.
    pub status_out_of_order: u64,
    /// Restarts of the status sequence accepted after the status timeout (a PLC that
    /// powered up again).
    pub status_restarts: u64,
    /// Approved setpoints not sent because a newer one was already waiting (plc-udp
    /// sends only the newest after a stall of its own).
    pub setpoints_superseded: u64,
    /// Approved setpoints plc-udp refused, by kind (`efds_plc_udp::guard::Rejection`
    /// order; unused slots 0).
    pub rejected_by_kind: [u32; PLC_REJECTION_SLOTS],
}
impl_sample!(PlcStatus, 4, 328);

/// Slots of [`PlcStatus::rejected_by_kind`].
pub const PLC_REJECTION_SLOTS: usize = 16;

/// A command of the operator or the supervisor to the watchdog.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::OperatorCommand.v2")]
pub struct OperatorCommand {
    /// Common header (tick 0; origin = publish time).
    pub header: SampleHeader,
    /// The command, [`crate::OperatorCommandKind`] code.
    pub command: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
impl_sample!(OperatorCommand, 2, 56);

/// A process's liveness and loop statistics, about every 100 ms.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::StageHeartbeat.v2")]
pub struct StageHeartbeat {
    /// Common header (last tick processed).
    pub header: SampleHeader,
    /// Loop iterations (ticks processed) so far.
    pub loops: u64,
    /// Deadline misses so far (for the vehicle: timer wake-ups later than one period;
    /// for the others: a tick processed after the next tick's deadline).
    pub deadline_misses: u64,
    /// Loop time (work only, wake-up to publish), 99th percentile since start, ns.
    pub loop_time_p99_ns: u64,
    /// Loop time, maximum since start, ns.
    pub loop_time_max_ns: u64,
    /// Timer lateness (wake-up minus deadline), 99th percentile, ns; 0 for event-driven stages.
    pub lateness_p99_ns: u64,
    /// Timer lateness, maximum, ns.
    pub lateness_max_ns: u64,
    /// The stage, [`crate::StageId`] code.
    pub stage: u32,
    /// Process id.
    pub pid: u32,
    /// The CPU the process is pinned to, −1 if not pinned.
    pub cpu: i32,
    /// The policy it runs under, [`crate::SchedPolicy`] code.
    pub policy: u32,
    /// Its real-time priority (0 for SCHED_OTHER).
    pub priority: i32,
    /// 1 once the stage has opened all its ports and entered its loop.
    pub ready: u32,
}
impl_sample!(StageHeartbeat, 2, 120);

/// A lane departure warning, published by the input process once, at the input period it
/// starts in (the recording's event of each warning).
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::LaneDepartureWarning.v1")]
pub struct LaneDepartureWarning {
    /// Common header (the vehicle tick of the motion the crossing was found in).
    pub header: SampleHeader,
    /// Vehicle time of that motion, s.
    pub t_vehicle_s: f64,
    /// The centre of gravity's lateral position relative to its lane's centre, m (positive
    /// left).
    pub lateral_position_m: f64,
    /// The wheel's predicted time to the line at the warning, s (0 once it crossed).
    pub time_to_line_crossing_s: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// How long the wheel vibrates, s.
    pub duration_s: f64,
    /// Warnings of this run so far, this one included.
    pub count: u64,
    /// Which front wheel crossed: 0 left, 1 right.
    pub wheel: u32,
    /// +1 leaving the lane to the left, −1 to the right.
    pub side: i32,
}
impl_sample!(LaneDepartureWarning, 1, 104);

/// The force the haptics loop of the input process put on the driver's wheel, every step
/// of that loop (`[input.haptics] rate_hz`).
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema,
)]
#[type_name("efds::WheelFeedback.v1")]
pub struct WheelFeedback {
    /// Common header (the vehicle tick of the motion the torque came from, 0 before the
    /// first; `t_input_publish_ns` that motion's publish time, `t_input_receive_ns` when
    /// this step woke).
    pub header: SampleHeader,
    /// The vehicle model's steering-wheel torque, N·m, positive counter-clockwise (0
    /// without fresh motion).
    pub model_torque_nm: f64,
    /// That torque after the loop's low-pass (`torque_filter_hz`), N·m.
    pub filtered_torque_nm: f64,
    /// The lane departure warning's vibration, before gain and fade, N·m.
    pub vibration_nm: f64,
    /// The torque sent to the wheel after gain, fade and the hard limit, N·m.
    pub torque_nm: f64,
    /// The fade factor, 0 (no force) … 1.
    pub fade: f64,
    /// This step's timer lateness (wake-up minus deadline), ns.
    pub lateness_ns: u64,
    /// Steps of the loop so far, this one included.
    pub steps: u64,
    /// Updates the device refused so far (each one ends the device's use until it is back).
    pub device_errors: u64,
    /// The constant effect's level sent to the device (−0x7FFF…0x7FFF).
    pub level: i32,
    /// 1 while a lane departure warning vibrates the wheel, else 0.
    pub warning_active: u32,
    /// Where the force goes, [`crate::WheelOutput`] code.
    pub output: u32,
    /// The state of the newest watchdog status this step took, [`crate::WatchdogState`]
    /// code; u32::MAX before the first.
    pub watchdog_state: u32,
}
impl_sample!(WheelFeedback, 1, 128);

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(unsafe_code)]
    fn type_name_of<T: ZeroCopySend>() -> &'static str {
        // SAFETY: `type_name` is only unsafe because implementors must keep it unique.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn type_names_carry_the_layout_version() {
        fn check<S: Sample>(base: &str) {
            let name = type_name_of::<S>();
            assert_eq!(name, format!("efds::{base}.v{}", S::LAYOUT_VERSION));
        }
        check::<DriverInput>("DriverInput");
        check::<VehicleMotion>("VehicleMotion");
        check::<PlatformPose>("PlatformPose");
        check::<ActuatorCommand>("ActuatorCommand");
        check::<ApprovedSetpoint>("ApprovedSetpoint");
        check::<WatchdogStatus>("WatchdogStatus");
        check::<PlcStatus>("PlcStatus");
        check::<OperatorCommand>("OperatorCommand");
        check::<StageHeartbeat>("StageHeartbeat");
        check::<LaneDepartureWarning>("LaneDepartureWarning");
        check::<WheelFeedback>("WheelFeedback");
    }

    /// A relayed header keeps tick and origin, carries the hop's two ends, and takes the
    /// output's own layout version (not the input's).
    #[test]
    fn a_relayed_header_has_the_outputs_layout_version() {
        let mut input = SampleHeader::for_sample::<VehicleMotion>(42, 1_000);
        input.t_publish_ns = 1_200;
        input.sequence = 9;
        let out = SampleHeader::relayed::<PlatformPose>(&input, 1_300);
        assert_eq!((out.tick, out.t_origin_ns), (42, 1_000));
        assert_eq!(
            (out.t_input_publish_ns, out.t_input_receive_ns),
            (1_200, 1_300)
        );
        assert_eq!(out.layout_version, PlatformPose::LAYOUT_VERSION);
        assert_eq!(
            (out.sequence, out.t_publish_ns),
            (0, 0),
            "the publisher stamps these"
        );
    }

    #[test]
    fn header_is_first_and_48_bytes() {
        assert_eq!(core::mem::size_of::<SampleHeader>(), 48);
        let motion = VehicleMotion::default();
        let base = &motion as *const VehicleMotion as usize;
        let header = &motion.header as *const SampleHeader as usize;
        assert_eq!(base, header);
    }

    #[test]
    fn sizes_are_the_sum_of_their_fields() {
        // Independent count of each layout: header 48 bytes, f64/u64 8, u32/i32 4.
        assert_eq!(core::mem::size_of::<DriverInput>(), 48 + 5 * 8 + 4 * 4);
        assert_eq!(
            core::mem::size_of::<VehicleMotion>(),
            48 + 8 + 3 * 3 * 8 + 4 * 8 + 2 * 8 + 4 * 8 + 2 * 4
        );
        assert_eq!(
            core::mem::size_of::<PlatformPose>(),
            48 + 12 * 8 + 2 * 8 + 2 * 4
        );
        assert_eq!(
            core::mem::size_of::<ActuatorCommand>(),
            48 + 12 * 8 + 12 * 8 + 8 + 2 * 4
        );
        assert_eq!(
            core::mem::size_of::<ApprovedSetpoint>(),
            48 + 12 * 8 + 4 * 4
        );
        assert_eq!(
            core::mem::size_of::<WatchdogStatus>(),
            48 + LIMIT_KIND_SLOTS * 8 + 4 * 8 + 6 * 4 + 8
        );
        assert_eq!(
            core::mem::size_of::<PlcStatus>(),
            48 + 6 * 8 + 15 * 8 + 4 * 4 + 2 * 4 + 3 * 8 + PLC_REJECTION_SLOTS * 4
        );
        assert_eq!(core::mem::size_of::<StageHeartbeat>(), 48 + 6 * 8 + 6 * 4);
    }

    #[test]
    fn header_for_sample_sets_the_layout_version() {
        let header = SampleHeader::for_sample::<PlatformPose>(7, 11);
        assert_eq!(header.layout_version, PlatformPose::LAYOUT_VERSION);
        assert_eq!((header.tick, header.t_origin_ns), (7, 11));
    }
}
