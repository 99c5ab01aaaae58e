//! The PLC's side of protocol v1 (docs/plc-protocol.md), written apart from plc-udp's
//! `protocol` module (and with its own CRC) so that the simulator judges that module
//! instead of agreeing with it by construction.

/// Size of a v1 setpoint datagram, bytes.
pub const SETPOINT_LEN: usize = 52;
/// Size of a v1 status datagram, bytes.
pub const STATUS_LEN: usize = 48;
/// Stroke slots in every v1 datagram.
pub const SLOTS: usize = 6;
/// Wire units (0.01 mm) per metre.
pub const UNITS_PER_M: f64 = 100_000.0;
/// One wire unit, m.
pub const UNIT_M: f64 = 1.0 / UNITS_PER_M;

const SETPOINT_MAGIC: [u8; 4] = *b"EFDS";
const STATUS_MAGIC: [u8; 4] = *b"EFDT";
const VERSION: u16 = 1;

/// CRC-32 lookup table for the reflected IEEE 802.3 polynomial 0xEDB88320.
const CRC_TABLE: [u32; 256] = crc_table();

const fn crc_table() -> [u32; 256] {
    let mut table = [0_u32; 256];
    let mut index = 0;
    while index < 256 {
        let mut crc = index as u32;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
            bit += 1;
        }
        table[index] = crc;
        index += 1;
    }
    table
}

/// CRC-32 (IEEE 802.3, zlib's `crc32`: reflected, init and final xor 0xFFFFFFFF).
pub fn crc32_ieee(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFF_u32;
    for byte in bytes {
        // The index is masked to 0..=255, within the table.
        crc = CRC_TABLE[((crc ^ u32::from(*byte)) & 0xFF) as usize] ^ (crc >> 8);
    }
    !crc
}

/// The mode word of a setpoint datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Hold the current position.
    Hold,
    /// Follow the setpoints.
    Active,
    /// Drive to the middle by itself.
    Park,
    /// Drive off: stop where it is.
    EStop,
    /// The operator's reset: leave e-stop or fault, stay still.
    Reset,
}

impl Mode {
    /// The mode for a wire word, `None` for a word the protocol does not define.
    pub fn from_word(word: u16) -> Option<Self> {
        match word {
            0 => Some(Mode::Hold),
            1 => Some(Mode::Active),
            2 => Some(Mode::Park),
            3 => Some(Mode::EStop),
            4 => Some(Mode::Reset),
            _ => None,
        }
    }

    /// The wire word.
    pub fn word(self) -> u16 {
        match self {
            Mode::Hold => 0,
            Mode::Active => 1,
            Mode::Park => 2,
            Mode::EStop => 3,
            Mode::Reset => 4,
        }
    }
}

/// The state word of a status datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Drives off (a real PLC before its drives are enabled; the simulator never is).
    Off,
    /// Driving to the middle by itself.
    Parking,
    /// At the middle.
    Parked,
    /// Following setpoints or holding (mode active or hold).
    Active,
    /// A fault inside the PLC (the simulator's `drive_fault_at_s` test event).
    Fault,
    /// Emergency stop: stopped where it was; only mode reset leaves it.
    EStop,
}

impl State {
    /// The wire word.
    pub fn word(self) -> u16 {
        match self {
            State::Off => 0,
            State::Parking => 1,
            State::Parked => 2,
            State::Active => 3,
            State::Fault => 4,
            State::EStop => 5,
        }
    }

    /// The name used in reports (as `shared_types::PlcState::as_str`).
    pub fn name(self) -> &'static str {
        match self {
            State::Off => "off",
            State::Parking => "parking",
            State::Parked => "parked",
            State::Active => "active",
            State::Fault => "fault",
            State::EStop => "e-stop",
        }
    }
}

/// Why a received datagram could not be decoded (it is counted and dropped).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Malformed {
    /// Not the format's size (52 bytes for v1, 4 × n for bare).
    Size,
    /// Not `EFDS`.
    Magic,
    /// Not version 1.
    Version,
    /// The CRC does not match.
    Crc,
    /// A mode word outside 0..=3.
    Mode,
}

impl Malformed {
    /// Every kind, in check order.
    pub const ALL: [Malformed; 5] = [
        Malformed::Size,
        Malformed::Magic,
        Malformed::Version,
        Malformed::Crc,
        Malformed::Mode,
    ];

    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Malformed::Size => "size",
            Malformed::Magic => "magic",
            Malformed::Version => "version",
            Malformed::Crc => "crc",
            Malformed::Mode => "mode",
        }
    }

    /// Position in [`Malformed::ALL`].
    pub fn index(self) -> usize {
        match self {
            Malformed::Size => 0,
            Malformed::Magic => 1,
            Malformed::Version => 2,
            Malformed::Crc => 3,
            Malformed::Mode => 4,
        }
    }
}

/// A decoded setpoint datagram, still unjudged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// The mode (bare datagrams are always active).
    pub mode: Mode,
    /// The sequence (v1 only).
    pub sequence: Option<u32>,
    /// Host time of the originating vehicle tick, ns (v1 only).
    pub t_origin_ns: Option<u64>,
    /// The actuator count word as sent (not yet compared with the rig's).
    pub actuator_count: u16,
    /// The strokes in wire units (0.01 mm); slots past the count as sent.
    pub stroke_units: [i32; SLOTS],
    /// The reserved word or a stroke slot past the count is not 0.
    pub reserved_nonzero: bool,
}

impl Setpoint {
    /// Stroke `index` in metres (0.0 for a slot past the array).
    pub fn stroke_m(&self, index: usize) -> f64 {
        self.stroke_units
            .get(index)
            .map_or(0.0, |units| f64::from(*units) / UNITS_PER_M)
    }
}

fn u16_at(bytes: &[u8; SETPOINT_LEN], at: usize) -> u16 {
    let mut word = [0_u8; 2];
    if let Some(src) = bytes.get(at..at + 2) {
        word.copy_from_slice(src);
    }
    u16::from_le_bytes(word)
}

fn u32_at(bytes: &[u8; SETPOINT_LEN], at: usize) -> u32 {
    let mut word = [0_u8; 4];
    if let Some(src) = bytes.get(at..at + 4) {
        word.copy_from_slice(src);
    }
    u32::from_le_bytes(word)
}

fn u64_at(bytes: &[u8; SETPOINT_LEN], at: usize) -> u64 {
    let mut word = [0_u8; 8];
    if let Some(src) = bytes.get(at..at + 8) {
        word.copy_from_slice(src);
    }
    u64::from_le_bytes(word)
}

/// Decode a v1 setpoint datagram, checking size, magic, version, CRC and mode word in
/// this order. The actuator count, strokes and sequence are judged by the caller.
pub fn decode_setpoint_v1(datagram: &[u8]) -> Result<Setpoint, Malformed> {
    let bytes: &[u8; SETPOINT_LEN] = datagram.try_into().map_err(|_| Malformed::Size)?;
    if bytes.get(0..4) != Some(&SETPOINT_MAGIC[..]) {
        return Err(Malformed::Magic);
    }
    if u16_at(bytes, 4) != VERSION {
        return Err(Malformed::Version);
    }
    let covered = bytes.get(..48).unwrap_or(&[]);
    if crc32_ieee(covered) != u32_at(bytes, 48) {
        return Err(Malformed::Crc);
    }
    let mode = Mode::from_word(u16_at(bytes, 6)).ok_or(Malformed::Mode)?;
    let actuator_count = u16_at(bytes, 20);
    let mut stroke_units = [0_i32; SLOTS];
    for (slot, units) in stroke_units.iter_mut().enumerate() {
        // Two's complement reinterpretation of the little-endian word.
        *units = u32_at(bytes, 24 + 4 * slot) as i32;
    }
    let used = usize::from(actuator_count).min(SLOTS);
    let unused_nonzero = stroke_units.iter().skip(used).any(|units| *units != 0);
    Ok(Setpoint {
        mode,
        sequence: Some(u32_at(bytes, 8)),
        t_origin_ns: Some(u64_at(bytes, 12)),
        actuator_count,
        stroke_units,
        reserved_nonzero: u16_at(bytes, 22) != 0 || unused_nonzero,
    })
}

/// Decode a bare datagram: exactly `actuator_count` strokes as `i32` LE in 0.01 mm.
pub fn decode_bare(datagram: &[u8], actuator_count: usize) -> Result<Setpoint, Malformed> {
    if actuator_count == 0 || actuator_count > SLOTS || datagram.len() != 4 * actuator_count {
        return Err(Malformed::Size);
    }
    let mut stroke_units = [0_i32; SLOTS];
    for (units, chunk) in stroke_units.iter_mut().zip(datagram.chunks_exact(4)) {
        let mut word = [0_u8; 4];
        word.copy_from_slice(chunk);
        *units = i32::from_le_bytes(word);
    }
    Ok(Setpoint {
        mode: Mode::Active,
        sequence: None,
        t_origin_ns: None,
        // At most 6 by the check above.
        actuator_count: actuator_count as u16,
        stroke_units,
        reserved_nonzero: false,
    })
}

/// What the PLC reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// The state.
    pub state: State,
    /// Sequence of the last setpoint datagram accepted (0 before the first, and in the
    /// bare format).
    pub last_accepted_sequence: u32,
    /// Fault bits, see [`crate::sim::fault_bits`].
    pub fault_bits: u32,
    /// Actual strokes, m; slots past the rig's count 0.
    pub actual_stroke_m: [f64; SLOTS],
    /// +1 per status datagram sent, from 1 after power-up (offset 40; 0 = none yet).
    pub status_sequence: u32,
}

/// A stroke in metres as wire units, rounded to the nearest 0.01 mm (saturating; the
/// simulated strokes are always far inside the range).
pub fn m_to_units(stroke_m: f64) -> i32 {
    // `as` saturates at the i32 bounds and maps NaN to 0.
    (stroke_m * UNITS_PER_M).round() as i32
}

/// Encode a v1 status datagram.
pub fn encode_status(status: &Status, out: &mut [u8; STATUS_LEN]) {
    let mut fields = [0_u8; STATUS_LEN];
    let mut cursor = 0;
    put(&mut fields, &mut cursor, &STATUS_MAGIC);
    put(&mut fields, &mut cursor, &VERSION.to_le_bytes());
    put(&mut fields, &mut cursor, &status.state.word().to_le_bytes());
    put(
        &mut fields,
        &mut cursor,
        &status.last_accepted_sequence.to_le_bytes(),
    );
    put(&mut fields, &mut cursor, &status.fault_bits.to_le_bytes());
    for stroke_m in status.actual_stroke_m {
        put(
            &mut fields,
            &mut cursor,
            &m_to_units(stroke_m).to_le_bytes(),
        );
    }
    put(
        &mut fields,
        &mut cursor,
        &status.status_sequence.to_le_bytes(),
    );
    let crc = crc32_ieee(fields.get(..cursor).unwrap_or(&[]));
    put(&mut fields, &mut cursor, &crc.to_le_bytes());
    *out = fields;
}

/// Write `bytes` at `*cursor` and move the cursor past them.
fn put(buffer: &mut [u8], cursor: &mut usize, bytes: &[u8]) {
    if let Some(destination) = buffer.get_mut(*cursor..*cursor + bytes.len()) {
        destination.copy_from_slice(bytes);
    }
    *cursor += bytes.len();
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    /// The 52 bytes of a setpoint written out by hand (mode active, sequence 0x01020304,
    /// t_origin 0x1122334455667788 ns, 3 actuators at 17500, 12346, 35000); the CRC
    /// 0x3BA3C6B2 is Python's `zlib.crc32` of bytes 0..48.
    const HAND_SETPOINT: [u8; SETPOINT_LEN] = [
        0x45, 0x46, 0x44, 0x53, 0x01, 0x00, 0x01, 0x00, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77, 0x66,
        0x55, 0x44, 0x33, 0x22, 0x11, 0x03, 0x00, 0x00, 0x00, 0x5c, 0x44, 0x00, 0x00, 0x3a, 0x30,
        0x00, 0x00, 0xb8, 0x88, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0xb2, 0xc6, 0xa3, 0x3b,
    ];

    #[test]
    fn crc_of_the_check_string() {
        assert_eq!(crc32_ieee(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32_ieee(b""), 0);
    }

    #[test]
    fn hand_written_setpoint_decodes() {
        let setpoint = decode_setpoint_v1(&HAND_SETPOINT).unwrap();
        assert_eq!(setpoint.mode, Mode::Active);
        assert_eq!(setpoint.sequence, Some(0x0102_0304));
        assert_eq!(setpoint.t_origin_ns, Some(0x1122_3344_5566_7788));
        assert_eq!(setpoint.actuator_count, 3);
        assert_eq!(setpoint.stroke_units, [17_500, 12_346, 35_000, 0, 0, 0]);
        assert_eq!(setpoint.stroke_m(0), 0.175);
        assert_eq!(setpoint.stroke_m(2), 0.35);
        assert!(!setpoint.reserved_nonzero);
    }

    fn resealed(mut bytes: [u8; SETPOINT_LEN]) -> [u8; SETPOINT_LEN] {
        let crc = crc32_ieee(&bytes[..48]);
        bytes[48..].copy_from_slice(&crc.to_le_bytes());
        bytes
    }

    #[test]
    fn each_malformed_kind_is_recognised() {
        assert_eq!(
            decode_setpoint_v1(&HAND_SETPOINT[..51]),
            Err(Malformed::Size)
        );
        assert_eq!(decode_setpoint_v1(&[0; 53]), Err(Malformed::Size));
        let mut magic = HAND_SETPOINT;
        magic[3] = b'T';
        assert_eq!(decode_setpoint_v1(&resealed(magic)), Err(Malformed::Magic));
        let mut version = HAND_SETPOINT;
        version[5] = 1; // version 0x0101
        assert_eq!(
            decode_setpoint_v1(&resealed(version)),
            Err(Malformed::Version)
        );
        let mut crc = HAND_SETPOINT;
        crc[30] ^= 0x80;
        assert_eq!(decode_setpoint_v1(&crc), Err(Malformed::Crc));
        let mut mode = HAND_SETPOINT;
        mode[6] = 5;
        assert_eq!(decode_setpoint_v1(&resealed(mode)), Err(Malformed::Mode));
    }

    #[test]
    fn nonzero_reserved_word_or_unused_slot_is_flagged() {
        let mut reserved = HAND_SETPOINT;
        reserved[22] = 1;
        assert!(
            decode_setpoint_v1(&resealed(reserved))
                .unwrap()
                .reserved_nonzero
        );
        let mut slot = HAND_SETPOINT;
        slot[36] = 1; // slot 3, past the count of 3
        assert!(
            decode_setpoint_v1(&resealed(slot))
                .unwrap()
                .reserved_nonzero
        );
    }

    #[test]
    fn negative_strokes_decode_as_twos_complement() {
        let mut bytes = HAND_SETPOINT;
        bytes[24..28].copy_from_slice(&[0x9c, 0xff, 0xff, 0xff]);
        assert_eq!(
            decode_setpoint_v1(&resealed(bytes)).unwrap().stroke_units[0],
            -100
        );
    }

    #[test]
    fn bare_datagram_decodes_and_wrong_sizes_are_refused() {
        let bytes = [
            0x5c, 0x44, 0x00, 0x00, 0x3a, 0x30, 0x00, 0x00, 0xb8, 0x88, 0x00, 0x00,
        ];
        let setpoint = decode_bare(&bytes, 3).unwrap();
        assert_eq!(setpoint.mode, Mode::Active);
        assert_eq!(setpoint.sequence, None);
        assert_eq!(setpoint.stroke_units, [17_500, 12_346, 35_000, 0, 0, 0]);
        assert_eq!(decode_bare(&bytes[..8], 3), Err(Malformed::Size));
        assert_eq!(decode_bare(&bytes, 2), Err(Malformed::Size));
    }

    #[test]
    fn status_encodes_to_the_hand_written_bytes() {
        // Python: zlib.crc32 of the first 44 bytes = 0xCDC19AFA.
        let expected: [u8; STATUS_LEN] = [
            0x45, 0x46, 0x44, 0x54, 0x01, 0x00, 0x03, 0x00, 0x0d, 0x0c, 0x0b, 0x0a, 0x05, 0x00,
            0x00, 0x00, 0x5c, 0x44, 0x00, 0x00, 0x9c, 0xff, 0xff, 0xff, 0xb8, 0x88, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0xfa, 0x9a, 0xc1, 0xcd,
        ];
        let status = Status {
            state: State::Active,
            last_accepted_sequence: 0x0A0B_0C0D,
            fault_bits: 5,
            actual_stroke_m: [0.175, -0.001, 0.35, 0.0, 0.0, 0.0],
            status_sequence: 0,
        };
        let mut out = [0_u8; STATUS_LEN];
        encode_status(&status, &mut out);
        assert_eq!(out, expected);
    }

    #[test]
    fn wire_words_match_the_shared_codes() {
        use shared_types::{PlcState, SetpointMode};
        let modes = [
            (Mode::Hold, SetpointMode::Hold),
            (Mode::Active, SetpointMode::Active),
            (Mode::Park, SetpointMode::Park),
            (Mode::EStop, SetpointMode::EStop),
            (Mode::Reset, SetpointMode::Reset),
        ];
        for (ours, shared) in modes {
            assert_eq!(u32::from(ours.word()), shared.code());
            assert_eq!(Mode::from_word(ours.word()), Some(ours));
        }
        assert_eq!(Mode::from_word(5), None);
        let states = [
            (State::Off, PlcState::Off),
            (State::Parking, PlcState::Parking),
            (State::Parked, PlcState::Parked),
            (State::Active, PlcState::Active),
            (State::Fault, PlcState::Fault),
            (State::EStop, PlcState::EStop),
        ];
        for (ours, shared) in states {
            assert_eq!(u32::from(ours.word()), shared.code());
            assert_eq!(ours.name(), shared.as_str());
        }
    }
}
