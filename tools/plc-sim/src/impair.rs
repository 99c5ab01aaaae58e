//! Link impairments for fault-injection tests (`[plc_sim.impairments]`): loss, one-bit
//! corruption, duplication, reordering and delay of the incoming datagrams, loss of the
//! outgoing status datagrams, and malformed status datagrams sent to the host.
//!
//! The impairer sits between the socket and [`crate::PlcSim`]: every datagram received
//! goes through [`Impairer::on_receive`], which delivers it (now, later, twice, changed)
//! or loses it; [`Impairer::release`] delivers the ones that have become due. Everything
//! acts only inside the window that opens `from_s` after the first datagram and lasts
//! `duration_s`; outside it every datagram passes at once, unchanged. Clock-free like the
//! simulator: time is the simulation step the shell passes in. The delay queue is
//! allocated once in [`Impairer::new`]; nothing allocates afterwards.

use efds_config::plc_sim::ImpairmentParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::sim::STEP_NS;
use crate::wire::STATUS_LEN;

/// The largest datagram the impairer holds back; longer ones pass unimpaired (no EFDS
/// datagram is longer than 52 bytes).
pub const HELD_DATAGRAM_LEN: usize = 64;
/// Datagrams the delay queue holds (200 ms at one datagram per millisecond, twice over
/// for duplicates, plus room); when it is full the oldest is delivered early.
const QUEUE_CAPACITY: usize = 512;

/// What the impairer did, for the report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ImpairmentCounts {
    /// Incoming datagrams seen while the window was open.
    pub impaired_window_datagrams: u64,
    /// Incoming datagrams lost.
    pub lost: u64,
    /// Incoming datagrams delivered with one bit flipped (each copy of a duplicate counts).
    pub corrupted: u64,
    /// Incoming datagrams delivered a second time.
    pub duplicated: u64,
    /// Incoming datagrams held back behind the next one.
    pub reordered: u64,
    /// Incoming datagrams delivered later than received (by `delay_ms` or reordering).
    pub delayed: u64,
    /// Held datagrams delivered early because the queue was full.
    pub queue_overflows: u64,
    /// Status datagrams not sent.
    pub status_lost: u64,
    /// Malformed status datagrams sent to the host.
    pub garbage_status_sent: u64,
}

#[derive(Debug, Clone, Copy)]
struct Held {
    due_step: u64,
    /// Arrival order, so that datagrams due in the same step keep their order.
    order: u64,
    len: usize,
    bytes: [u8; HELD_DATAGRAM_LEN],
}

/// The impairments of one run.
#[derive(Debug, Clone)]
pub struct Impairer {
    params: ImpairmentParams,
    rng: ChaCha8Rng,
    /// Window in steps after the first datagram: `[from, until)`.
    from_steps: u64,
    until_steps: u64,
    delay_steps: u64,
    garbage_period_steps: u64,
    first_datagram_step: Option<u64>,
    queue: Vec<Option<Held>>,
    queued: usize,
    next_order: u64,
    /// A datagram held back for reordering waits for the next arrival.
    reorder_pending: bool,
    garbage_turn: u8,
    counts: ImpairmentCounts,
}

impl Impairer {
    /// An impairer for validated parameters.
    pub fn new(params: &ImpairmentParams) -> Self {
        let steps_of_s = |s: f64| (s * 1e9 / STEP_NS as f64).round() as u64;
        let steps_of_ms = |ms: u32| (u64::from(ms) * 1_000_000).div_ceil(STEP_NS);
        let from_steps = steps_of_s(params.from_s);
        Self {
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            from_steps,
            until_steps: from_steps + steps_of_s(params.duration_s),
            delay_steps: steps_of_ms(params.delay_ms),
            garbage_period_steps: steps_of_ms(params.garbage_status_period_ms),
            first_datagram_step: None,
            queue: vec![None; QUEUE_CAPACITY],
            queued: 0,
            next_order: 0,
            reorder_pending: false,
            garbage_turn: 0,
            counts: ImpairmentCounts::default(),
            params: params.clone(),
        }
    }

    /// What was done so far.
    pub fn counts(&self) -> ImpairmentCounts {
        self.counts
    }

    /// True while the window is open at `step`.
    pub fn active(&self, step: u64) -> bool {
        self.first_datagram_step.is_some_and(|first| {
            let since = step.saturating_sub(first);
            since >= self.from_steps && since < self.until_steps
        })
    }

    /// A datagram received at `step`: delivered through `deliver` now, held for later,
    /// or lost.
    pub fn on_receive(&mut self, step: u64, datagram: &[u8], mut deliver: impl FnMut(&[u8])) {
        self.first_datagram_step.get_or_insert(step);
        if !self.active(step) || datagram.len() > HELD_DATAGRAM_LEN {
            self.flush(&mut deliver);
            deliver(datagram);
            return;
        }
        self.counts.impaired_window_datagrams += 1;
        let p = &self.params;
        let (loss, corrupt, duplicate, reorder) = (
            p.loss_ratio,
            p.corrupt_ratio,
            p.duplicate_ratio,
            p.reorder_ratio,
        );
        if self.rng.gen_bool(loss) {
            self.counts.lost += 1;
            return;
        }
        let copies = if self.rng.gen_bool(duplicate) {
            self.counts.duplicated += 1;
            2
        } else {
            1
        };
        let mut bytes = [0_u8; HELD_DATAGRAM_LEN];
        let len = datagram.len();
        bytes[..len].copy_from_slice(datagram);
        if len > 0 && self.rng.gen_bool(corrupt) {
            let bit = self.rng.gen_range(0..len * 8);
            bytes[bit / 8] ^= 1 << (bit % 8);
            // Counted per copy delivered: each one is a malformed datagram at the PLC.
            self.counts.corrupted += copies;
        }
        // A datagram held back for reordering is released with the next arrival: it
        // waits one step longer than anything that arrives after it.
        let mut due_step = step + self.delay_steps;
        if self.reorder_pending {
            self.reorder_pending = false;
            self.release_reordered(due_step);
        }
        let reorder = self.rng.gen_bool(reorder);
        if reorder {
            self.counts.reordered += 1;
            self.reorder_pending = true;
            due_step = u64::MAX;
        }
        if due_step > step {
            self.counts.delayed += 1;
        }
        for _ in 0..copies {
            if due_step == step && self.queued == 0 && !reorder {
                deliver(&bytes[..len]);
            } else {
                self.hold(due_step, &bytes[..len], &mut deliver);
            }
        }
    }

    /// Deliver every held datagram that is due at `step`, in order; past the window,
    /// everything held.
    pub fn release(&mut self, step: u64, mut deliver: impl FnMut(&[u8])) {
        if self.queued == 0 {
            return;
        }
        if !self.active(step) {
            self.flush(&mut deliver);
            return;
        }
        while let Some(index) = self.next_due(step) {
            self.deliver_slot(index, &mut deliver);
        }
    }

    /// Whether the status datagram due at `step` is sent (false: lost).
    pub fn pass_status(&mut self, step: u64) -> bool {
        if self.active(step) && self.rng.gen_bool(self.params.status_loss_ratio) {
            self.counts.status_lost += 1;
            return false;
        }
        true
    }

    /// Whether a malformed status datagram is due at `step`.
    pub fn garbage_due(&self, step: u64) -> bool {
        let first = self.first_datagram_step.unwrap_or(0);
        self.garbage_period_steps != 0
            && self.active(step)
            && step
                .saturating_sub(first)
                .is_multiple_of(self.garbage_period_steps)
    }

    /// A malformed status datagram to send at `step`, if one is due: built from the
    /// current `status` (claiming a PLC fault, which the host must never believe), in
    /// turn too short, with a wrong magic, a wrong version, a wrong CRC. Returns the
    /// length to send from `out`.
    pub fn garbage_status(
        &mut self,
        step: u64,
        status: &[u8; STATUS_LEN],
        out: &mut [u8; STATUS_LEN],
    ) -> Option<usize> {
        if !self.garbage_due(step) {
            return None;
        }
        *out = *status;
        // State word: fault (4).
        out[6..8].copy_from_slice(&4_u16.to_le_bytes());
        let reseal = |out: &mut [u8; STATUS_LEN]| {
            let crc = crate::wire::crc32_ieee(&out[..STATUS_LEN - 4]);
            out[STATUS_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        };
        let turn = self.garbage_turn;
        self.garbage_turn = (turn + 1) % 4;
        self.counts.garbage_status_sent += 1;
        match turn {
            0 => {
                reseal(out);
                Some(STATUS_LEN - 1)
            }
            1 => {
                out[0] ^= 0xFF;
                reseal(out);
                Some(STATUS_LEN)
            }
            2 => {
                out[4..6].copy_from_slice(&2_u16.to_le_bytes());
                reseal(out);
                Some(STATUS_LEN)
            }
            _ => {
                // The fault state with the CRC of the real status: the CRC does not match.
                Some(STATUS_LEN)
            }
        }
    }

    fn hold(&mut self, due_step: u64, datagram: &[u8], deliver: &mut impl FnMut(&[u8])) {
        if self.queued == self.queue.len() {
            // Full: the oldest goes now, so that the queue never loses what the link
            // did not mean to lose.
            if let Some(index) = self.oldest() {
                self.counts.queue_overflows += 1;
                self.deliver_slot(index, deliver);
            }
        }
        let order = self.next_order;
        self.next_order += 1;
        let mut bytes = [0_u8; HELD_DATAGRAM_LEN];
        bytes[..datagram.len()].copy_from_slice(datagram);
        if let Some(slot) = self.queue.iter_mut().find(|slot| slot.is_none()) {
            *slot = Some(Held {
                due_step,
                order,
                len: datagram.len(),
                bytes,
            });
            self.queued += 1;
        }
    }

    /// The held-back datagram (due never) becomes due one step after `after_step`.
    fn release_reordered(&mut self, after_step: u64) {
        for held in self.queue.iter_mut().flatten() {
            if held.due_step == u64::MAX {
                held.due_step = after_step + 1;
            }
        }
    }

    fn next_due(&self, step: u64) -> Option<usize> {
        self.earliest(|held| held.due_step <= step)
    }

    fn oldest(&self) -> Option<usize> {
        self.earliest(|_| true)
    }

    /// The index of the held datagram first in (due step, arrival) order among those
    /// `eligible`.
    fn earliest(&self, eligible: impl Fn(&Held) -> bool) -> Option<usize> {
        self.queue
            .iter()
            .enumerate()
            .filter_map(|(index, slot)| slot.as_ref().map(|held| (index, held)))
            .filter(|(_, held)| eligible(held))
            .min_by_key(|(_, held)| (held.due_step, held.order))
            .map(|(index, _)| index)
    }

    fn deliver_slot(&mut self, index: usize, deliver: &mut impl FnMut(&[u8])) {
        if let Some(held) = self.queue.get_mut(index).and_then(Option::take) {
            self.queued -= 1;
            deliver(&held.bytes[..held.len]);
        }
    }

    fn flush(&mut self, deliver: &mut impl FnMut(&[u8])) {
        self.reorder_pending = false;
        while let Some(index) = self.oldest_by_due() {
            self.deliver_slot(index, deliver);
        }
    }

    fn oldest_by_due(&self) -> Option<usize> {
        if self.queued == 0 {
            None
        } else {
            self.oldest()
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn params(edit: impl FnOnce(&mut ImpairmentParams)) -> ImpairmentParams {
        let mut p = ImpairmentParams {
            duration_s: 10.0,
            ..ImpairmentParams::default()
        };
        edit(&mut p);
        p.validate().unwrap();
        p
    }

    /// Feed datagrams carrying their index (u32) one per step for `count` steps, then run
    /// past the window; returns the delivered indices (u32::MAX for a changed datagram).
    fn run(p: &ImpairmentParams, count: u32) -> (Vec<u32>, ImpairmentCounts) {
        let mut impairer = Impairer::new(p);
        let mut delivered = Vec::new();
        let mut push = |bytes: &[u8]| {
            let value = u32::from_le_bytes(bytes[..4].try_into().unwrap());
            let check = u32::from_le_bytes(bytes[4..8].try_into().unwrap());
            delivered.push(if check == !value { value } else { u32::MAX });
        };
        for step in 0..u64::from(count) {
            impairer.release(step, &mut push);
            let index = step as u32;
            let mut datagram = [0_u8; 8];
            datagram[..4].copy_from_slice(&index.to_le_bytes());
            datagram[4..].copy_from_slice(&(!index).to_le_bytes());
            impairer.on_receive(step, &datagram, &mut push);
        }
        impairer.release(u64::MAX / 2, &mut push);
        (delivered, impairer.counts())
    }

    #[test]
    fn no_window_no_change() {
        let (delivered, counts) = run(&ImpairmentParams::default(), 100);
        assert_eq!(delivered, (0..100).collect::<Vec<_>>());
        assert_eq!(counts, ImpairmentCounts::default());
    }

    #[test]
    fn loss_removes_about_the_ratio_and_nothing_else() {
        let p = params(|p| p.loss_ratio = 0.2);
        let (delivered, counts) = run(&p, 10_000);
        assert_eq!(delivered.len() as u64 + counts.lost, 10_000);
        // Binomial(10000, 0.2): σ = 40; 5σ either side.
        assert!((1800..=2200).contains(&counts.lost), "{counts:?}");
        assert!(delivered.windows(2).all(|w| w[0] < w[1]), "order kept");
    }

    #[test]
    fn corruption_flips_one_bit_of_the_chosen_datagrams() {
        let p = params(|p| p.corrupt_ratio = 0.1);
        let (delivered, counts) = run(&p, 5_000);
        let changed = delivered.iter().filter(|v| **v == u32::MAX).count() as u64;
        assert_eq!(delivered.len(), 5_000);
        assert_eq!(changed, counts.corrupted);
        assert!((350..=650).contains(&changed), "{counts:?}");
    }

    #[test]
    fn duplicates_follow_their_original() {
        let p = params(|p| p.duplicate_ratio = 0.1);
        let (delivered, counts) = run(&p, 2_000);
        assert_eq!(delivered.len() as u64, 2_000 + counts.duplicated);
        let repeats = delivered.windows(2).filter(|w| w[0] == w[1]).count() as u64;
        assert_eq!(repeats, counts.duplicated);
    }

    #[test]
    fn a_reordered_datagram_comes_right_after_the_next_one() {
        let p = params(|p| p.reorder_ratio = 0.1);
        let (delivered, counts) = run(&p, 2_000);
        assert_eq!(delivered.len(), 2_000, "none lost");
        let steps_back = delivered.windows(2).filter(|w| w[1] < w[0]).count() as u64;
        assert!(counts.reordered > 100, "{counts:?}");
        // Each held one comes after one or more later datagrams (runs of reorders chain).
        assert!((1..=counts.reordered).contains(&steps_back), "{steps_back}");
        let mut sorted = delivered.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..2_000).collect::<Vec<_>>());
    }

    #[test]
    fn delay_shifts_every_datagram_by_whole_steps() {
        let p = params(|p| p.delay_ms = 7);
        let mut impairer = Impairer::new(&p);
        let mut arrivals = Vec::new();
        for step in 0..50_u64 {
            let mut got = Vec::new();
            impairer.release(step, |b| got.push(b[0]));
            arrivals.extend(got.into_iter().map(|b| (u64::from(b), step)));
            impairer.on_receive(step, &[step as u8], |b| {
                arrivals.push((u64::from(b[0]), step))
            });
        }
        assert_eq!(arrivals.len(), 43);
        assert!(
            arrivals.iter().all(|(sent, at)| at - sent == 7),
            "{arrivals:?}"
        );
    }

    #[test]
    fn the_window_opens_after_the_first_datagram_and_closes_again() {
        let p = params(|p| {
            p.from_s = 0.010;
            p.duration_s = 0.020;
            p.loss_ratio = 1.0;
            p.status_loss_ratio = 1.0;
        });
        let mut impairer = Impairer::new(&p);
        let mut delivered = Vec::new();
        let mut status_sent = 0;
        for step in 100..200_u64 {
            impairer.on_receive(step, &[0], |_| delivered.push(step));
            if impairer.pass_status(step) {
                status_sent += 1;
            }
        }
        // First datagram at step 100: window [110, 130).
        assert_eq!(delivered.len(), 80);
        assert!(!delivered.contains(&110) && !delivered.contains(&129));
        assert!(delivered.contains(&109) && delivered.contains(&130));
        assert_eq!(status_sent, 80);
        assert_eq!(impairer.counts().lost, 20);
        assert_eq!(impairer.counts().status_lost, 20);
    }

    #[test]
    fn garbage_status_is_each_kind_in_turn() {
        let p = params(|p| p.garbage_status_period_ms = 5);
        let mut impairer = Impairer::new(&p);
        impairer.on_receive(0, &[0], |_| {});
        let mut status = [0_u8; STATUS_LEN];
        crate::wire::encode_status(
            &crate::wire::Status {
                state: crate::wire::State::Active,
                last_accepted_sequence: 7,
                fault_bits: 0,
                actual_stroke_m: [0.175; 6],
                status_sequence: 3,
            },
            &mut status,
        );
        let mut out = [0_u8; STATUS_LEN];
        let mut sent = Vec::new();
        for step in 0..20 {
            if let Some(len) = impairer.garbage_status(step, &status, &mut out) {
                let crc_ok = crate::wire::crc32_ieee(&out[..44])
                    == u32::from_le_bytes(out[44..48].try_into().unwrap());
                sent.push((
                    step,
                    len,
                    out[0],
                    u16::from_le_bytes([out[4], out[5]]),
                    crc_ok,
                ));
            }
        }
        assert_eq!(
            sent,
            vec![
                (0, 47, b'E', 1, true),
                (5, 48, b'E' ^ 0xFF, 1, true),
                (10, 48, b'E', 2, true),
                (15, 48, b'E', 1, false),
            ]
        );
        assert_eq!(impairer.counts().garbage_status_sent, 4);
    }
}
