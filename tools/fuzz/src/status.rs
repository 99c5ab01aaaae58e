//! plc-udp's status decoder (`decode_status_v1`) under random input.
//!
//! Valid datagrams come from plc-sim's status encoder (written independently of
//! plc-udp); CRCs are recomputed with plc-sim's table CRC, not with the decoder's
//! crc32fast. Every verdict is checked against an oracle written here from
//! docs/plc-protocol.md: the error kind in the documented check order (size, magic,
//! version, CRC, state) with the values it carries, and for an accepted datagram every
//! field, plus plc-sim's encoder giving back the same bytes (reserved word zeroed).

use efds_plc_sim::wire::{self, encode_status, State, Status, STATUS_LEN};
use efds_plc_udp::protocol::{decode_status_v1, DecodeError, StatusFrame};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::bytes::{self, put_u16, put_u32, u16_at, u32_at};
use crate::run::{FuzzTarget, Verdict};

/// Bytes covered by the status CRC.
const CRC_COVERS: usize = 44;
/// The CRC's offset.
const CRC_AT: usize = 44;

/// Every PLC state, for the word → state mapping of plc-sim's encoder.
const STATES: [State; 6] = [
    State::Off,
    State::Parking,
    State::Parked,
    State::Active,
    State::Fault,
    State::EStop,
];

/// plc-sim's state for a wire word.
pub fn state_of_word(word: u16) -> Option<State> {
    STATES.iter().copied().find(|s| s.word() == word)
}

/// Write plc-sim's CRC of bytes 0..44 into 44..48 (if the datagram is long enough).
pub fn reseal(input: &mut [u8]) {
    if input.len() >= STATUS_LEN {
        let crc = wire::crc32_ieee(&input[..CRC_COVERS]);
        put_u32(input, CRC_AT, crc);
    }
}

/// The status target.
#[derive(Debug, Default)]
pub struct StatusTarget;

impl StatusTarget {
    /// A new target (it keeps no state between inputs).
    pub fn new() -> Self {
        Self
    }

    /// A valid datagram from random fields, through plc-sim's encoder.
    fn valid(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) {
        let mut actual_stroke_m = [0.0; 6];
        let used = rng.gen_range(1..=6);
        for stroke in actual_stroke_m.iter_mut().take(used) {
            *stroke = match rng.gen_range(0..4) {
                // Whole wire units: any i32, as m.
                0 => f64::from(rng.gen::<i32>()) / wire::UNITS_PER_M,
                _ => rng.gen_range(-0.01..0.36),
            };
        }
        let status = Status {
            state: STATES[rng.gen_range(0..STATES.len())],
            last_accepted_sequence: bytes::word32(rng),
            fault_bits: if rng.gen_bool(0.7) {
                rng.gen_range(0..8)
            } else {
                rng.gen()
            },
            actual_stroke_m,
            status_sequence: bytes::word32(rng),
        };
        let mut out = [0_u8; STATUS_LEN];
        encode_status(&status, &mut out);
        input.clear();
        input.extend_from_slice(&out);
    }

    /// Set one field of a 48-byte datagram to an edge value.
    fn field(rng: &mut ChaCha8Rng, input: &mut [u8]) -> &'static str {
        match rng.gen_range(0..7) {
            0 => {
                let word = if rng.gen_bool(0.5) {
                    rng.gen_range(0..=8)
                } else {
                    bytes::word16(rng)
                };
                put_u16(input, 6, word);
                "field-state"
            }
            1 => {
                put_u16(input, 4, bytes::word16(rng));
                "field-version"
            }
            2 => {
                let magic: [&[u8; 4]; 4] = [b"EFDS", b"efdt", b"EFD\0", b"TDFE"];
                let pick = magic[rng.gen_range(0..magic.len())];
                if let Some(slot) = input.get_mut(0..4) {
                    slot.copy_from_slice(pick);
                }
                "field-magic"
            }
            3 => {
                let slot = rng.gen_range(0..6);
                let units: i32 = [i32::MIN, i32::MAX, -1, 0, 1, 35_001][rng.gen_range(0..6)];
                put_u32(input, 16 + 4 * slot, units as u32);
                "field-stroke"
            }
            4 => {
                put_u32(input, 40, bytes::word32(rng).max(1));
                "field-reserved"
            }
            5 => {
                put_u32(input, 8, bytes::word32(rng));
                put_u32(input, 12, bytes::word32(rng));
                "field-sequence-faults"
            }
            _ => {
                put_u32(input, CRC_AT, bytes::word32(rng));
                "field-crc"
            }
        }
    }
}

/// The expected verdict of a status datagram, from the protocol document.
fn expected_error(input: &[u8]) -> Option<DecodeError> {
    if input.len() != STATUS_LEN {
        return Some(DecodeError::Size { len: input.len() });
    }
    let magic = [input[0], input[1], input[2], input[3]];
    if &magic != b"EFDT" {
        return Some(DecodeError::Magic { found: magic });
    }
    let version = u16_at(input, 4);
    if version != 1 {
        return Some(DecodeError::Version { found: version });
    }
    let received = u32_at(input, CRC_AT);
    let computed = wire::crc32_ieee(&input[..CRC_COVERS]);
    if received != computed {
        return Some(DecodeError::Crc { received, computed });
    }
    let state = u16_at(input, 6);
    if state > 5 {
        return Some(DecodeError::UnknownState { code: state });
    }
    None
}

/// The fields of an accepted datagram agree with its bytes, and plc-sim's encoder gives
/// back the same bytes (offset 40 is the status sequence).
fn check_accepted(input: &[u8], frame: &StatusFrame) -> Result<(), String> {
    let state_word = u16_at(input, 6);
    if frame.state.code() != u32::from(state_word) {
        return Err(format!(
            "state word {state_word} decoded as {:?}",
            frame.state
        ));
    }
    if frame.last_accepted_sequence != u32_at(input, 8) || frame.fault_bits != u32_at(input, 12) {
        return Err(format!(
            "sequence/fault bits {}/{} decoded as {}/{}",
            u32_at(input, 8),
            u32_at(input, 12),
            frame.last_accepted_sequence,
            frame.fault_bits
        ));
    }
    for (slot, stroke_m) in frame.actual_stroke_m.iter().enumerate() {
        let units = u32_at(input, 16 + 4 * slot) as i32;
        if !stroke_m.is_finite() || *stroke_m != f64::from(units) / wire::UNITS_PER_M {
            return Err(format!(
                "stroke slot {slot}: {units} units decoded as {stroke_m} m"
            ));
        }
    }
    let state =
        state_of_word(state_word).ok_or_else(|| format!("no plc-sim state {state_word}"))?;
    let status = Status {
        state,
        last_accepted_sequence: frame.last_accepted_sequence,
        fault_bits: frame.fault_bits,
        actual_stroke_m: frame.actual_stroke_m,
        status_sequence: frame.status_sequence,
    };
    if frame.status_sequence != u32_at(input, 40) {
        return Err(format!(
            "status sequence {} decoded as {}",
            u32_at(input, 40),
            frame.status_sequence
        ));
    }
    let mut again = [0_u8; STATUS_LEN];
    encode_status(&status, &mut again);
    if again != input {
        return Err(format!(
            "re-encoded {again:02x?} differs from the input {input:02x?}"
        ));
    }
    Ok(())
}

impl FuzzTarget for StatusTarget {
    const NAME: &'static str = "status";
    const STREAM: u64 = 1;

    fn generate(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        match rng.gen_range(0..10) {
            0 | 1 => {
                bytes::random_bytes(rng, input, STATUS_LEN, 128);
                "random-bytes"
            }
            2 => {
                // Random bytes behind a valid head and with a valid CRC: reaches the
                // state check with arbitrary fields.
                bytes::random_bytes(rng, input, STATUS_LEN, STATUS_LEN);
                input.resize(STATUS_LEN, 0);
                input[..4].copy_from_slice(b"EFDT");
                put_u16(input, 4, 1);
                reseal(input);
                "random-resealed"
            }
            3 => {
                Self::valid(rng, input);
                "valid"
            }
            4 | 5 => {
                Self::valid(rng, input);
                bytes::mutate(rng, input);
                "mutated"
            }
            6 | 7 => {
                Self::valid(rng, input);
                bytes::mutate(rng, input);
                if input.len() >= STATUS_LEN && rng.gen_bool(0.5) {
                    input.truncate(STATUS_LEN);
                }
                reseal(input);
                "mutated-resealed"
            }
            _ => {
                Self::valid(rng, input);
                let name = Self::field(rng, input);
                if name != "field-crc" && rng.gen_bool(0.8) {
                    reseal(input);
                }
                name
            }
        }
    }

    fn check(&mut self, input: &[u8]) -> Verdict {
        let expected = expected_error(input);
        match decode_status_v1(input) {
            Ok(frame) => {
                if let Some(error) = expected {
                    return Verdict::Broken {
                        invariant: "oracle-agrees",
                        detail: format!("accepted, expected {error:?}"),
                    };
                }
                match check_accepted(input, &frame) {
                    Ok(()) => Verdict::Accepted,
                    Err(detail) => Verdict::Broken {
                        invariant: "fields-and-re-encoding",
                        detail,
                    },
                }
            }
            Err(error) => {
                if expected != Some(error) {
                    return Verdict::Broken {
                        invariant: "oracle-agrees",
                        detail: format!("refused as {error:?}, expected {expected:?}"),
                    };
                }
                Verdict::Refused(error.kind_name())
            }
        }
    }

    fn recover(&mut self) {}
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn valid_datagrams_are_accepted_and_each_field_kind_is_refused() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut target = StatusTarget::new();
        let mut input = Vec::new();
        for _ in 0..200 {
            StatusTarget::valid(&mut rng, &mut input);
            assert_eq!(target.check(&input), Verdict::Accepted);
        }
        let mut bad_state = input.clone();
        put_u16(&mut bad_state, 6, 6);
        reseal(&mut bad_state);
        assert_eq!(target.check(&bad_state), Verdict::Refused("state"));
        let mut bad_crc = input.clone();
        bad_crc[20] ^= 1;
        assert_eq!(target.check(&bad_crc), Verdict::Refused("crc"));
        assert_eq!(target.check(&input[..47]), Verdict::Refused("size"));
        let mut reserved = input.clone();
        put_u32(&mut reserved, 40, 9);
        reseal(&mut reserved);
        assert_eq!(target.check(&reserved), Verdict::Accepted);
    }
}
