//! Loop-time and lateness statistics that never allocate while recording.

use hdrhistogram::Histogram;

/// Highest value a histogram tracks, ns (values above are clamped to it and counted).
const MAX_TRACKED_NS: u64 = 10_000_000_000;

/// A latency histogram in nanoseconds, 3 significant digits, allocated once.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    histogram: Histogram<u64>,
}

impl LatencyHistogram {
    /// A histogram from 1 ns to 10 s, allocated now, never again.
    pub fn new() -> Result<Self, hdrhistogram::CreationError> {
        Ok(Self {
            histogram: Histogram::new_with_bounds(1, MAX_TRACKED_NS, 3)?,
        })
    }

    /// Record one value (clamped into the tracked range; never allocates).
    pub fn record_ns(&mut self, value_ns: u64) {
        self.histogram
            .saturating_record(value_ns.clamp(1, MAX_TRACKED_NS));
    }

    /// The value at a quantile (0..1), ns; 0 when empty.
    pub fn quantile_ns(&self, quantile: f64) -> u64 {
        if self.histogram.is_empty() {
            0
        } else {
            self.histogram.value_at_quantile(quantile)
        }
    }

    /// The maximum, ns; 0 when empty.
    pub fn max_ns(&self) -> u64 {
        self.histogram.max()
    }

    /// Number of recorded values.
    pub fn len(&self) -> u64 {
        self.histogram.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.histogram.is_empty()
    }

    /// Forget everything recorded (keeps the allocation).
    pub fn reset(&mut self) {
        self.histogram.reset();
    }
}

/// The counters every stage loop keeps.
#[derive(Debug, Clone)]
pub struct LoopStats {
    /// Loop iterations that did work.
    pub loops: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Work time per loop, ns.
    pub loop_time: LatencyHistogram,
    /// Timer lateness per wake-up, ns (timed stages only).
    pub lateness: LatencyHistogram,
}

impl LoopStats {
    /// Counters with their histograms allocated.
    pub fn new() -> Result<Self, hdrhistogram::CreationError> {
        Ok(Self {
            loops: 0,
            deadline_misses: 0,
            loop_time: LatencyHistogram::new()?,
            lateness: LatencyHistogram::new()?,
        })
    }

    /// Record one loop's work time.
    pub fn record_loop(&mut self, loop_time_ns: u64) {
        self.loops += 1;
        self.loop_time.record_ns(loop_time_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut histogram = LatencyHistogram::new().unwrap();
        for value in 1..=1000u64 {
            histogram.record_ns(value * 1000);
        }
        // 3 significant digits: within 0.1 % of the exact order statistics.
        let p50 = histogram.quantile_ns(0.5) as f64;
        let p99 = histogram.quantile_ns(0.99) as f64;
        assert!((p50 - 500_000.0).abs() / 500_000.0 < 2e-3, "{p50}");
        assert!((p99 - 990_000.0).abs() / 990_000.0 < 2e-3, "{p99}");
        assert_eq!(histogram.len(), 1000);
        histogram.reset();
        assert!(histogram.is_empty());
        assert_eq!(histogram.quantile_ns(0.5), 0);
    }

    #[test]
    fn out_of_range_values_are_clamped_not_lost() {
        let mut histogram = LatencyHistogram::new().unwrap();
        histogram.record_ns(0);
        histogram.record_ns(u64::MAX);
        assert_eq!(histogram.len(), 2);
        assert!(histogram.max_ns() >= MAX_TRACKED_NS);
    }
}
