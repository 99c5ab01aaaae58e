//! Numeric codes carried in samples: states, modes, reasons, fault kinds, buttons.
//!
//! Samples carry these as plain `u32` so that their layout is fixed and any value read
//! from shared memory is representable; the enums here convert with `from_code`, which
//! returns `None` for a value no version of EFDS ever wrote.

/// Buttons of the driver's input device, as bits of [`crate::DriverInput::buttons`].
pub mod buttons {
    /// The driver asks the platform to start (soft start from parked).
    pub const START: u32 = 1 << 0;
    /// The driver asks the platform to park (smooth return to the middle).
    pub const PARK: u32 = 1 << 1;
    /// Emergency stop: the watchdog drives off at once (mode e-stop to the PLC).
    pub const ESTOP: u32 = 1 << 2;
    /// Operator reset of a latched fault.
    pub const RESET: u32 = 1 << 3;
    /// The left turn indicator is on (a lane change to the left is meant: no lane
    /// departure warning to that side).
    pub const INDICATOR_LEFT: u32 = 1 << 4;
    /// The right turn indicator is on.
    pub const INDICATOR_RIGHT: u32 = 1 << 5;
}

macro_rules! coded_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:expr => $text:expr),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code),+
        }

        impl $name {
            /// Every variant, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The code carried in samples.
            pub const fn code(self) -> u32 {
                self as u32
            }

            /// The variant for a code, `None` for a code no EFDS version writes.
            pub const fn from_code(code: u32) -> Option<Self> {
                match code {
                    $($code => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// A stable lower-case name, used in reports and logs.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

coded_enum! {
    /// Where a [`crate::DriverInput`] comes from.
    InputSource {
        /// A scripted manoeuvre with a path-following driver.
        Scripted = 0 => "scripted",
        /// Playback of a recorded CSV file.
        CsvPlayback = 1 => "csv",
        /// A real steering wheel and pedals.
        Device = 2 => "device",
    }
}

coded_enum! {
    /// The state of the watchdog's state machine.
    WatchdogState {
        /// At the middle, nothing moves; waiting for a start.
        Parked = 0 => "parked",
        /// A smooth ramp from the middle to the live command.
        SoftStart = 1 => "soft-start",
        /// Following the (checked) live command.
        Active = 2 => "active",
        /// A smooth return to the middle.
        Parking = 3 => "parking",
        /// A latched fault: parking or parked, until an operator reset.
        Fault = 4 => "fault",
        /// Emergency stop: the PLC was told to drive off at once, or reported its own.
        EStop = 5 => "e-stop",
        /// Still where the platform is, after a reset away from the middle: nothing moves
        /// until a park command drives it to the middle (a reset never starts motion).
        Stopped = 6 => "stopped",
    }
}

coded_enum! {
    /// The mode word of a setpoint datagram (PLC protocol v1) and of an
    /// [`crate::ApprovedSetpoint`].
    SetpointMode {
        /// Hold the current position.
        Hold = 0 => "hold",
        /// Follow the setpoints.
        Active = 1 => "active",
        /// The PLC drives to the middle by itself.
        Park = 2 => "park",
        /// The PLC drives off at once (emergency stop).
        EStop = 3 => "e-stop",
        /// The operator's reset of an e-stop or fault: the PLC leaves e-stop or fault and
        /// stays still (protocol v1 extension; docs/plc-protocol.md).
        Reset = 4 => "reset",
    }
}

coded_enum! {
    /// The state word of a status datagram (PLC protocol v1), as the PLC reports it.
    PlcState {
        /// Drives off.
        Off = 0 => "off",
        /// Driving to the middle by itself.
        Parking = 1 => "parking",
        /// At the middle, at rest.
        Parked = 2 => "parked",
        /// Following setpoints.
        Active = 3 => "active",
        /// A fault inside the PLC (see fault bits).
        Fault = 4 => "fault",
        /// Emergency stop.
        EStop = 5 => "e-stop",
    }
}

coded_enum! {
    /// The state of the link between plc-udp and the PLC.
    PlcLinkState {
        /// No valid status datagram has arrived yet.
        NoStatusYet = 0 => "no-status-yet",
        /// Status datagrams arrive in time.
        Ok = 1 => "ok",
        /// Status datagrams stopped for longer than the configured timeout.
        Timeout = 2 => "timeout",
    }
}

coded_enum! {
    /// Commands of the operator or the supervisor to the watchdog.
    OperatorCommandKind {
        /// Soft start from parked.
        Start = 0 => "start",
        /// Smooth return to the middle.
        Park = 1 => "park",
        /// Emergency stop.
        EStop = 2 => "e-stop",
        /// Reset a latched fault (only accepted when parked).
        Reset = 3 => "reset",
    }
}

coded_enum! {
    /// Why the watchdog made its last transition.
    TransitionReason {
        /// No transition yet.
        None = 0 => "none",
        /// A start command (operator, supervisor or driver button).
        StartCommand = 1 => "start-command",
        /// The soft-start ramp reached the live command.
        RampDone = 2 => "ramp-done",
        /// A park command (operator, supervisor or driver button).
        ParkCommand = 3 => "park-command",
        /// The parking ramp reached the middle.
        ParkDone = 4 => "park-done",
        /// A limit breach that persisted or was gross.
        LimitFault = 5 => "limit-fault",
        /// The command went stale.
        StaleInput = 6 => "stale-input",
        /// An emergency stop (button or command).
        EStopCommand = 7 => "e-stop-command",
        /// An operator reset cleared the latched fault.
        Reset = 8 => "reset",
        /// The PLC reported a fault or e-stop.
        PlcFault = 9 => "plc-fault",
        /// The driver input went stale (an unplugged wheel, a stopped input process).
        StaleDriverInput = 10 => "stale-driver-input",
        /// The PLC reported its own emergency stop.
        PlcEStop = 11 => "plc-e-stop",
        /// The PLC's status cannot be trusted: its sequence froze, did not advance (a
        /// replayed or spoofed status from its address), restarted (a power cycle), or
        /// its echoed accepted sequence does not track what was sent.
        PlcStatus = 12 => "plc-status",
        /// The PLC's actual strokes stayed away from the approved path beyond
        /// `watchdog.following_error_m` for `watchdog.following_error_ms`.
        FollowingError = 13 => "following-error",
        /// The supervisor that started the watchdog died or fell silent
        /// (`watchdog.supervisor_timeout_ms`): park, and no start until it is back.
        SupervisorLost = 14 => "supervisor-lost",
    }
}

coded_enum! {
    /// The kinds of limit the watchdog checks; each hit is counted by kind in
    /// [`crate::WatchdogStatus::limit_hits`], indexed by the code.
    LimitKind {
        /// Stroke outside [min + margin, max − margin].
        Stroke = 0 => "stroke",
        /// Actuator speed above the limit.
        StrokeVelocity = 1 => "stroke-velocity",
        /// Actuator acceleration above the limit.
        StrokeAcceleration = 2 => "stroke-acceleration",
        /// Platform roll or pitch above the tilt limit.
        Tilt = 3 => "tilt",
        /// Platform roll or pitch rate above the tilt-rate limit.
        TiltRate = 4 => "tilt-rate",
        /// NaN or infinity in a command.
        NotFinite = 5 => "not-finite",
        /// The command is older than the freshness limit.
        Stale = 6 => "stale",
        /// Tick or sequence going backwards or repeating.
        Sequence = 7 => "sequence",
        /// A jump larger than the speed limit allows over the elapsed time.
        Spike = 8 => "spike",
        /// The IK reported the pose unreachable.
        Unreachable = 9 => "unreachable",
        /// The command's actuator count does not match the rig.
        ActuatorCount = 10 => "actuator-count",
        /// The newest driver input is older than `watchdog.driver_input_stale_ms`.
        DriverInputStale = 11 => "driver-input-stale",
        /// The pose a command reports is not the pose its strokes make (forward
        /// kinematics): a buggy IK, a wrong geometry or a foreign publisher.
        PoseMismatch = 12 => "pose-mismatch",
        /// The approved path's own step had to be shortened to keep the tilt or the
        /// tilt rate of its strokes within the limits (counted, not a fault).
        PathAttitude = 13 => "path-attitude",
        /// The command's origin time is in the future (beyond 1 ms): a foreign or broken
        /// clock; a future origin would make a stale command look fresh.
        FutureOrigin = 14 => "future-origin",
    }
}

/// Number of slots in [`crate::WatchdogStatus::limit_hits`]; larger than the number of
/// [`LimitKind`]s so that new kinds do not change the layout.
pub const LIMIT_KIND_SLOTS: usize = 16;

coded_enum! {
    /// Why the watchdog refused (or dropped) the last start request.
    StartRefusal {
        /// No start was refused.
        None = 0 => "none",
        /// The watchdog was not parked (start is accepted only in parked).
        NotParked = 1 => "not-parked",
        /// The PLC did not report parked (or its link is down).
        PlcNotParked = 2 => "plc-not-parked",
        /// The PLC's actual strokes were not at the middle within
        /// `watchdog.start_plc_tolerance_m`.
        PlcNotAtMiddle = 3 => "plc-not-at-middle",
        /// No fresh command arrived within `watchdog.start_request_timeout_ms`.
        Expired = 4 => "expired",
        /// The supervisor that started the watchdog is dead or silent.
        SupervisorLost = 5 => "supervisor-lost",
    }
}

coded_enum! {
    /// The processes of a pipeline, as they identify themselves in heartbeats.
    StageId {
        /// The 20 ms driver input.
        Input = 0 => "input",
        /// The vehicle model and the 1 ms clock.
        Vehicle = 1 => "vehicle",
        /// Motion cueing.
        Mca = 2 => "mca",
        /// Inverse kinematics.
        Ik = 3 => "ik",
        /// The safety watchdog.
        Watchdog = 4 => "watchdog",
        /// The UDP link to the PLC.
        PlcUdp = 5 => "plc-udp",
    }
}

coded_enum! {
    /// The scheduling policy a process actually runs under (after any fallback).
    SchedPolicy {
        /// SCHED_OTHER, the default time-sharing policy.
        Other = 0 => "other",
        /// SCHED_FIFO real-time.
        Fifo = 1 => "fifo",
    }
}

coded_enum! {
    /// Where the haptics loop's force goes ([`crate::WheelFeedback::output`]).
    WheelOutput {
        /// Into the `wheel_feedback` samples only (`[input.haptics] output = "record"`).
        Record = 0 => "record",
        /// To the wheel, which takes it.
        Wheel = 1 => "wheel",
        /// To the wheel, which is gone or refused an update: nothing reaches it until it
        /// is back.
        WheelLost = 2 => "wheel-lost",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_unknown_codes_are_rejected() {
        for kind in LimitKind::ALL {
            assert_eq!(LimitKind::from_code(kind.code()), Some(*kind));
            assert!((kind.code() as usize) < LIMIT_KIND_SLOTS);
        }
        assert_eq!(WatchdogState::from_code(99), None);
        assert_eq!(SetpointMode::from_code(3), Some(SetpointMode::EStop));
        assert_eq!(PlcState::Parked.as_str(), "parked");
    }

    #[test]
    fn wire_codes_match_the_protocol_table() {
        // docs/plc-protocol.md: mode 0 hold, 1 active, 2 park, 3 e-stop;
        // state 0 off, 1 parking, 2 parked, 3 active, 4 fault, 5 e-stop.
        assert_eq!(SetpointMode::Hold.code(), 0);
        assert_eq!(SetpointMode::Active.code(), 1);
        assert_eq!(SetpointMode::Park.code(), 2);
        assert_eq!(SetpointMode::EStop.code(), 3);
        let states = [
            PlcState::Off,
            PlcState::Parking,
            PlcState::Parked,
            PlcState::Active,
            PlcState::Fault,
            PlcState::EStop,
        ];
        for (code, state) in states.iter().enumerate() {
            assert_eq!(state.code() as usize, code);
        }
    }
}
