"""EFDS's shared-memory samples for Python (docs/python.md).

- ctypes structures of every sample of shared-types/src/samples.rs: same names, same
  fields in the same order, natural (``repr(C)``) alignment, each with the iceoryx2 type
  name the Rust side gives it (``VehicleMotion.type_name()`` is
  ``"efds::VehicleMotion.v3"``). iceoryx2's Python binding takes a payload's type name
  from a ``type_name()`` method of the ctypes class when it has one, and its size and
  alignment from ``ctypes.sizeof``/``ctypes.alignment``; a service opens only when all
  three equal the Rust side's. python/tests/test_layout.py proves every size, alignment
  and offset against the Rust compiler's (``sample-layout``).
- the service table of shared-types/src/services.rs (``ServiceSpec``, ``VEHICLE_MOTION``,
  ``VEHICLE_MOTION_EXTERNAL`` ...) and the numeric codes of shared-types/src/codes.rs;
- ports with the QoS every EFDS process uses (``SampleService``, ``SamplePublisher``,
  ``SampleSubscriber``), so that Python opens a service the pipeline created, or creates
  one the pipeline can open; iceoryx2 (``pip install iceoryx2==0.10.0``) is imported only
  when a port is made;
- the clock: ``monotonic_ns`` (``CLOCK_MONOTONIC``, the clock of every EFDS time stamp)
  and an absolute-deadline ``PeriodicTimer``.

A change of a sample in shared-types must be made here too; the layout test fails until
it is.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple, Type, TypeVar

# --------------------------------------------------------------------------------------
# Constants (shared-types/src/lib.rs, codes.rs; services/runtime/src/ports.rs)

#: The maximum number of actuators any sample can carry (a 6-DOF Stewart platform).
MAX_ACTUATORS = 6
#: Slots of ``WatchdogStatus.limit_hits``.
LIMIT_KIND_SLOTS = 16
#: Slots of ``PlcStatus.rejected_by_kind``.
PLC_REJECTION_SLOTS = 16
#: Standard gravity used everywhere in EFDS, m/s².
GRAVITY_M_S2 = 9.81
#: ``max_nodes`` of every service: every participant must ask for the same number.
MAX_NODES = 32
#: ``event_id_max_value`` of every event service.
EVENT_ID_MAX_VALUE = 1
#: ``[pipeline] service_prefix`` of the default config.
DEFAULT_SERVICE_PREFIX = "efds"

_u64 = ctypes.c_uint64
_u32 = ctypes.c_uint32
_i32 = ctypes.c_int32
_f64 = ctypes.c_double


class _Layout(ctypes.Structure):
    """Base of every layout: the iceoryx2 type name and conversion to plain Python."""

    _type_name_: str = ""

    @classmethod
    def type_name(cls) -> str:
        """The iceoryx2 type name, as ``#[type_name(...)]`` in shared-types."""
        return cls._type_name_

    def to_dict(self) -> Dict[str, Any]:
        """The fields as a dict (arrays as lists, nested layouts as dicts)."""
        return {name: _plain(getattr(self, name)) for name, *_ in self._fields_}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.to_dict()})"


def _plain(value: Any) -> Any:
    if isinstance(value, _Layout):
        return value.to_dict()
    if isinstance(value, ctypes.Array):
        return [_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------------------
# The layouts (shared-types/src/samples.rs)


class SampleHeader(_Layout):
    """The header every sample starts with (48 bytes)."""

    _type_name_ = "efds::SampleHeader.v2"
    _fields_ = [
        ("tick", _u64),
        ("t_origin_ns", _u64),
        ("t_publish_ns", _u64),
        ("t_input_publish_ns", _u64),
        ("t_input_receive_ns", _u64),
        ("sequence", _u32),
        ("layout_version", _u32),
    ]


class _Sample(_Layout):
    """A sample: starts with a ``SampleHeader``, has a layout version and a service."""

    LAYOUT_VERSION: int = 0
    #: The service that carries this sample (``Carried::SERVICE``), set below.
    SERVICE: "ServiceSpec"


class DriverInput(_Sample):
    """The driver's controls, every 20 ms, from the input process."""

    _type_name_ = "efds::DriverInput.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("t_input_s", _f64),
        ("steering_wheel_angle_rad", _f64),
        ("throttle_ratio", _f64),
        ("brake_ratio", _f64),
        ("clutch_ratio", _f64),
        ("gear", _i32),
        ("buttons", _u32),
        ("source", _u32),
        ("finished", _u32),
    ]


class VehicleMotion(_Sample):
    """The vehicle's motion at the driver's head, every 1 ms (ISO 8855: x fwd, y left, z up).

    Standing still and level: ``specific_force_head_m_s2 = (0, 0, +9.81)``. Roll positive
    right side down, pitch positive nose down, yaw positive left.
    """

    _type_name_ = "efds::VehicleMotion.v3"
    LAYOUT_VERSION = 3
    _fields_ = [
        ("header", SampleHeader),
        ("t_s", _f64),
        ("specific_force_head_m_s2", _f64 * 3),
        ("angular_velocity_rad_s", _f64 * 3),
        ("angular_acceleration_rad_s2", _f64 * 3),
        ("roll_rad", _f64),
        ("pitch_rad", _f64),
        ("yaw_rad", _f64),
        ("speed_m_s", _f64),
        ("position_world_m", _f64 * 2),
        ("sideslip_rad", _f64),
        ("road_vertical_acceleration_m_s2", _f64),
        ("front_steer_angle_rad", _f64),
        ("steering_wheel_torque_nm", _f64),
        ("standstill", _u32),
        ("reserved", _u32),
    ]


class Pose6(_Layout):
    """A pose of the platform relative to its neutral pose."""

    _type_name_ = "efds::Pose6.v1"
    _fields_ = [
        ("surge_m", _f64),
        ("sway_m", _f64),
        ("heave_m", _f64),
        ("roll_rad", _f64),
        ("pitch_rad", _f64),
        ("yaw_rad", _f64),
    ]


class PoseRate6(_Layout):
    """The rates of a ``Pose6``."""

    _type_name_ = "efds::PoseRate6.v1"
    _fields_ = [
        ("surge_m_s", _f64),
        ("sway_m_s", _f64),
        ("heave_m_s", _f64),
        ("roll_rad_s", _f64),
        ("pitch_rad_s", _f64),
        ("yaw_rad_s", _f64),
    ]


class PlatformPose(_Sample):
    """The wanted platform pose, from the MCA, every 1 ms."""

    _type_name_ = "efds::PlatformPose.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("pose", Pose6),
        ("rate", PoseRate6),
        ("tilt_coordination_rad", _f64 * 2),
        ("limit_flags", _u32),
        ("reserved", _u32),
    ]


class ActuatorCommand(_Sample):
    """The actuator strokes for the wanted pose, from the IK, every 1 ms."""

    _type_name_ = "efds::ActuatorCommand.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("pose", Pose6),
        ("rate", PoseRate6),
        ("stroke_m", _f64 * MAX_ACTUATORS),
        ("stroke_velocity_m_s", _f64 * MAX_ACTUATORS),
        ("condition_number", _f64),
        ("actuator_count", _u32),
        ("reachable", _u32),
    ]


class ApprovedSetpoint(_Sample):
    """The setpoint the watchdog approved, the only thing plc-udp will ever encode."""

    _type_name_ = "efds::ApprovedSetpoint.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("stroke_m", _f64 * MAX_ACTUATORS),
        ("stroke_velocity_m_s", _f64 * MAX_ACTUATORS),
        ("mode", _u32),
        ("watchdog_state", _u32),
        ("actuator_count", _u32),
        ("reserved", _u32),
    ]


class WatchdogStatus(_Sample):
    """The watchdog's state, counters and last transition, every tick it runs."""

    _type_name_ = "efds::WatchdogStatus.v4"
    LAYOUT_VERSION = 4
    _fields_ = [
        ("header", SampleHeader),
        ("limit_hits", _u64 * LIMIT_KIND_SLOTS),
        ("commands_received", _u64),
        ("ticks_without_command", _u64),
        ("transitions", _u64),
        ("t_last_transition_ns", _u64),
        ("state", _u32),
        ("previous_state", _u32),
        ("reason", _u32),
        ("fault_limit", _u32),
        ("start_refusal", _u32),
        ("operator_commands_dropped", _u32),
        ("park_path_time_ns", _u64),
    ]


class PlcStatus(_Sample):
    """The PLC's status as plc-udp last received it, plus the link's own counters."""

    _type_name_ = "efds::PlcStatus.v4"
    LAYOUT_VERSION = 4
    _fields_ = [
        ("header", SampleHeader),
        ("actual_stroke_m", _f64 * MAX_ACTUATORS),
        ("datagrams_sent", _u64),
        ("status_received", _u64),
        ("status_malformed", _u64),
        ("status_foreign", _u64),
        ("setpoints_rejected", _u64),
        ("send_deadline_misses", _u64),
        ("send_errors", _u64),
        ("e2e_latency_p50_ns", _u64),
        ("e2e_latency_p99_ns", _u64),
        ("e2e_latency_max_ns", _u64),
        ("e2e_total_p50_ns", _u64),
        ("e2e_total_p99_ns", _u64),
        ("e2e_total_p999_ns", _u64),
        ("e2e_total_max_ns", _u64),
        ("t_last_status_ns", _u64),
        ("plc_state", _u32),
        ("link_state", _u32),
        ("last_accepted_sequence", _u32),
        ("fault_bits", _u32),
        ("status_sequence", _u32),
        ("last_sent_sequence", _u32),
        ("status_out_of_order", _u64),
        ("status_restarts", _u64),
        ("setpoints_superseded", _u64),
        ("rejected_by_kind", _u32 * PLC_REJECTION_SLOTS),
    ]


class OperatorCommand(_Sample):
    """A command of the operator or the supervisor to the watchdog."""

    _type_name_ = "efds::OperatorCommand.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("command", _u32),
        ("reserved", _u32),
    ]


class StageHeartbeat(_Sample):
    """A process's liveness and loop statistics, about every 100 ms."""

    _type_name_ = "efds::StageHeartbeat.v2"
    LAYOUT_VERSION = 2
    _fields_ = [
        ("header", SampleHeader),
        ("loops", _u64),
        ("deadline_misses", _u64),
        ("loop_time_p99_ns", _u64),
        ("loop_time_max_ns", _u64),
        ("lateness_p99_ns", _u64),
        ("lateness_max_ns", _u64),
        ("stage", _u32),
        ("pid", _u32),
        ("cpu", _i32),
        ("policy", _u32),
        ("priority", _i32),
        ("ready", _u32),
    ]


class LaneDepartureWarning(_Sample):
    """A lane departure warning, published by the input process once, when it starts."""

    _type_name_ = "efds::LaneDepartureWarning.v1"
    LAYOUT_VERSION = 1
    _fields_ = [
        ("header", SampleHeader),
        ("t_vehicle_s", _f64),
        ("lateral_position_m", _f64),
        ("time_to_line_crossing_s", _f64),
        ("speed_m_s", _f64),
        ("duration_s", _f64),
        ("count", _u64),
        ("wheel", _u32),
        ("side", _i32),
    ]


class WheelFeedback(_Sample):
    """The force the input process's haptics loop put on the driver's wheel, every step."""

    _type_name_ = "efds::WheelFeedback.v1"
    LAYOUT_VERSION = 1
    _fields_ = [
        ("header", SampleHeader),
        ("model_torque_nm", _f64),
        ("filtered_torque_nm", _f64),
        ("vibration_nm", _f64),
        ("torque_nm", _f64),
        ("fade", _f64),
        ("lateness_ns", _u64),
        ("steps", _u64),
        ("device_errors", _u64),
        ("level", _i32),
        ("warning_active", _u32),
        ("output", _u32),
        ("watchdog_state", _u32),
    ]


#: Every layout with an iceoryx2 type name, in the order of samples.rs.
LAYOUTS: Tuple[Type[_Layout], ...] = (
    SampleHeader,
    DriverInput,
    VehicleMotion,
    Pose6,
    PoseRate6,
    PlatformPose,
    ActuatorCommand,
    ApprovedSetpoint,
    WatchdogStatus,
    PlcStatus,
    OperatorCommand,
    StageHeartbeat,
    LaneDepartureWarning,
    WheelFeedback,
)

#: Every sample (a ``SampleHeader`` first, a layout version, a service).
SAMPLES: Tuple[Type[_Sample], ...] = tuple(t for t in LAYOUTS if issubclass(t, _Sample))

# --------------------------------------------------------------------------------------
# The services (shared-types/src/services.rs)


@dataclass(frozen=True)
class ServiceSpec:
    """The quality of service of one publish-subscribe service and its event service."""

    name: str
    max_publishers: int
    max_subscribers: int
    history_size: int
    subscriber_buffer_size: int
    subscriber_max_buffer_size: int
    max_listeners: int
    max_notifiers: int

    def full_name(self, prefix: str) -> str:
        """The full service name under a prefix: ``<prefix>/<name>``."""
        return f"{prefix.rstrip('/')}/{self.name}"


#: The recorder's subscriber buffer on every service (the service's
#: ``subscriber_max_buffer_size``); a stage's subscriber takes ``subscriber_buffer_size``.
RECORDER_BUFFER_SIZE = 256


def _spec(name: str, max_publishers: int, max_subscribers: int, buffer: int) -> ServiceSpec:
    return ServiceSpec(
        name=name,
        max_publishers=max_publishers,
        max_subscribers=max_subscribers,
        history_size=1,
        subscriber_buffer_size=buffer,
        subscriber_max_buffer_size=RECORDER_BUFFER_SIZE,
        max_listeners=max_subscribers,
        max_notifiers=max_publishers,
    )


def _model(name: str) -> ServiceSpec:
    """A model service: one publisher (a second only on a test rig with
    ``[pipeline] fault_injection_publishers``), two notifiers on its event service."""
    return ServiceSpec(
        name=name,
        max_publishers=1,
        max_subscribers=6,
        history_size=1,
        subscriber_buffer_size=4,
        subscriber_max_buffer_size=RECORDER_BUFFER_SIZE,
        max_listeners=6,
        max_notifiers=2,
    )


DRIVER_INPUT = _model("driver_input")
VEHICLE_MOTION = _model("vehicle_motion")
PLATFORM_POSE = _model("platform_pose")
ACTUATOR_COMMAND = _model("actuator_command")
APPROVED_SETPOINT = _spec("approved_setpoint", 1, 6, 4)
WATCHDOG_STATUS = _spec("watchdog_status", 1, 6, 4)
PLC_STATUS = _spec("plc_status", 1, 6, 4)
OPERATOR_COMMAND = _spec("operator_command", 4, 4, 16)
STAGE_HEARTBEAT = _spec("stage_heartbeat", 8, 4, 64)
#: ``VehicleMotion`` from an external process (``[vehicle] source = "external"``); the
#: vehicle stage relays the newest fresh sample onto ``VEHICLE_MOTION`` every tick.
VEHICLE_MOTION_EXTERNAL = _spec("vehicle_motion_external", 2, 4, 4)
#: The supervisor's liveness (``StageHeartbeat`` with ``stage`` = 100) to the watchdog.
SUPERVISOR_HEARTBEAT = _spec("supervisor_heartbeat", 1, 4, 4)
#: Emergency stops of the operator (``OperatorCommand``, kind e-stop) to the watchdog, apart
#: from every other operator command so that no flood can push one out of a buffer.
OPERATOR_ESTOP = _spec("operator_estop", 4, 4, 16)
#: Lane departure warnings (one sample per warning) from the input process.
LANE_DEPARTURE_WARNING = _spec("lane_departure_warning", 1, 6, 16)
#: The force on the driver's wheel, every step of the input process's haptics loop.
WHEEL_FEEDBACK = _spec("wheel_feedback", 1, 6, 4)

#: Every service of a pipeline.
ALL_SERVICES: Tuple[ServiceSpec, ...] = (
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
)

DriverInput.SERVICE = DRIVER_INPUT
VehicleMotion.SERVICE = VEHICLE_MOTION
PlatformPose.SERVICE = PLATFORM_POSE
ActuatorCommand.SERVICE = ACTUATOR_COMMAND
ApprovedSetpoint.SERVICE = APPROVED_SETPOINT
WatchdogStatus.SERVICE = WATCHDOG_STATUS
PlcStatus.SERVICE = PLC_STATUS
OperatorCommand.SERVICE = OPERATOR_COMMAND
StageHeartbeat.SERVICE = STAGE_HEARTBEAT
LaneDepartureWarning.SERVICE = LANE_DEPARTURE_WARNING
WheelFeedback.SERVICE = WHEEL_FEEDBACK

# --------------------------------------------------------------------------------------
# Codes (shared-types/src/codes.rs): name → code, the names of reports and logs.

BUTTONS = {
    "start": 1 << 0,
    "park": 1 << 1,
    "estop": 1 << 2,
    "reset": 1 << 3,
    "indicator_left": 1 << 4,
    "indicator_right": 1 << 5,
}
CODES: Dict[str, Dict[str, int]] = {
    "InputSource": {"scripted": 0, "csv": 1, "device": 2},
    "WatchdogState": {
        "parked": 0,
        "soft-start": 1,
        "active": 2,
        "parking": 3,
        "fault": 4,
        "e-stop": 5,
        "stopped": 6,
    },
    "SetpointMode": {"hold": 0, "active": 1, "park": 2, "e-stop": 3, "reset": 4},
    "PlcState": {
        "off": 0,
        "parking": 1,
        "parked": 2,
        "active": 3,
        "fault": 4,
        "e-stop": 5,
    },
    "PlcLinkState": {"no-status-yet": 0, "ok": 1, "timeout": 2},
    "OperatorCommandKind": {"start": 0, "park": 1, "e-stop": 2, "reset": 3},
    "TransitionReason": {
        "none": 0,
        "start-command": 1,
        "ramp-done": 2,
        "park-command": 3,
        "park-done": 4,
        "limit-fault": 5,
        "stale-input": 6,
        "e-stop-command": 7,
        "reset": 8,
        "plc-fault": 9,
        "stale-driver-input": 10,
        "plc-e-stop": 11,
        "plc-status": 12,
        "following-error": 13,
        "supervisor-lost": 14,
    },
    "LimitKind": {
        "stroke": 0,
        "stroke-velocity": 1,
        "stroke-acceleration": 2,
        "tilt": 3,
        "tilt-rate": 4,
        "not-finite": 5,
        "stale": 6,
        "sequence": 7,
        "spike": 8,
        "unreachable": 9,
        "actuator-count": 10,
        "driver-input-stale": 11,
        "pose-mismatch": 12,
        "path-attitude": 13,
        "future-origin": 14,
    },
    "StartRefusal": {
        "none": 0,
        "not-parked": 1,
        "plc-not-parked": 2,
        "plc-not-at-middle": 3,
        "expired": 4,
        "supervisor-lost": 5,
    },
    "StageId": {
        "input": 0,
        "vehicle": 1,
        "mca": 2,
        "ik": 3,
        "watchdog": 4,
        "plc-udp": 5,
    },
    "SchedPolicy": {"other": 0, "fifo": 1},
    "WheelOutput": {"record": 0, "wheel": 1, "wheel-lost": 2},
}


def code_name(kind: str, code: int) -> str:
    """The name of a code (``code_name("WatchdogState", 2) == "active"``); ``"?"`` if unknown."""
    for name, value in CODES[kind].items():
        if value == code:
            return name
    return "?"


# --------------------------------------------------------------------------------------
# The clock

#: ``CLOCK_MONOTONIC`` in ns: the clock of every EFDS time stamp (Linux ``time.monotonic_ns``).
monotonic_ns = time.monotonic_ns

_CLOCK_MONOTONIC = 1
_TIMER_ABSTIME = 1
_EINTR = 4


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _load_clock_nanosleep() -> Optional[Any]:
    try:
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
        except OSError:
            libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        function = libc.clock_nanosleep
    except (OSError, AttributeError, TypeError):
        return None
    function.argtypes = [
        ctypes.c_int,
        ctypes.c_int,
        ctypes.POINTER(_Timespec),
        ctypes.POINTER(_Timespec),
    ]
    function.restype = ctypes.c_int
    return function


_clock_nanosleep = _load_clock_nanosleep()


def sleep_until_ns(deadline_ns: int) -> None:
    """Sleep until ``monotonic_ns()`` reads ``deadline_ns`` (at once if it has passed).

    ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` as the vehicle stage does, so the
    period does not drift with the loop's own run time; returns early on a signal so that
    the caller sees its stop flag. Without libc, a relative ``time.sleep``.
    """
    if _clock_nanosleep is None:
        remaining_ns = deadline_ns - monotonic_ns()
        if remaining_ns > 0:
            time.sleep(remaining_ns * 1e-9)
        return
    ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
    _clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None)


class PeriodicTimer:
    """Absolute deadlines on a fixed grid (as services/runtime/src/clock.rs).

    ``wait()`` sleeps to the next deadline and returns ``(tick, deadline_ns, woke_ns)``;
    more than ``MAX_CATCH_UP_PERIODS`` behind (a stall), the grid restarts from now
    instead of firing a burst, and the skipped deadlines count as misses.
    """

    MAX_CATCH_UP_PERIODS = 10

    def __init__(self, period_ns: int, start_ns: Optional[int] = None) -> None:
        self.period_ns = max(1, int(period_ns))
        start = monotonic_ns() if start_ns is None else start_ns
        self.next_deadline_ns = start + self.period_ns
        self.tick = 0
        self.deadline_misses = 0

    def wait(self) -> Tuple[int, int, int]:
        """Sleep to the next deadline; ``(tick, deadline_ns, woke_ns)``."""
        sleep_until_ns(self.next_deadline_ns)
        woke_ns = monotonic_ns()
        deadline_ns = self.next_deadline_ns
        skipped = 0
        behind_ns = woke_ns - deadline_ns
        if behind_ns > self.MAX_CATCH_UP_PERIODS * self.period_ns:
            skipped = behind_ns // self.period_ns
            deadline_ns += skipped * self.period_ns
        if woke_ns - deadline_ns > self.period_ns:
            self.deadline_misses += 1
        self.deadline_misses += skipped
        self.tick += 1 + skipped
        self.next_deadline_ns = deadline_ns + self.period_ns
        return self.tick, deadline_ns, woke_ns


# --------------------------------------------------------------------------------------
# Ports (iceoryx2), with the QoS of services/runtime/src/ports.rs

S = TypeVar("S", bound=_Sample)


def import_iceoryx2() -> Any:
    """The iceoryx2 module, or an ImportError that says how to install it."""
    try:
        import iceoryx2  # pylint: disable=import-outside-toplevel
    except ImportError as error:
        raise ImportError(
            "efds_samples: ports need the iceoryx2 Python package: pip install iceoryx2==0.10.0"
        ) from error
    return iceoryx2


def create_node(name: str) -> Any:
    """An iceoryx2 node named ``name``, its signal handling off (the caller owns SIGINT)."""
    iox2 = import_iceoryx2()
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


class SampleService:
    """The publish-subscribe and event services of one sample stream, opened (or created)
    with exactly the QoS the Rust processes use, so that either side may come first."""

    def __init__(
        self,
        node: Any,
        prefix: str,
        sample_type: Type[S],
        spec: Optional[ServiceSpec] = None,
    ) -> None:
        iox2 = import_iceoryx2()
        self.sample_type = sample_type
        self.spec = spec if spec is not None else sample_type.SERVICE
        self.name = self.spec.full_name(prefix)
        service_name = iox2.ServiceName.new(self.name)
        self.pubsub = (
            node.service_builder(service_name)
            .publish_subscribe(sample_type)
            .max_publishers(self.spec.max_publishers)
            .max_subscribers(self.spec.max_subscribers)
            .history_size(self.spec.history_size)
            .subscriber_max_buffer_size(self.spec.subscriber_max_buffer_size)
            .enable_safe_overflow(True)
            .max_nodes(MAX_NODES)
            .open_or_create()
        )
        self.event = (
            node.service_builder(service_name)
            .event()
            .max_notifiers(self.spec.max_notifiers)
            .max_listeners(self.spec.max_listeners)
            .event_id_max_value(EVENT_ID_MAX_VALUE)
            .max_nodes(MAX_NODES)
            .open_or_create()
        )

    def publisher(self, notify: bool = True) -> "SamplePublisher":
        """A publisher that stamps headers and (``notify``) wakes the listeners."""
        return SamplePublisher(self, notify)

    def subscriber(self) -> "SampleSubscriber":
        """A subscriber without a listener (poll it on your own clock)."""
        return SampleSubscriber(self)


class SamplePublisher:
    """Publishes samples of one type: stamps sequence, layout version and publish time
    (``monotonic_ns``), sends, and notifies the paired event service."""

    def __init__(self, service: SampleService, notify: bool = True) -> None:
        self.service = service
        self.sequence = 0
        self._publisher = service.pubsub.publisher_builder().max_loaned_samples(2).create()
        self._notifier = service.event.notifier_builder().create() if notify else None

    def publish(self, sample: _Sample) -> int:
        """Publish one sample (its header's tick and origin set by the caller); returns
        the publish time written into its header."""
        self.sequence = (self.sequence + 1) & 0xFFFF_FFFF
        header = sample.header
        header.sequence = self.sequence
        header.layout_version = type(sample).LAYOUT_VERSION
        t_publish_ns = monotonic_ns()
        header.t_publish_ns = t_publish_ns
        self._publisher.loan_uninit().write_payload(sample).send()
        if self._notifier is not None:
            self._notifier.notify()
        return t_publish_ns

    def close(self) -> None:
        """Release the ports now (else when garbage-collected)."""
        if self._notifier is not None:
            self._notifier.delete()
            self._notifier = None
        self._publisher.delete()


class SampleSubscriber:
    """Receives copies of the samples of one stream, oldest first."""

    def __init__(self, service: SampleService) -> None:
        self.service = service
        self._subscriber = (
            service.pubsub.subscriber_builder()
            .buffer_size(service.spec.subscriber_buffer_size)
            .create()
        )

    def receive(self) -> Optional[_Sample]:
        """The next sample (a copy, the shared memory released at once), or ``None``."""
        sample = self._subscriber.receive()
        if sample is None:
            return None
        try:
            return self.service.sample_type.from_buffer_copy(sample.payload().contents)
        finally:
            sample.delete()

    def receive_latest(self) -> Optional[_Sample]:
        """Drain the buffer; the newest sample, if any."""
        latest = None
        while True:
            sample = self.receive()
            if sample is None:
                return latest
            latest = sample

    def close(self) -> None:
        """Release the port now (else when garbage-collected)."""
        self._subscriber.delete()
