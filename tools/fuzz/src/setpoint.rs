//! plc-sim's setpoint decoders (`decode_setpoint_v1`, `decode_bare`) and its judge
//! (`PlcSim::on_datagram`, `step`, `encode_status`) under random input.
//!
//! An input's first byte picks the decoder: `b'V'` (or an empty input) is a v1
//! datagram, anything else a bare datagram of `byte % 8` actuators (so 0 and 7, which
//! the decoder must refuse, occur too); the rest of the input is the datagram. A saved
//! input therefore replays on its own (`efds-fuzz --target setpoint --replay FILE`); the
//! judges' state depends on the inputs before it, their findings are counted only.
//!
//! Valid datagrams come from plc-udp's encoder (written independently of plc-sim's
//! decoder), mostly as one coherent stream (sequence +1, origin +1 ms, strokes walking
//! near the middle) so that the judge accepts them and its limit checks run, with CRCs
//! recomputed by plc-udp's crc32fast, not the decoder's table. Checked: the decoder
//! against an oracle written from docs/plc-protocol.md (error kind in the documented
//! order, every decoded field), plc-udp's encoder giving back the same bytes (reserved
//! word and unused slots zeroed) or refusing an actuator count outside 1..=6, the judge
//! classifying a datagram exactly as the decoder does, and every status datagram the
//! judge encodes being accepted by plc-udp's status decoder with the judge's state.

use std::collections::BTreeMap;

use efds_config::Config;
use efds_plc_sim::sim::{
    Disposition, PlcSim, SettingsError, SimSettings, ViolationKind, WireFormat,
};
use efds_plc_sim::wire::{
    decode_bare, decode_setpoint_v1, Malformed, Mode, Setpoint, SETPOINT_LEN, STATUS_LEN,
    UNITS_PER_M,
};
use efds_plc_udp::protocol::{
    crc32, decode_status_v1, encode_bare, encode_setpoint_v1, EncodeError, SetpointFrame,
    BARE_MAX_LEN,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use shared_types::SetpointMode;

use crate::bytes::{self, put_u16, put_u32, put_u64, u16_at, u32_at, u64_at};
use crate::run::{FuzzTarget, Verdict};

/// The first byte of a v1 input.
pub const V1_CHANNEL: u8 = b'V';
/// Bytes covered by the setpoint CRC.
const CRC_COVERS: usize = 48;
/// The rig's middle, wire units.
const MIDDLE_UNITS: i32 = 17_500;

/// Write plc-udp's CRC of bytes 0..48 into 48..52 of a v1 datagram (after the channel
/// byte), if it is long enough.
fn reseal(datagram: &mut [u8]) {
    if datagram.len() >= SETPOINT_LEN {
        let crc = crc32(&datagram[..CRC_COVERS]);
        put_u32(datagram, CRC_COVERS, crc);
    }
}

/// The coherent stream valid datagrams follow.
#[derive(Debug, Clone)]
struct Stream {
    sequence: u32,
    t_origin_ns: u64,
    units: [i32; 6],
    mode: SetpointMode,
}

impl Stream {
    fn new() -> Self {
        Self {
            sequence: 0,
            t_origin_ns: 1_000_000_000,
            units: [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0],
            mode: SetpointMode::Active,
        }
    }

    /// The next setpoint: +1, +1 ms, strokes a step of at most 0.1 mm (0.1 m/s) on.
    fn next(&mut self, rng: &mut ChaCha8Rng) -> SetpointFrame {
        self.sequence = self.sequence.wrapping_add(1);
        self.t_origin_ns = self.t_origin_ns.wrapping_add(1_000_000);
        if rng.gen_ratio(1, 200) {
            self.mode = match rng.gen_range(0..7) {
                0 => SetpointMode::Park,
                1 => SetpointMode::Hold,
                2 => SetpointMode::EStop,
                3 => SetpointMode::Reset,
                _ => SetpointMode::Active,
            };
        }
        for units in self.units.iter_mut().take(3) {
            *units = (*units + rng.gen_range(-10..=10)).clamp(1_000, 34_000);
        }
        frame_of(self.mode, self.sequence, self.t_origin_ns, 3, &self.units)
    }
}

fn frame_of(
    mode: SetpointMode,
    sequence: u32,
    t_origin_ns: u64,
    actuator_count: usize,
    units: &[i32; 6],
) -> SetpointFrame {
    SetpointFrame {
        mode,
        sequence,
        t_origin_ns,
        actuator_count,
        stroke_m: units.map(|u| f64::from(u) / UNITS_PER_M),
    }
}

/// The setpoint target.
#[derive(Debug)]
pub struct SetpointTarget {
    stream: Stream,
    judge_v1: PlcSim,
    judge_bare: PlcSim,
    /// Copies of the judges as they started, to start again after a panic.
    fresh_judges: (PlcSim, PlcSim),
    counters: BTreeMap<&'static str, u64>,
}

/// The judges run the default rig (3 actuators, 0..0.35 m, 1 ms).
fn judge(format: WireFormat) -> Result<PlcSim, SettingsError> {
    let mut settings = SimSettings::from_config(&Config::default());
    settings.format = format;
    PlcSim::new(settings)
}

impl SetpointTarget {
    /// A target with fresh judges; fails only if plc-sim refuses the built-in defaults.
    pub fn new() -> Result<Self, SettingsError> {
        let judge_v1 = judge(WireFormat::V1)?;
        let judge_bare = judge(WireFormat::Bare)?;
        Ok(Self {
            stream: Stream::new(),
            fresh_judges: (judge_v1.clone(), judge_bare.clone()),
            judge_v1,
            judge_bare,
            counters: BTreeMap::new(),
        })
    }

    fn count(&mut self, what: &'static str) {
        *self.counters.entry(what).or_default() += 1;
    }

    fn v1_frame(input: &mut Vec<u8>, frame: &SetpointFrame) {
        let mut out = [0_u8; SETPOINT_LEN];
        input.clear();
        input.push(V1_CHANNEL);
        match encode_setpoint_v1(frame, &mut out) {
            Ok(()) => input.extend_from_slice(&out),
            // Frames built here are always encodable; a refusal leaves a short input.
            Err(_) => input.extend_from_slice(&out[..8]),
        }
    }

    fn random_frame(rng: &mut ChaCha8Rng) -> SetpointFrame {
        let mut units = [0_i32; 6];
        let count = rng.gen_range(1..=6);
        for u in units.iter_mut().take(count) {
            *u = if rng.gen_bool(0.8) {
                rng.gen_range(-1_000..=36_000)
            } else {
                rng.gen()
            };
        }
        let mode = SetpointMode::from_code(rng.gen_range(0..5)).unwrap_or(SetpointMode::Active);
        frame_of(mode, rng.gen(), rng.gen(), count, &units)
    }

    /// Set one field of a v1 datagram (after the channel byte) to an edge value.
    fn field(&self, rng: &mut ChaCha8Rng, d: &mut [u8]) -> &'static str {
        match rng.gen_range(0..10) {
            0 => {
                let word = if rng.gen_bool(0.5) {
                    rng.gen_range(0..=8)
                } else {
                    bytes::word16(rng)
                };
                put_u16(d, 6, word);
                "field-mode"
            }
            1 => {
                let count = [0_u16, 1, 2, 4, 5, 6, 7, 0xFF, 0xFFFF][rng.gen_range(0..9)];
                put_u16(d, 20, count);
                "field-actuator-count"
            }
            2 => {
                let slot = rng.gen_range(0..6);
                let units: i32 =
                    [i32::MIN, i32::MAX, -1, 0, 35_001, 36_000, 17_600][rng.gen_range(0..7)];
                put_u32(d, 24 + 4 * slot, units as u32);
                "field-stroke"
            }
            3 => {
                let last = self.stream.t_origin_ns;
                let origin = [
                    0,
                    u64::MAX,
                    last,
                    last.wrapping_sub(5_000_000),
                    last.wrapping_add(1),
                ][rng.gen_range(0..5)];
                put_u64(d, 12, origin);
                "field-origin-time"
            }
            4 => {
                let last = self.stream.sequence;
                let sequence = [
                    last,
                    last.wrapping_sub(3),
                    last.wrapping_add(1000),
                    0,
                    u32::MAX,
                ][rng.gen_range(0..5)];
                put_u32(d, 8, sequence);
                "field-sequence"
            }
            5 => {
                put_u16(d, 22, bytes::word16(rng).max(1));
                "field-reserved"
            }
            6 => {
                put_u32(d, 24 + 4 * rng.gen_range(3..6), bytes::word32(rng).max(1));
                "field-unused-slot"
            }
            7 => {
                put_u16(d, 4, bytes::word16(rng));
                "field-version"
            }
            8 => {
                let magic: [&[u8; 4]; 3] = [b"EFDT", b"efds", b"SDFE"];
                if let Some(slot) = d.get_mut(0..4) {
                    slot.copy_from_slice(magic[rng.gen_range(0..magic.len())]);
                }
                "field-magic"
            }
            _ => {
                put_u32(d, CRC_COVERS, bytes::word32(rng));
                "field-crc"
            }
        }
    }

    fn generate_v1(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        match rng.gen_range(0..10) {
            0 => {
                bytes::random_bytes(rng, input, SETPOINT_LEN, 128);
                input.insert(0, V1_CHANNEL);
                "v1-random-bytes"
            }
            1..=3 => {
                let frame = self.stream.next(rng);
                Self::v1_frame(input, &frame);
                "v1-stream"
            }
            4 => {
                let frame = Self::random_frame(rng);
                Self::v1_frame(input, &frame);
                "v1-valid-random"
            }
            5 => {
                let frame = self.stream.next(rng);
                Self::v1_frame(input, &frame);
                let mut datagram = input.split_off(1);
                bytes::mutate(rng, &mut datagram);
                input.extend_from_slice(&datagram);
                "v1-mutated"
            }
            6 | 7 => {
                let frame = self.stream.next(rng);
                Self::v1_frame(input, &frame);
                let mut datagram = input.split_off(1);
                bytes::mutate(rng, &mut datagram);
                if datagram.len() >= SETPOINT_LEN && rng.gen_bool(0.5) {
                    datagram.truncate(SETPOINT_LEN);
                }
                reseal(&mut datagram);
                input.extend_from_slice(&datagram);
                "v1-mutated-resealed"
            }
            _ => {
                let frame = self.stream.next(rng);
                Self::v1_frame(input, &frame);
                let mut datagram = input.split_off(1);
                let name = self.field(rng, &mut datagram);
                if name != "field-crc" && rng.gen_bool(0.8) {
                    reseal(&mut datagram);
                }
                input.extend_from_slice(&datagram);
                name
            }
        }
    }

    fn generate_bare(rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        let count = if rng.gen_bool(0.8) {
            rng.gen_range(1..=6)
        } else {
            [0_usize, 7][rng.gen_range(0..2)]
        };
        // Any byte but 'V' (86, ≡ 6 mod 8) with this remainder mod 8.
        let mut channel = (count as u8) + 8 * rng.gen_range(1..=20);
        if channel == V1_CHANNEL {
            channel += 8;
        }
        input.clear();
        let strategy = match rng.gen_range(0..3) {
            0 => {
                bytes::random_bytes(rng, input, 4 * count, 32);
                "bare-random-bytes"
            }
            _ => {
                let strokes: Vec<f64> = (0..count.clamp(1, 6))
                    .map(|_| f64::from(rng.gen_range(-1_000..=36_000)) / UNITS_PER_M)
                    .collect();
                let mut out = [0_u8; BARE_MAX_LEN];
                let len = encode_bare(&strokes, &mut out).unwrap_or(0);
                input.extend_from_slice(&out[..len]);
                if rng.gen_bool(0.5) {
                    bytes::mutate(rng, input);
                    "bare-mutated"
                } else {
                    "bare-valid"
                }
            }
        };
        input.insert(0, channel);
        strategy
    }

    fn check_v1(&mut self, datagram: &[u8]) -> Verdict {
        let expected = expected_v1(datagram);
        let decoded = decode_setpoint_v1(datagram);
        let verdict = match (&decoded, expected) {
            (Ok(setpoint), None) => match check_v1_fields(datagram, setpoint) {
                Ok(()) => Verdict::Accepted,
                Err(detail) => Verdict::Broken {
                    invariant: "v1-fields-and-re-encoding",
                    detail,
                },
            },
            (Err(kind), Some(want)) if *kind == want => Verdict::Refused(v1_kind(*kind)),
            (got, want) => Verdict::Broken {
                invariant: "v1-oracle-agrees",
                detail: format!("decoded {got:?}, expected error {want:?}"),
            },
        };
        let disposition = self.judge_v1.on_datagram(datagram);
        let judged_as_decoded = match (&decoded, disposition) {
            (Err(kind), Disposition::Malformed(judged)) => *kind == judged,
            (Ok(_), Disposition::Accepted) => {
                self.count("judge-v1-accepted");
                true
            }
            (Ok(_), Disposition::Dropped) => {
                self.count("judge-v1-dropped");
                true
            }
            _ => false,
        };
        if !judged_as_decoded {
            return Verdict::Broken {
                invariant: "judge-agrees-with-decoder",
                detail: format!("decoded {decoded:?}, judged {disposition:?}"),
            };
        }
        if let Err(detail) = step_and_check_status(&mut self.judge_v1) {
            return Verdict::Broken {
                invariant: "judge-status-decodes",
                detail,
            };
        }
        verdict
    }

    fn check_bare(&mut self, datagram: &[u8], count: usize) -> Verdict {
        let valid = (1..=6).contains(&count) && datagram.len() == 4 * count;
        let verdict = match decode_bare(datagram, count) {
            Ok(setpoint) if valid => match check_bare_fields(datagram, count, &setpoint) {
                Ok(()) => Verdict::Accepted,
                Err(detail) => Verdict::Broken {
                    invariant: "bare-fields-and-re-encoding",
                    detail,
                },
            },
            Err(Malformed::Size) if !valid => Verdict::Refused("bare-size"),
            other => Verdict::Broken {
                invariant: "bare-oracle-agrees",
                detail: format!(
                    "{count} actuators, {} bytes: decoded {other:?}",
                    datagram.len()
                ),
            },
        };
        // The bare judge runs the rig's 3 actuators, whatever the input's count.
        let rig_valid = datagram.len() == 12;
        let disposition = self.judge_bare.on_datagram(datagram);
        let agrees = match disposition {
            Disposition::Malformed(Malformed::Size) => !rig_valid,
            Disposition::Malformed(_) => false,
            Disposition::Accepted | Disposition::Dropped => rig_valid,
        };
        if !agrees {
            return Verdict::Broken {
                invariant: "judge-agrees-with-decoder",
                detail: format!("bare, {} bytes, judged {disposition:?}", datagram.len()),
            };
        }
        if rig_valid {
            self.count("judge-bare-judged");
        }
        if let Err(detail) = step_and_check_status(&mut self.judge_bare) {
            return Verdict::Broken {
                invariant: "judge-status-decodes",
                detail,
            };
        }
        verdict
    }
}

fn v1_kind(kind: Malformed) -> &'static str {
    match kind {
        Malformed::Size => "v1-size",
        Malformed::Magic => "v1-magic",
        Malformed::Version => "v1-version",
        Malformed::Crc => "v1-crc",
        Malformed::Mode => "v1-mode",
    }
}

/// The expected refusal of a v1 datagram, from the protocol document.
fn expected_v1(d: &[u8]) -> Option<Malformed> {
    if d.len() != SETPOINT_LEN {
        return Some(Malformed::Size);
    }
    if &d[..4] != b"EFDS" {
        return Some(Malformed::Magic);
    }
    if u16_at(d, 4) != 1 {
        return Some(Malformed::Version);
    }
    if crc32(&d[..CRC_COVERS]) != u32_at(d, CRC_COVERS) {
        return Some(Malformed::Crc);
    }
    // 0 hold, 1 active, 2 park, 3 e-stop, 4 reset (docs/plc-protocol.md, the v1 table).
    if u16_at(d, 6) > 4 {
        return Some(Malformed::Mode);
    }
    None
}

fn check_v1_fields(d: &[u8], s: &Setpoint) -> Result<(), String> {
    let count = u16_at(d, 20);
    let units: [i32; 6] = std::array::from_fn(|slot| u32_at(d, 24 + 4 * slot) as i32);
    let used = usize::from(count).min(6);
    let reserved_nonzero = u16_at(d, 22) != 0 || units.iter().skip(used).any(|u| *u != 0);
    if u32::from(s.mode.word()) != u32::from(u16_at(d, 6))
        || s.sequence != Some(u32_at(d, 8))
        || s.t_origin_ns != Some(u64_at(d, 12))
        || s.actuator_count != count
        || s.stroke_units != units
        || s.reserved_nonzero != reserved_nonzero
    {
        return Err(format!("{s:?} does not match the bytes {d:02x?}"));
    }
    let mode = SetpointMode::from_code(u32::from(s.mode.word()))
        .ok_or_else(|| format!("mode word {} has no SetpointMode", s.mode.word()))?;
    let frame = frame_of(
        mode,
        u32_at(d, 8),
        u64_at(d, 12),
        usize::from(count),
        &units,
    );
    let mut again = [0_u8; SETPOINT_LEN];
    match encode_setpoint_v1(&frame, &mut again) {
        Ok(()) => {
            let mut canonical = [0_u8; SETPOINT_LEN];
            canonical.copy_from_slice(d);
            put_u16(&mut canonical, 22, 0);
            for slot in used..6 {
                put_u32(&mut canonical, 24 + 4 * slot, 0);
            }
            // The decoder's own CRC, the table one, for the canonical form.
            let crc = efds_plc_sim::wire::crc32_ieee(&canonical[..CRC_COVERS]);
            put_u32(&mut canonical, CRC_COVERS, crc);
            if again != canonical {
                return Err(format!(
                    "re-encoded {again:02x?} differs from the canonical input {canonical:02x?}"
                ));
            }
        }
        Err(EncodeError::ActuatorCount { count: refused }) if !(1..=6).contains(&count) => {
            if refused != usize::from(count) {
                return Err(format!("count {count} refused as {refused}"));
            }
        }
        Err(err) => return Err(format!("plc-udp refuses to re-encode {frame:?}: {err}")),
    }
    Ok(())
}

fn check_bare_fields(d: &[u8], count: usize, s: &Setpoint) -> Result<(), String> {
    let units: Vec<i32> = (0..count).map(|slot| u32_at(d, 4 * slot) as i32).collect();
    if s.mode != Mode::Active
        || s.sequence.is_some()
        || s.t_origin_ns.is_some()
        || usize::from(s.actuator_count) != count
        || s.stroke_units[..count] != units[..]
        || s.stroke_units[count..].iter().any(|u| *u != 0)
    {
        return Err(format!("{s:?} does not match the bytes {d:02x?}"));
    }
    let strokes: Vec<f64> = units.iter().map(|u| f64::from(*u) / UNITS_PER_M).collect();
    let mut again = [0_u8; BARE_MAX_LEN];
    match encode_bare(&strokes, &mut again) {
        Ok(len) if again.get(..len) == Some(d) => Ok(()),
        other => Err(format!(
            "re-encoded {other:?} {:02x?} differs from {d:02x?}",
            &again
        )),
    }
}

/// One 1 ms step of the judge; a status datagram it sends must decode in plc-udp with
/// the judge's state and last accepted sequence.
fn step_and_check_status(judge: &mut PlcSim) -> Result<(), String> {
    if !judge.step() {
        return Ok(());
    }
    let mut status = [0_u8; STATUS_LEN];
    judge.encode_status(&mut status);
    let frame =
        decode_status_v1(&status).map_err(|e| format!("plc-sim's status {status:02x?}: {e}"))?;
    let expected = judge.status();
    if frame.state.code() != u32::from(expected.state.word())
        || frame.last_accepted_sequence != expected.last_accepted_sequence
        || frame.fault_bits != expected.fault_bits
    {
        return Err(format!("status {expected:?} decoded as {frame:?}"));
    }
    Ok(())
}

impl FuzzTarget for SetpointTarget {
    const NAME: &'static str = "setpoint";
    const STREAM: u64 = 2;

    fn generate(&mut self, rng: &mut ChaCha8Rng, input: &mut Vec<u8>) -> &'static str {
        if rng.gen_ratio(3, 4) {
            self.generate_v1(rng, input)
        } else {
            Self::generate_bare(rng, input)
        }
    }

    fn check(&mut self, input: &[u8]) -> Verdict {
        match input.split_first() {
            None => self.check_v1(input),
            Some((&V1_CHANNEL, datagram)) => self.check_v1(datagram),
            Some((&channel, datagram)) => self.check_bare(datagram, usize::from(channel % 8)),
        }
    }

    fn recover(&mut self) {
        self.judge_v1 = self.fresh_judges.0.clone();
        self.judge_bare = self.fresh_judges.1.clone();
    }

    fn extra(&self) -> BTreeMap<String, u64> {
        let mut extra: BTreeMap<String, u64> = self
            .counters
            .iter()
            .map(|(k, v)| ((*k).to_string(), *v))
            .collect();
        for (name, judge) in [("v1", &self.judge_v1), ("bare", &self.judge_bare)] {
            for kind in ViolationKind::ALL {
                let n = judge.violations(kind);
                if n > 0 {
                    extra.insert(format!("judge-{name}-violation-{}", kind.name()), n);
                }
            }
            extra.insert(format!("judge-{name}-comm-timeouts"), judge.comm_timeouts());
        }
        extra
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_stream_is_accepted_by_decoder_and_judge() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut target = SetpointTarget::new().unwrap();
        let mut input = Vec::new();
        for _ in 0..500 {
            let frame = target.stream.next(&mut rng);
            SetpointTarget::v1_frame(&mut input, &frame);
            assert_eq!(target.check(&input), Verdict::Accepted);
        }
        assert!(target.counters["judge-v1-accepted"] > 400);
        // A broken CRC, a bare datagram of 7 actuators.
        let last = input.len() - 1;
        input[last] ^= 1;
        assert_eq!(target.check(&input), Verdict::Refused("v1-crc"));
        assert_eq!(
            target.check(&[7 + 8, 0, 0, 0, 0]),
            Verdict::Refused("bare-size")
        );
    }
}
