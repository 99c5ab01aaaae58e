//! # plc-sim: a simulated PLC, the independent judge of what plc-udp sends
//!
//! It speaks protocol v1 (docs/plc-protocol.md) and the dissertation's bare format with
//! its own decoder, status encoder and CRC (nothing from plc-udp), checks every datagram
//! (format, sequence, actuator count, stroke range, the speed and acceleration the stream
//! implies, mode changes), simulates the actuators at a fixed 1 ms step, and answers with
//! status datagrams.
//!
//! - [`wire`]: the datagrams, byte by byte.
//! - [`actuator`]: one actuator under its position loop (lag, speed and acceleration bound).
//! - [`attitude`]: its own 3-RPS and four-post kinematics, for the tilt and tilt-rate checks.
//! - [`posts`]: the simulated four-post rig (hydraulic posts with the car on them).
//! - [`sim`]: the PLC's state machine and the judge; pure, clock-free, allocation-free
//!   after construction.
//! - [`impair`]: loss, corruption, duplication, reordering and delay of the link, and
//!   malformed status datagrams, for fault-injection tests (`[plc_sim.impairments]`).
//! - [`serve`]: the shell binding it to a UDP socket and a real 1 ms clock.
//! - [`timing`]: when each datagram arrived (kernel stamps), its latency from the vehicle
//!   tick and the period jitter of the stream, for the report and `latency-bench`.
//! - [`interval_log`]: that latency as an HdrHistogram interval log (one histogram per
//!   second), for endurance runs (`soak`).

pub mod actuator;
pub mod attitude;
pub mod impair;
pub mod interval_log;
pub mod posts;
pub mod serve;
pub mod sim;
pub mod timing;
pub mod wire;

pub use impair::{Impairer, ImpairmentCounts};
pub use serve::{serve, serve_with_log, ExitReason, ServeOutcome, ShellCounters};
pub use sim::{
    Disposition, ParkCause, ParkingRecord, PlcSim, SequenceError, SettingsError, SimReport,
    SimSettings, StatusEventCounts, Violation, ViolationKind, WireFormat,
};

#[cfg(test)]
pub(crate) mod test_support {
    //! Datagrams built field by field for tests, with a bit-by-bit CRC written from its
    //! definition (independent of the simulator's table-driven one).

    use crate::wire::{Mode, SETPOINT_LEN};

    pub fn bitwise_crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFF_u32;
        for byte in bytes {
            crc ^= u32::from(*byte);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    /// A v1 setpoint datagram, laid out as the protocol table says.
    pub fn setpoint_v1(
        mode: Mode,
        sequence: u32,
        t_origin_ns: u64,
        actuator_count: u16,
        stroke_units: [i32; 6],
    ) -> [u8; SETPOINT_LEN] {
        let mut bytes = Vec::with_capacity(SETPOINT_LEN);
        bytes.extend_from_slice(b"EFDS");
        bytes.extend_from_slice(&1_u16.to_le_bytes());
        bytes.extend_from_slice(&mode.word().to_le_bytes());
        bytes.extend_from_slice(&sequence.to_le_bytes());
        bytes.extend_from_slice(&t_origin_ns.to_le_bytes());
        bytes.extend_from_slice(&actuator_count.to_le_bytes());
        bytes.extend_from_slice(&0_u16.to_le_bytes());
        for units in stroke_units {
            bytes.extend_from_slice(&units.to_le_bytes());
        }
        let crc = bitwise_crc32(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes.try_into().unwrap_or([0; SETPOINT_LEN])
    }

    /// The fields of a status datagram, read as the protocol table says.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct StatusFields {
        pub version: u16,
        pub state: u16,
        pub last_accepted_sequence: u32,
        pub fault_bits: u32,
        pub stroke_units: [i32; 6],
        pub crc_ok: bool,
    }

    pub fn status_fields(bytes: &[u8]) -> StatusFields {
        let u32_at = |at: usize| {
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let mut stroke_units = [0_i32; 6];
        for (slot, units) in stroke_units.iter_mut().enumerate() {
            *units = u32_at(16 + 4 * slot) as i32;
        }
        StatusFields {
            version: u16::from_le_bytes([bytes[4], bytes[5]]),
            state: u16::from_le_bytes([bytes[6], bytes[7]]),
            last_accepted_sequence: u32_at(8),
            fault_bits: u32_at(12),
            stroke_units,
            crc_ok: bitwise_crc32(&bytes[..44]) == u32_at(44),
        }
    }
}
