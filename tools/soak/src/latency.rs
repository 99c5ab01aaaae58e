//! plc-sim's interval log of the end-to-end latency, added up per window.
//!
//! plc-sim writes one histogram per second, aligned to whole seconds of
//! `CLOCK_MONOTONIC`, with monotonic timestamps; the soak's windows start on a whole
//! second too, so every window is a union of whole intervals and its percentiles are
//! exact (to the histogram's 3 significant digits), not averages of per-second ones.

use std::io::Cursor;
use std::path::Path;

use anyhow::{bail, Context};
use base64::Engine;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use hdrhistogram::serialization::Deserializer;
use hdrhistogram::Histogram;
use serde::Serialize;

/// One interval of the log.
#[derive(Debug, Clone)]
pub struct Interval {
    /// Start, monotonic ns (to the log's 1 ms resolution).
    pub start_ns: u64,
    /// Length, ns.
    pub length_ns: u64,
    /// The latencies recorded in it, ns.
    pub histogram: Histogram<u64>,
}

/// Every interval of the log at `path`, in order.
pub fn read_log(path: &Path) -> anyhow::Result<Vec<Interval>> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read the interval log {}", path.display()))?;
    let mut deserializer = Deserializer::new();
    let mut intervals = Vec::new();
    for entry in IntervalLogIterator::new(&bytes) {
        let entry = entry.map_err(|err| {
            anyhow::anyhow!("interval log {}: unreadable entry: {err:?}", path.display())
        })?;
        let LogEntry::Interval(interval) = entry else {
            continue;
        };
        let encoded = base64::engine::general_purpose::STANDARD
            .decode(interval.encoded_histogram())
            .with_context(|| {
                format!("interval log {}: a histogram is not base64", path.display())
            })?;
        let histogram: Histogram<u64> = deserializer
            .deserialize(&mut Cursor::new(encoded))
            .map_err(|err| {
                anyhow::anyhow!(
                    "interval log {}: a histogram does not decode: {err:?}",
                    path.display()
                )
            })?;
        intervals.push(Interval {
            start_ns: duration_ns(interval.start_timestamp()),
            length_ns: duration_ns(interval.duration()),
            histogram,
        });
    }
    Ok(intervals)
}

fn duration_ns(duration: std::time::Duration) -> u64 {
    u64::try_from(duration.as_nanos()).unwrap_or(u64::MAX)
}

/// The intervals added up per window.
#[derive(Debug, Clone)]
pub struct Windowed {
    /// One histogram per window.
    pub windows: Vec<Histogram<u64>>,
    /// Everything before the first window (start-up, the soft start's first second).
    pub before: Histogram<u64>,
    /// Everything after the last window (parking and stop).
    pub after: Histogram<u64>,
    /// Intervals that ran across a window boundary (plc-sim merged intervals because its
    /// writer lagged, or the loop stalled); counted in the window they started in.
    pub straddling: u64,
}

/// Add up `intervals` into windows `[t0 + k·window, t0 + (k+1)·window)` up to `end_ns`.
/// A timestamp within 1 ms of a boundary counts as on it (the log's resolution).
pub fn per_window(
    intervals: &[Interval],
    t0_ns: u64,
    window_ns: u64,
    end_ns: u64,
) -> anyhow::Result<Windowed> {
    if window_ns == 0 || end_ns <= t0_ns {
        bail!("no window: t0 {t0_ns} ns, end {end_ns} ns, window {window_ns} ns");
    }
    let empty = || {
        Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3)
            .map_err(|err| anyhow::anyhow!("cannot allocate a histogram: {err:?}"))
    };
    let count = (end_ns - t0_ns).div_ceil(window_ns);
    let mut windowed = Windowed {
        windows: (0..count).map(|_| empty()).collect::<anyhow::Result<_>>()?,
        before: empty()?,
        after: empty()?,
        straddling: 0,
    };
    const SLACK_NS: u64 = 1_000_000;
    for interval in intervals {
        let start_ns = interval.start_ns + SLACK_NS;
        let target = if start_ns < t0_ns {
            &mut windowed.before
        } else if start_ns >= end_ns {
            &mut windowed.after
        } else {
            let index = (start_ns - t0_ns) / window_ns;
            let window_end_ns = (t0_ns + (index + 1) * window_ns).min(end_ns);
            if interval.start_ns + interval.length_ns > window_end_ns + SLACK_NS {
                windowed.straddling += 1;
            }
            match usize::try_from(index)
                .ok()
                .and_then(|i| windowed.windows.get_mut(i))
            {
                Some(window) => window,
                None => &mut windowed.after,
            }
        };
        target
            .add(&interval.histogram)
            .map_err(|err| anyhow::anyhow!("cannot add a histogram: {err:?}"))?;
    }
    Ok(windowed)
}

/// Percentiles of one histogram, µs, and how many values were above a limit.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LatencySummary {
    /// Datagrams timed.
    pub count: u64,
    /// Of those, later than one tick period (they reached the PLC after the next tick's
    /// deadline), to the histogram's resolution.
    pub late: u64,
    /// 50th percentile, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// 99.99th percentile, µs.
    pub p9999_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

fn us(ns: u64) -> f64 {
    (ns as f64 / 100.0).round() / 10.0
}

impl LatencySummary {
    /// The summary of `histogram`; `late_after_ns` is the tick period.
    pub fn of(histogram: &Histogram<u64>, late_after_ns: u64) -> Self {
        if histogram.is_empty() {
            return Self::default();
        }
        let late = if histogram.max() > late_after_ns {
            histogram
                .iter_recorded()
                .filter(|v| histogram.lowest_equivalent(v.value_iterated_to()) > late_after_ns)
                .map(|v| v.count_at_value())
                .sum()
        } else {
            0
        };
        Self {
            count: histogram.len(),
            late,
            p50_us: us(histogram.value_at_quantile(0.5)),
            p99_us: us(histogram.value_at_quantile(0.99)),
            p999_us: us(histogram.value_at_quantile(0.999)),
            p9999_us: us(histogram.value_at_quantile(0.9999)),
            max_us: us(histogram.max()),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn interval(start_s: u64, length_s: u64, values_us: &[u64]) -> Interval {
        let mut histogram = Histogram::new_with_bounds(1, 10 * S, 3).unwrap();
        for v in values_us {
            histogram.record(v * 1_000).unwrap();
        }
        Interval {
            start_ns: start_s * S,
            length_ns: length_s * S,
            histogram,
        }
    }

    #[test]
    fn whole_intervals_fall_into_their_windows() {
        // t0 = 100 s, windows of 3 s up to 108 s: [100,103) [103,106) [106,108).
        let mut intervals = vec![interval(99, 1, &[5_000])];
        for s in 100..110 {
            intervals.push(interval(s, 1, &[s]));
        }
        let w = per_window(&intervals, 100 * S, 3 * S, 108 * S).unwrap();
        assert_eq!(w.windows.len(), 3);
        assert_eq!(
            w.windows.iter().map(Histogram::len).collect::<Vec<_>>(),
            [3, 3, 2]
        );
        assert!(w.windows[0].equivalent(w.windows[0].max(), 102_000));
        assert!(w.windows[2].equivalent(w.windows[2].max(), 107_000));
        assert_eq!(w.before.len(), 1);
        assert_eq!(w.after.len(), 2);
        assert_eq!(w.straddling, 0);
        // A merged interval across a boundary counts where it started, and is counted.
        let merged = vec![interval(102, 2, &[1, 2])];
        let w = per_window(&merged, 100 * S, 3 * S, 108 * S).unwrap();
        assert_eq!((w.windows[0].len(), w.straddling), (2, 1));
    }

    #[test]
    fn summary_counts_late_values_and_orders_percentiles() {
        let mut histogram = Histogram::new_with_bounds(1, 10 * S, 3).unwrap();
        for _ in 0..990 {
            histogram.record(100_000).unwrap();
        }
        for _ in 0..10 {
            histogram.record(2_000_000).unwrap();
        }
        histogram.record(999_000).unwrap();
        let summary = LatencySummary::of(&histogram, 1_000_000);
        assert_eq!(summary.count, 1001);
        assert_eq!(summary.late, 10);
        assert!(summary.p50_us <= summary.p99_us && summary.p99_us <= summary.p999_us);
        assert!(summary.p999_us <= summary.p9999_us && summary.p9999_us <= summary.max_us);
        assert!((summary.max_us - 2000.0).abs() < 2.0);
        assert_eq!(
            LatencySummary::of(&Histogram::new(3).unwrap(), 1),
            LatencySummary::default()
        );
    }
}
