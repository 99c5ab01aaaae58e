//! The ring of the latest accepted active setpoints the speed and acceleration checks use.

use super::*;

/// A fixed-capacity ring of the latest accepted active setpoints, for the speed and
/// acceleration checks.
#[derive(Debug, Clone)]
pub(crate) struct History {
    samples: Vec<Sample>,
    newest: usize,
    len: usize,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sample {
    /// Judge time (origin or nominal), ns; only differences matter.
    pub(crate) t_ns: u64,
    pub(crate) sequence: Option<u32>,
    pub(crate) t_origin_ns: Option<u64>,
    pub(crate) stroke_m: [f64; SLOTS],
    /// (roll, pitch) the strokes make, rad, when the judge knows the mechanism.
    pub(crate) tilt_rad: Option<(f64, f64)>,
    /// The simulation step the datagram arrived in (its kernel receive stamp's step).
    pub(crate) step: u64,
}

impl History {
    pub(crate) fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: vec![Sample::default(); capacity.max(1)],
            newest: 0,
            len: 0,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    pub(crate) fn push(&mut self, sample: Sample) {
        let capacity = self.samples.len();
        self.newest = (self.newest + 1) % capacity;
        if let Some(slot) = self.samples.get_mut(self.newest) {
            *slot = sample;
        }
        self.len = (self.len + 1).min(capacity);
    }

    /// The sample `age` pushes ago (0 = newest), if held.
    pub(crate) fn back(&self, age: usize) -> Option<&Sample> {
        let capacity = self.samples.len();
        if age >= self.len {
            return None;
        }
        self.samples.get((self.newest + capacity - age) % capacity)
    }
}
