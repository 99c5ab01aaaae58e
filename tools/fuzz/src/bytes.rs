//! Byte-level generators and mutations shared by the datagram targets.
//!
//! Every function draws from the caller's seeded generator only, so a run is a pure
//! function of its seed.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Word values that sit on the edges decoders get wrong: zero, one, sign bits, all ones,
/// the rig's middle and end strokes in wire units.
pub const INTERESTING_U32: [u32; 16] = [
    0,
    1,
    2,
    3,
    5,
    6,
    7,
    0x7F,
    0x80,
    0xFFFF,
    0x7FFF_FFFF,
    0x8000_0000,
    0xFFFF_FFFF,
    17_500,
    35_000,
    0xFFFF_FFFE,
];

/// An "interesting" or an arbitrary 32-bit word, half and half.
pub fn word32(rng: &mut ChaCha8Rng) -> u32 {
    if rng.gen_bool(0.5) {
        INTERESTING_U32[rng.gen_range(0..INTERESTING_U32.len())]
    } else {
        rng.gen()
    }
}

/// An "interesting" or an arbitrary 16-bit word.
pub fn word16(rng: &mut ChaCha8Rng) -> u16 {
    match rng.gen_range(0..4) {
        0 => rng.gen_range(0..8),
        1 => [0x7F, 0x80, 0xFF, 0x100, 0x7FFF, 0x8000, 0xFFFF][rng.gen_range(0..7)],
        _ => rng.gen(),
    }
}

/// Replace `input` with random bytes: mostly short, sometimes exactly (or nearly) the
/// datagram size `near`, sometimes up to `max_len`.
pub fn random_bytes(rng: &mut ChaCha8Rng, input: &mut Vec<u8>, near: usize, max_len: usize) {
    let len = match rng.gen_range(0..4) {
        0 => rng.gen_range(0..=8),
        1 => near,
        2 => near.saturating_sub(2) + rng.gen_range(0..=4),
        _ => rng.gen_range(0..=max_len),
    };
    input.clear();
    input.resize(len, 0);
    rng.fill(input.as_mut_slice());
}

/// Write a little-endian u16 at `at` if it fits.
pub fn put_u16(input: &mut [u8], at: usize, value: u16) {
    if let Some(slot) = input.get_mut(at..at + 2) {
        slot.copy_from_slice(&value.to_le_bytes());
    }
}

/// Write a little-endian u32 at `at` if it fits.
pub fn put_u32(input: &mut [u8], at: usize, value: u32) {
    if let Some(slot) = input.get_mut(at..at + 4) {
        slot.copy_from_slice(&value.to_le_bytes());
    }
}

/// Write a little-endian u64 at `at` if it fits.
pub fn put_u64(input: &mut [u8], at: usize, value: u64) {
    if let Some(slot) = input.get_mut(at..at + 8) {
        slot.copy_from_slice(&value.to_le_bytes());
    }
}

/// Read a little-endian u16 at `at` (0 past the end).
pub fn u16_at(input: &[u8], at: usize) -> u16 {
    input
        .get(at..at + 2)
        .map_or(0, |b| u16::from_le_bytes([b[0], b[1]]))
}

/// Read a little-endian u32 at `at` (0 past the end).
pub fn u32_at(input: &[u8], at: usize) -> u32 {
    input
        .get(at..at + 4)
        .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Read a little-endian u64 at `at` (0 past the end).
pub fn u64_at(input: &[u8], at: usize) -> u64 {
    let mut word = [0_u8; 8];
    if let Some(b) = input.get(at..at + 8) {
        word.copy_from_slice(b);
    }
    u64::from_le_bytes(word)
}

/// One to four generic mutations: bit flips, byte changes, truncation, extension,
/// insertion, deletion, duplication of a range. Returns the mutation's name (the last
/// one applied).
pub fn mutate(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
    let rounds = rng.gen_range(1..=4);
    let mut name = "none";
    for _ in 0..rounds {
        name = mutate_once(rng, input);
    }
    name
}

fn mutate_once(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
    let len = input.len();
    match rng.gen_range(0..8) {
        0 if len > 0 => {
            let at = rng.gen_range(0..len);
            input[at] ^= 1 << rng.gen_range(0..8);
            "bit-flip"
        }
        1 if len > 0 => {
            let at = rng.gen_range(0..len);
            input[at] = match rng.gen_range(0..3) {
                0 => [0, 0xFF, 0x7F, 0x80, 1][rng.gen_range(0..5)],
                _ => rng.gen(),
            };
            "byte-set"
        }
        2 if len > 0 => {
            input.truncate(rng.gen_range(0..len));
            "truncate"
        }
        3 => {
            for _ in 0..rng.gen_range(1..=8) {
                input.push(rng.gen());
            }
            "extend"
        }
        4 => {
            let at = rng.gen_range(0..=len);
            let byte = rng.gen();
            input.insert(at, byte);
            "insert"
        }
        5 if len > 0 => {
            let from = rng.gen_range(0..len);
            let to = (from + rng.gen_range(1..=4)).min(len);
            input.drain(from..to);
            "delete"
        }
        6 if len > 1 => {
            let from = rng.gen_range(0..len);
            let to = (from + rng.gen_range(1..=8)).min(len);
            let copy: Vec<u8> = input[from..to].to_vec();
            let at = rng.gen_range(0..=input.len());
            input.splice(at..at, copy);
            "duplicate-range"
        }
        _ if len >= 4 => {
            let at = rng.gen_range(0..=len - 4);
            put_u32(input, at, word32(rng));
            "word-set"
        }
        _ => {
            input.push(rng.gen());
            "extend"
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn words_round_trip_and_stay_in_bounds() {
        let mut buffer = [0_u8; 10];
        put_u16(&mut buffer, 0, 0xBEEF);
        put_u32(&mut buffer, 2, 0xDEAD_BEEF);
        put_u64(&mut buffer, 3, 1); // does not fit from 3 (3 + 8 > 10): untouched
        assert_eq!(u16_at(&buffer, 0), 0xBEEF);
        assert_eq!(u32_at(&buffer, 2), 0xDEAD_BEEF);
        assert_eq!(u32_at(&buffer, 8), 0);
        assert_eq!(u64_at(&buffer, 5), 0);
    }

    #[test]
    fn mutations_are_deterministic_for_a_seed() {
        let run = || {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut input = vec![0_u8; 48];
            let names: Vec<&str> = (0..100).map(|_| mutate(&mut rng, &mut input)).collect();
            (input, names)
        };
        assert_eq!(run(), run());
    }
}
