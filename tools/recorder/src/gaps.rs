//! Samples a subscriber missed: every publisher numbers its samples +1 from 1, so a jump
//! in the sequence of one publisher is that many samples lost (a subscriber buffer that
//! overflowed while the recorder was not polling). A new publisher (a restarted process)
//! has a new id and starts its own count; a sequence that goes back (a publisher that
//! re-numbered) starts the count again and is counted apart.

use std::collections::HashMap;

/// The missed-sample count of one channel.
#[derive(Debug, Clone, Default)]
pub struct SequenceGaps {
    last: HashMap<u128, u32>,
    /// Samples missed (sequence jumps), summed over the publishers.
    pub missed: u64,
    /// Sequences that did not advance (repeated or back), per publisher event.
    pub out_of_order: u64,
    /// Samples seen.
    pub received: u64,
}

impl SequenceGaps {
    /// Count one received sample of `publisher` with `sequence`; returns the samples
    /// missed just before it.
    pub fn observe(&mut self, publisher: u128, sequence: u32) -> u64 {
        self.received += 1;
        let missed = match self.last.insert(publisher, sequence) {
            None => 0,
            Some(last) if sequence > last => u64::from(sequence - last - 1),
            Some(_) => {
                self.out_of_order += 1;
                0
            }
        };
        self.missed += missed;
        missed
    }

    /// Publishers seen.
    pub fn publishers(&self) -> usize {
        self.last.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_jump_counts_the_samples_in_between_per_publisher() {
        let mut gaps = SequenceGaps::default();
        // The first sample of a publisher seen late (history, or the recorder joined
        // late) is no gap.
        assert_eq!(gaps.observe(7, 41), 0);
        assert_eq!(gaps.observe(7, 42), 0);
        assert_eq!(gaps.observe(7, 46), 3);
        // A second publisher (a fault publisher, a restarted stage) counts on its own.
        assert_eq!(gaps.observe(9, 1), 0);
        assert_eq!(gaps.observe(9, 3), 1);
        assert_eq!(gaps.observe(7, 47), 0);
        assert_eq!((gaps.missed, gaps.received, gaps.publishers()), (4, 6, 2));
    }

    #[test]
    fn a_sequence_that_does_not_advance_is_out_of_order_not_missed() {
        let mut gaps = SequenceGaps::default();
        gaps.observe(1, 10);
        assert_eq!(gaps.observe(1, 10), 0);
        assert_eq!(gaps.observe(1, 3), 0);
        assert_eq!(gaps.observe(1, 5), 1);
        assert_eq!((gaps.missed, gaps.out_of_order), (1, 2));
    }
}
