//! PLC wire protocol v1, the host side (docs/plc-protocol.md).
//!
//! Two fixed-size little-endian datagrams: the 52-byte setpoint (host → PLC) and the
//! 48-byte status (PLC → host), each closed by a CRC-32 (IEEE 802.3, as zlib's
//! `crc32`) of every byte before it. Strokes travel as `i32` in 0.01 mm from the
//! retracted end (17500 = 0.175 m = the rig's middle). The dissertation's bare format
//! (the n strokes as `i32`, nothing else) is kept for its PLC program.
//!
//! Nothing here allocates; every function works on caller-owned buffers. The encoder
//! checks everything before it writes a single byte, so a refused frame leaves the
//! buffer untouched and no datagram goes out that the host cannot stand behind.
//!
//! The status encoder lives only in `tools/plc-sim`, written independently, so that
//! the simulator judges this module instead of agreeing with it by construction.

use shared_types::{PlcState, SetpointMode};

/// Size of a v1 setpoint datagram, bytes.
pub const SETPOINT_V1_LEN: usize = 52;
/// Size of a v1 status datagram, bytes.
pub const STATUS_V1_LEN: usize = 48;
/// Largest bare datagram (six strokes), bytes.
pub const BARE_MAX_LEN: usize = 4 * MAX_WIRE_ACTUATORS;
/// Magic of a setpoint datagram.
pub const SETPOINT_MAGIC: [u8; 4] = *b"EFDS";
/// Magic of a status datagram.
pub const STATUS_MAGIC: [u8; 4] = *b"EFDT";
/// The protocol version this module speaks.
pub const PROTOCOL_VERSION: u16 = 1;
/// Stroke slots in every v1 datagram.
pub const MAX_WIRE_ACTUATORS: usize = 6;
/// Wire units (0.01 mm) per metre.
pub const WIRE_UNITS_PER_M: f64 = 100_000.0;

/// Offset of the CRC in a setpoint datagram (it covers bytes `0..48`).
const SETPOINT_CRC_AT: usize = 48;
/// Offset of the CRC in a status datagram (it covers bytes `0..44`).
const STATUS_CRC_AT: usize = 44;

/// One setpoint datagram before encoding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointFrame {
    /// What the PLC is to do.
    pub mode: SetpointMode,
    /// +1 per datagram sent, wrapping at `u32::MAX`.
    pub sequence: u32,
    /// Monotonic host time of the vehicle tick this setpoint derives from, ns.
    pub t_origin_ns: u64,
    /// Actuators in use, 1..=6; slots from here on go out as 0.
    pub actuator_count: usize,
    /// Stroke of each actuator from its retracted end, m (0.0..=0.35 on the rig; the
    /// encoder only requires that it fits the wire's `i32` in 0.01 mm).
    pub stroke_m: [f64; MAX_WIRE_ACTUATORS],
}

/// One decoded status datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatusFrame {
    /// The PLC's state.
    pub state: PlcState,
    /// Sequence of the last setpoint datagram the PLC accepted.
    pub last_accepted_sequence: u32,
    /// The PLC's fault bits (PLC-defined; 0 = none).
    pub fault_bits: u32,
    /// Actual stroke of each actuator from its retracted end, m; unused slots 0.
    pub actual_stroke_m: [f64; MAX_WIRE_ACTUATORS],
    /// The PLC's status sequence: +1 per status datagram, from 1 after its power-up
    /// (offset 40, the former reserved word).
    pub status_sequence: u32,
}

/// Why a frame was not encoded. The output buffer is untouched in every case.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// A stroke is NaN or infinite.
    #[error("stroke {stroke_m} m is not finite")]
    NotFinite {
        /// The value, m.
        stroke_m: f64,
    },
    /// A stroke does not fit the wire's `i32` in 0.01 mm.
    #[error("stroke {stroke_m} m does not fit an i32 in 0.01 mm")]
    OutOfWireRange {
        /// The value, m.
        stroke_m: f64,
    },
    /// The actuator count is outside `1..=6`.
    #[error("actuator count {count} is outside 1..=6")]
    ActuatorCount {
        /// The count given.
        count: usize,
    },
}

/// Why a received status datagram was dropped; each kind is counted on its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Not 48 bytes long.
    #[error("status datagram of {len} bytes, expected {STATUS_V1_LEN}")]
    Size {
        /// The received length, bytes.
        len: usize,
    },
    /// The first four bytes are not `EFDT`.
    #[error("status datagram magic {found:02x?}, expected \"EFDT\"")]
    Magic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A protocol version this host does not speak.
    #[error("status datagram version {found}, expected {PROTOCOL_VERSION}")]
    Version {
        /// The version found.
        found: u16,
    },
    /// The CRC does not match the content.
    #[error("status datagram CRC {received:#010x}, computed {computed:#010x}")]
    Crc {
        /// The CRC carried in the datagram.
        received: u32,
        /// The CRC of the datagram's bytes 0..44.
        computed: u32,
    },
    /// A state word outside the protocol's 0..=5.
    #[error("status datagram state {code} is not a known PLC state")]
    UnknownState {
        /// The state word found.
        code: u16,
    },
}

impl DecodeError {
    /// A stable short name of the kind, for counters and logs.
    pub fn kind_name(&self) -> &'static str {
        match self {
            DecodeError::Size { .. } => "size",
            DecodeError::Magic { .. } => "magic",
            DecodeError::Version { .. } => "version",
            DecodeError::Crc { .. } => "crc",
            DecodeError::UnknownState { .. } => "state",
        }
    }
}

/// A stroke in metres as the wire's `i32` in 0.01 mm, rounded to the nearest unit
/// (half away from zero).
pub fn stroke_m_to_wire(stroke_m: f64) -> Result<i32, EncodeError> {
    if !stroke_m.is_finite() {
        return Err(EncodeError::NotFinite { stroke_m });
    }
    let units = (stroke_m * WIRE_UNITS_PER_M).round();
    if units < f64::from(i32::MIN) || units > f64::from(i32::MAX) {
        return Err(EncodeError::OutOfWireRange { stroke_m });
    }
    // In range and integral: the conversion is exact.
    Ok(units as i32)
}

/// A wire stroke (0.01 mm) in metres.
pub fn wire_to_stroke_m(units: i32) -> f64 {
    // Division (not × 1e-5) so that e.g. 17500 gives exactly the f64 nearest 0.175.
    f64::from(units) / WIRE_UNITS_PER_M
}

/// The IEEE 802.3 CRC-32 (zlib's `crc32`) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

fn check_actuator_count(count: usize) -> Result<(), EncodeError> {
    if (1..=MAX_WIRE_ACTUATORS).contains(&count) {
        Ok(())
    } else {
        Err(EncodeError::ActuatorCount { count })
    }
}

/// Encode a v1 setpoint datagram into `out`.
///
/// Refuses (and leaves `out` untouched) a non-finite stroke, a stroke outside the
/// wire's range, or an actuator count outside `1..=6`. Strokes beyond the count are
/// neither checked nor sent: their slots go out as 0.
pub fn encode_setpoint_v1(
    frame: &SetpointFrame,
    out: &mut [u8; SETPOINT_V1_LEN],
) -> Result<(), EncodeError> {
    check_actuator_count(frame.actuator_count)?;
    let mut wire = [0_i32; MAX_WIRE_ACTUATORS];
    for (slot, stroke_m) in wire
        .iter_mut()
        .zip(frame.stroke_m.iter())
        .take(frame.actuator_count)
    {
        *slot = stroke_m_to_wire(*stroke_m)?;
    }
    // 1..=6 fits u16; the mode codes are 0..=3.
    let count_word = frame.actuator_count as u16;
    let mode_word = frame.mode.code() as u16;

    out[0..4].copy_from_slice(&SETPOINT_MAGIC);
    out[4..6].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    out[6..8].copy_from_slice(&mode_word.to_le_bytes());
    out[8..12].copy_from_slice(&frame.sequence.to_le_bytes());
    out[12..20].copy_from_slice(&frame.t_origin_ns.to_le_bytes());
    out[20..22].copy_from_slice(&count_word.to_le_bytes());
    out[22..24].copy_from_slice(&0_u16.to_le_bytes());
    for (chunk, units) in out[24..SETPOINT_CRC_AT].chunks_exact_mut(4).zip(wire) {
        chunk.copy_from_slice(&units.to_le_bytes());
    }
    let crc = crc32(&out[..SETPOINT_CRC_AT]);
    out[SETPOINT_CRC_AT..].copy_from_slice(&crc.to_le_bytes());
    Ok(())
}

/// Encode the bare format (the n strokes as `i32` LE in 0.01 mm, nothing else) into
/// `out`; returns the datagram's length, `4 · stroke_m.len()` bytes.
///
/// Refuses (and leaves `out` untouched) the same values as [`encode_setpoint_v1`].
pub fn encode_bare(stroke_m: &[f64], out: &mut [u8; BARE_MAX_LEN]) -> Result<usize, EncodeError> {
    check_actuator_count(stroke_m.len())?;
    let mut wire = [0_i32; MAX_WIRE_ACTUATORS];
    for (slot, value_m) in wire.iter_mut().zip(stroke_m) {
        *slot = stroke_m_to_wire(*value_m)?;
    }
    for (chunk, units) in out.chunks_exact_mut(4).zip(wire).take(stroke_m.len()) {
        chunk.copy_from_slice(&units.to_le_bytes());
    }
    Ok(4 * stroke_m.len())
}

/// Decode and check a v1 status datagram: size, magic, version, CRC, state, in this
/// order (the version fixes the layout, so it is checked before the CRC it locates).
pub fn decode_status_v1(bytes: &[u8]) -> Result<StatusFrame, DecodeError> {
    let bytes: &[u8; STATUS_V1_LEN] = bytes
        .try_into()
        .map_err(|_| DecodeError::Size { len: bytes.len() })?;
    let magic = [bytes[0], bytes[1], bytes[2], bytes[3]];
    if magic != STATUS_MAGIC {
        return Err(DecodeError::Magic { found: magic });
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::Version { found: version });
    }
    let received = u32::from_le_bytes([bytes[44], bytes[45], bytes[46], bytes[47]]);
    let computed = crc32(&bytes[..STATUS_CRC_AT]);
    if received != computed {
        return Err(DecodeError::Crc { received, computed });
    }
    let state_code = u16::from_le_bytes([bytes[6], bytes[7]]);
    let state = PlcState::from_code(u32::from(state_code))
        .ok_or(DecodeError::UnknownState { code: state_code })?;
    let last_accepted_sequence = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    let fault_bits = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]);
    let mut actual_stroke_m = [0.0; MAX_WIRE_ACTUATORS];
    for (value_m, chunk) in actual_stroke_m
        .iter_mut()
        .zip(bytes[16..40].chunks_exact(4))
    {
        *value_m = wire_to_stroke_m(i32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]));
    }
    let status_sequence = u32::from_le_bytes([bytes[40], bytes[41], bytes[42], bytes[43]]);
    Ok(StatusFrame {
        state,
        last_accepted_sequence,
        fault_bits,
        actual_stroke_m,
        status_sequence,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// Bit-by-bit CRC-32 (reflected polynomial 0xEDB88320, init and final xor
    /// 0xFFFFFFFF), written from the definition, independent of crc32fast.
    fn reference_crc32(bytes: &[u8]) -> u32 {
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

    /// A status datagram written out by hand: state active (3), last sequence
    /// 0x0A0B0C0D, fault bits 5, strokes 17500, −100, 35000, 0, 0, 0; CRC from Python's
    /// `zlib.crc32` of bytes 0..44 = 0xCDC19AFA.
    const HAND_STATUS: [u8; STATUS_V1_LEN] = [
        0x45, 0x46, 0x44, 0x54, // "EFDT"
        0x01, 0x00, // version 1
        0x03, 0x00, // state active
        0x0d, 0x0c, 0x0b, 0x0a, // last accepted sequence
        0x05, 0x00, 0x00, 0x00, // fault bits
        0x5c, 0x44, 0x00, 0x00, // 17500
        0x9c, 0xff, 0xff, 0xff, // -100
        0xb8, 0x88, 0x00, 0x00, // 35000
        0x00, 0x00, 0x00, 0x00, //
        0x00, 0x00, 0x00, 0x00, //
        0x00, 0x00, 0x00, 0x00, //
        0x00, 0x00, 0x00, 0x00, // reserved
        0xfa, 0x9a, 0xc1, 0xcd, // CRC
    ];

    fn concrete_frame() -> SetpointFrame {
        SetpointFrame {
            mode: SetpointMode::Active,
            sequence: 0x0102_0304,
            t_origin_ns: 0x1122_3344_5566_7788,
            actuator_count: 3,
            // The slots past the count hold garbage that must not go out.
            stroke_m: [0.175, 0.123_456_7, 0.35, f64::NAN, 9.9e9, -1.0],
        }
    }

    #[test]
    fn check_string_crc_is_the_standard_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(reference_crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn setpoint_encodes_to_the_hand_written_bytes() {
        // 17500 = 0x445C, 12346 = 0x303A, 35000 = 0x88B8; CRC 0x3BA3C6B2 from Python's
        // zlib.crc32 of bytes 0..48.
        let expected: [u8; SETPOINT_V1_LEN] = [
            0x45, 0x46, 0x44, 0x53, // "EFDS"
            0x01, 0x00, // version 1
            0x01, 0x00, // mode active
            0x04, 0x03, 0x02, 0x01, // sequence
            0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11, // t_origin_ns
            0x03, 0x00, // actuator count
            0x00, 0x00, // reserved
            0x5c, 0x44, 0x00, 0x00, // 0.175 m
            0x3a, 0x30, 0x00, 0x00, // 0.1234567 m
            0xb8, 0x88, 0x00, 0x00, // 0.35 m
            0x00, 0x00, 0x00, 0x00, // unused
            0x00, 0x00, 0x00, 0x00, // unused
            0x00, 0x00, 0x00, 0x00, // unused
            0xb2, 0xc6, 0xa3, 0x3b, // CRC
        ];
        let mut out = [0xAA_u8; SETPOINT_V1_LEN];
        encode_setpoint_v1(&concrete_frame(), &mut out).unwrap();
        assert_eq!(out, expected);
        let crc_in_frame = u32::from_le_bytes([out[48], out[49], out[50], out[51]]);
        assert_eq!(crc_in_frame, reference_crc32(&out[..48]));
        assert_eq!(crc_in_frame, 0x3BA3_C6B2);
    }

    #[test]
    fn every_mode_goes_out_as_its_protocol_word() {
        let modes = [
            (SetpointMode::Hold, 0_u8),
            (SetpointMode::Active, 1),
            (SetpointMode::Park, 2),
            (SetpointMode::EStop, 3),
        ];
        for (mode, word) in modes {
            let mut out = [0_u8; SETPOINT_V1_LEN];
            let frame = SetpointFrame {
                mode,
                ..concrete_frame()
            };
            encode_setpoint_v1(&frame, &mut out).unwrap();
            assert_eq!((out[6], out[7]), (word, 0), "{mode}");
            assert_eq!(
                u32::from_le_bytes([out[48], out[49], out[50], out[51]]),
                reference_crc32(&out[..48])
            );
        }
    }

    #[test]
    fn refused_frames_leave_the_buffer_untouched() {
        let cases = [
            (
                SetpointFrame {
                    stroke_m: [0.1, f64::NAN, 0.1, 0.0, 0.0, 0.0],
                    ..concrete_frame()
                },
                "not finite",
            ),
            (
                SetpointFrame {
                    stroke_m: [0.1, 0.1, f64::INFINITY, 0.0, 0.0, 0.0],
                    ..concrete_frame()
                },
                "not finite",
            ),
            (
                SetpointFrame {
                    // 21475 m = 2 147 500 000 units > i32::MAX = 2 147 483 647.
                    stroke_m: [21_475.0, 0.1, 0.1, 0.0, 0.0, 0.0],
                    ..concrete_frame()
                },
                "does not fit",
            ),
            (
                SetpointFrame {
                    stroke_m: [0.1, -21_475.0, 0.1, 0.0, 0.0, 0.0],
                    ..concrete_frame()
                },
                "does not fit",
            ),
            (
                SetpointFrame {
                    actuator_count: 0,
                    ..concrete_frame()
                },
                "outside 1..=6",
            ),
            (
                SetpointFrame {
                    actuator_count: 7,
                    ..concrete_frame()
                },
                "outside 1..=6",
            ),
        ];
        for (frame, message) in cases {
            let mut out = [0xAA_u8; SETPOINT_V1_LEN];
            let err = encode_setpoint_v1(&frame, &mut out).unwrap_err();
            assert!(err.to_string().contains(message), "{err}");
            assert_eq!(out, [0xAA_u8; SETPOINT_V1_LEN]);
        }
    }

    #[test]
    fn rounding_to_the_nearest_hundredth_of_a_millimetre() {
        assert_eq!(stroke_m_to_wire(0.123_456_7).unwrap(), 12_346);
        assert_eq!(stroke_m_to_wire(0.123_454_9).unwrap(), 12_345);
        assert_eq!(stroke_m_to_wire(0.175).unwrap(), 17_500);
        assert_eq!(stroke_m_to_wire(0.35).unwrap(), 35_000);
        assert_eq!(stroke_m_to_wire(0.0).unwrap(), 0);
        assert_eq!(stroke_m_to_wire(-0.000_014).unwrap(), -1);
        // The widest stroke the wire holds: 21474.83647 m.
        assert_eq!(stroke_m_to_wire(21_474.836_47).unwrap(), i32::MAX);
        assert_eq!(stroke_m_to_wire(-21_474.836_48).unwrap(), i32::MIN);
        assert!(matches!(
            stroke_m_to_wire(21_474.836_48),
            Err(EncodeError::OutOfWireRange { .. })
        ));
        assert!(matches!(
            stroke_m_to_wire(f64::NAN),
            Err(EncodeError::NotFinite { .. })
        ));
        assert_eq!(wire_to_stroke_m(17_500), 0.175);
        assert_eq!(wire_to_stroke_m(12_346), 0.123_46);
        assert_eq!(wire_to_stroke_m(-100), -0.001);
    }

    #[test]
    fn bare_format_is_the_strokes_and_nothing_else() {
        let mut out = [0xAA_u8; BARE_MAX_LEN];
        let len = encode_bare(&[0.175, 0.123_456_7, 0.35], &mut out).unwrap();
        assert_eq!(len, 12);
        assert_eq!(
            out[..12],
            [0x5c, 0x44, 0x00, 0x00, 0x3a, 0x30, 0x00, 0x00, 0xb8, 0x88, 0x00, 0x00]
        );
        let mut untouched = [0xAA_u8; BARE_MAX_LEN];
        assert_eq!(
            encode_bare(&[], &mut untouched),
            Err(EncodeError::ActuatorCount { count: 0 })
        );
        assert_eq!(
            encode_bare(&[0.1; 7], &mut untouched),
            Err(EncodeError::ActuatorCount { count: 7 })
        );
        assert!(encode_bare(&[0.1, f64::NAN], &mut untouched).is_err());
        assert_eq!(untouched, [0xAA_u8; BARE_MAX_LEN]);
    }

    #[test]
    fn hand_built_status_decodes() {
        assert_eq!(reference_crc32(&HAND_STATUS[..44]), 0xCDC1_9AFA);
        let status = decode_status_v1(&HAND_STATUS).unwrap();
        assert_eq!(status.state, PlcState::Active);
        assert_eq!(status.last_accepted_sequence, 0x0A0B_0C0D);
        assert_eq!(status.fault_bits, 5);
        assert_eq!(status.actual_stroke_m, [0.175, -0.001, 0.35, 0.0, 0.0, 0.0]);
    }

    /// Re-seal a modified status datagram with a correct CRC (the reference one).
    fn resealed(mut bytes: [u8; STATUS_V1_LEN]) -> [u8; STATUS_V1_LEN] {
        let crc = reference_crc32(&bytes[..44]);
        bytes[44..].copy_from_slice(&crc.to_le_bytes());
        bytes
    }

    #[test]
    fn every_decode_error_is_its_own_kind() {
        assert_eq!(
            decode_status_v1(&HAND_STATUS[..47]),
            Err(DecodeError::Size { len: 47 })
        );
        let mut long = [0_u8; 49];
        long[..48].copy_from_slice(&HAND_STATUS);
        assert_eq!(decode_status_v1(&long), Err(DecodeError::Size { len: 49 }));
        assert_eq!(decode_status_v1(&[]), Err(DecodeError::Size { len: 0 }));

        let mut bad_magic = HAND_STATUS;
        bad_magic[3] = b'S'; // a setpoint's magic echoed back
        assert_eq!(
            decode_status_v1(&resealed(bad_magic)),
            Err(DecodeError::Magic { found: *b"EFDS" })
        );

        let mut bad_version = HAND_STATUS;
        bad_version[4] = 2;
        assert_eq!(
            decode_status_v1(&resealed(bad_version)),
            Err(DecodeError::Version { found: 2 })
        );

        let mut flipped = HAND_STATUS;
        flipped[20] ^= 0x01; // one bit of a stroke
        assert_eq!(
            decode_status_v1(&flipped),
            Err(DecodeError::Crc {
                received: 0xCDC1_9AFA,
                computed: reference_crc32(&flipped[..44]),
            })
        );

        let mut bad_state = HAND_STATUS;
        bad_state[6] = 6;
        assert_eq!(
            decode_status_v1(&resealed(bad_state)),
            Err(DecodeError::UnknownState { code: 6 })
        );

        let kinds = [
            DecodeError::Size { len: 0 },
            DecodeError::Magic { found: [0; 4] },
            DecodeError::Version { found: 0 },
            DecodeError::Crc {
                received: 0,
                computed: 1,
            },
            DecodeError::UnknownState { code: 9 },
        ]
        .map(|e| e.kind_name());
        assert_eq!(kinds, ["size", "magic", "version", "crc", "state"]);
    }

    #[test]
    fn every_state_word_decodes() {
        for code in 0_u8..=5 {
            let mut bytes = HAND_STATUS;
            bytes[6] = code;
            let status = decode_status_v1(&resealed(bytes)).unwrap();
            assert_eq!(status.state.code(), u32::from(code));
        }
    }
}
