//! `sample-layout`: prints, as one JSON object, the memory layout of every sample of
//! shared-types as the Rust compiler lays it out, the service table, the codes and the
//! constants a foreign participant needs, for python/tests/test_layout.py to compare with
//! the ctypes structures of python/efds_samples.py:
//!
//! ```text
//! {"samples":   {"<iceoryx2 type name>": {"rust_name", "size", "align",
//!                                          "fields": {"<field>": offset},
//!                                          "field_sizes": {"<field>": size}}},
//!  "services":  {"<name>": {"max_publishers", ... every ServiceSpec field}},
//!  "codes":     {"<enum>": {"<name>": code}},  "buttons": {"<name>": bit},
//!  "constants": {"MAX_ACTUATORS", "LIMIT_KIND_SLOTS", "MAX_NODES", "EVENT_ID_MAX_VALUE",
//!                "GRAVITY_M_S2"}}
//! ```
//!
//! Offsets come from `core::mem::offset_of!`; every struct is also destructured without
//! `..`, so a field added in shared-types and not listed here fails to compile.

use serde_json::{json, Map, Value};
use shared_types::*;

/// The iceoryx2 type name of `T` (what a foreign participant must give iceoryx2).
fn iceoryx2_type_name<T: iceoryx2::prelude::ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` is unsafe only because implementors must keep it unique; it is
    // merely read here.
    unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() }
}

/// One layout entry: `layout!(map, Type { field, field, ... })`.
macro_rules! layout {
    ($map:ident, $ty:ident { $($field:ident),* $(,)? }) => {{
        // Exhaustive: a field missing from the list is a compile error.
        let $ty { $($field: _),* } = $ty::default();
        let value = $ty::default();
        let mut fields = Map::new();
        let mut sizes = Map::new();
        $(
            fields.insert(stringify!($field).to_string(), json!(core::mem::offset_of!($ty, $field)));
            sizes.insert(stringify!($field).to_string(), json!(core::mem::size_of_val(&value.$field)));
        )*
        $map.insert(
            iceoryx2_type_name::<$ty>().to_string(),
            json!({
                "rust_name": stringify!($ty),
                "size": core::mem::size_of::<$ty>(),
                "align": core::mem::align_of::<$ty>(),
                "fields": fields,
                "field_sizes": sizes,
            }),
        );
    }};
}

fn samples() -> Map<String, Value> {
    let mut map = Map::new();
    layout!(
        map,
        SampleHeader {
            tick,
            t_origin_ns,
            t_publish_ns,
            t_input_publish_ns,
            t_input_receive_ns,
            sequence,
            layout_version,
        }
    );
    layout!(
        map,
        DriverInput {
            header,
            t_input_s,
            steering_wheel_angle_rad,
            throttle_ratio,
            brake_ratio,
            clutch_ratio,
            gear,
            buttons,
            source,
            finished,
        }
    );
    layout!(
        map,
        VehicleMotion {
            header,
            t_s,
            specific_force_head_m_s2,
            angular_velocity_rad_s,
            angular_acceleration_rad_s2,
            roll_rad,
            pitch_rad,
            yaw_rad,
            speed_m_s,
            position_world_m,
            sideslip_rad,
            road_vertical_acceleration_m_s2,
            front_steer_angle_rad,
            steering_wheel_torque_nm,
            standstill,
            reserved,
        }
    );
    layout!(
        map,
        Pose6 {
            surge_m,
            sway_m,
            heave_m,
            roll_rad,
            pitch_rad,
            yaw_rad,
        }
    );
    layout!(
        map,
        PoseRate6 {
            surge_m_s,
            sway_m_s,
            heave_m_s,
            roll_rad_s,
            pitch_rad_s,
            yaw_rad_s,
        }
    );
    layout!(
        map,
        PlatformPose {
            header,
            pose,
            rate,
            tilt_coordination_rad,
            limit_flags,
            reserved,
        }
    );
    layout!(
        map,
        ActuatorCommand {
            header,
            pose,
            rate,
            stroke_m,
            stroke_velocity_m_s,
            condition_number,
            actuator_count,
            reachable,
        }
    );
    layout!(
        map,
        ApprovedSetpoint {
            header,
            stroke_m,
            stroke_velocity_m_s,
            mode,
            watchdog_state,
            actuator_count,
            reserved,
        }
    );
    layout!(
        map,
        WatchdogStatus {
            header,
            limit_hits,
            commands_received,
            ticks_without_command,
            transitions,
            t_last_transition_ns,
            state,
            previous_state,
            reason,
            fault_limit,
            start_refusal,
            operator_commands_dropped,
            park_path_time_ns,
        }
    );
    layout!(
        map,
        PlcStatus {
            header,
            actual_stroke_m,
            datagrams_sent,
            status_received,
            status_malformed,
            status_foreign,
            setpoints_rejected,
            send_deadline_misses,
            send_errors,
            e2e_latency_p50_ns,
            e2e_latency_p99_ns,
            e2e_latency_max_ns,
            e2e_total_p50_ns,
            e2e_total_p99_ns,
            e2e_total_p999_ns,
            e2e_total_max_ns,
            t_last_status_ns,
            plc_state,
            link_state,
            last_accepted_sequence,
            fault_bits,
            status_sequence,
            last_sent_sequence,
            status_out_of_order,
            status_restarts,
            setpoints_superseded,
            rejected_by_kind,
        }
    );
    layout!(
        map,
        OperatorCommand {
            header,
            command,
            reserved,
        }
    );
    layout!(
        map,
        StageHeartbeat {
            header,
            loops,
            deadline_misses,
            loop_time_p99_ns,
            loop_time_max_ns,
            lateness_p99_ns,
            lateness_max_ns,
            stage,
            pid,
            cpu,
            policy,
            priority,
            ready,
        }
    );
    layout!(
        map,
        LaneDepartureWarning {
            header,
            t_vehicle_s,
            lateral_position_m,
            time_to_line_crossing_s,
            speed_m_s,
            duration_s,
            count,
            wheel,
            side,
        }
    );
    layout!(
        map,
        WheelFeedback {
            header,
            model_torque_nm,
            filtered_torque_nm,
            vibration_nm,
            torque_nm,
            fade,
            lateness_ns,
            steps,
            device_errors,
            level,
            warning_active,
            output,
            watchdog_state,
        }
    );
    map
}

fn services() -> Map<String, Value> {
    ALL_SERVICES
        .iter()
        .map(|spec| {
            (
                spec.name.to_string(),
                json!({
                    "max_publishers": spec.max_publishers,
                    "max_subscribers": spec.max_subscribers,
                    "history_size": spec.history_size,
                    "subscriber_buffer_size": spec.subscriber_buffer_size,
                    "subscriber_max_buffer_size": spec.subscriber_max_buffer_size,
                    "max_listeners": spec.max_listeners,
                    "max_notifiers": spec.max_notifiers,
                }),
            )
        })
        .collect()
}

/// `{name: code}` of every variant of a coded enum.
macro_rules! codes {
    ($map:ident, $($ty:ident),* $(,)?) => {{
        $(
            let table: Map<String, Value> = $ty::ALL
                .iter()
                .map(|v| (v.as_str().to_string(), json!(v.code())))
                .collect();
            $map.insert(stringify!($ty).to_string(), Value::Object(table));
        )*
    }};
}

fn codes() -> Map<String, Value> {
    let mut map = Map::new();
    codes!(
        map,
        InputSource,
        WatchdogState,
        SetpointMode,
        PlcState,
        PlcLinkState,
        OperatorCommandKind,
        TransitionReason,
        LimitKind,
        StartRefusal,
        StageId,
        SchedPolicy,
        WheelOutput,
    );
    map
}

fn main() {
    let out = json!({
        "samples": samples(),
        "services": services(),
        "codes": codes(),
        "buttons": {
            "start": buttons::START,
            "park": buttons::PARK,
            "estop": buttons::ESTOP,
            "reset": buttons::RESET,
            "indicator_left": buttons::INDICATOR_LEFT,
            "indicator_right": buttons::INDICATOR_RIGHT,
        },
        "constants": {
            "MAX_ACTUATORS": MAX_ACTUATORS,
            "LIMIT_KIND_SLOTS": LIMIT_KIND_SLOTS,
            "MAX_NODES": efds_runtime::ports::MAX_NODES,
            "EVENT_ID_MAX_VALUE": efds_runtime::ports::EVENT_ID_MAX_VALUE,
            "GRAVITY_M_S2": GRAVITY_M_S2,
        },
    });
    println!("{out}");
}
