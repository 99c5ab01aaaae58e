//! What every mode measures: one histogram per measure, allocated before a run, never
//! while recording, and the summary of each in microseconds.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Highest value tracked, ns (10 s; larger values are clamped and still counted).
pub const MAX_TRACKED_NS: u64 = 10_000_000_000;

/// The measures, in table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Measure {
    /// Wake-up of the period timer minus its deadline.
    TimerLateness,
    /// Vehicle publish → MCA receive.
    HopVehicleMca,
    /// MCA publish → IK receive.
    HopMcaIk,
    /// IK publish → watchdog receive.
    HopIkWatchdog,
    /// Watchdog publish → plc-udp (the encoder) receive.
    HopWatchdogPlcUdp,
    /// Vehicle tick deadline → the datagram's `send` returned.
    EndToEnd,
    /// Vehicle tick deadline → the datagram arrived at the PLC (kernel stamp).
    EndToEndReceived,
    /// |interval between datagrams at the PLC − period|.
    PeriodJitter,
    /// Bare ping-pong: the ping's publish → the echo's receive.
    PingHop,
    /// Bare ping-pong: the answer's publish → the pinger's receive.
    PongHop,
}

impl Measure {
    /// Every measure.
    pub const ALL: [Measure; 10] = [
        Measure::TimerLateness,
        Measure::HopVehicleMca,
        Measure::HopMcaIk,
        Measure::HopIkWatchdog,
        Measure::HopWatchdogPlcUdp,
        Measure::EndToEnd,
        Measure::EndToEndReceived,
        Measure::PeriodJitter,
        Measure::PingHop,
        Measure::PongHop,
    ];

    /// The hops, in chain order.
    pub const HOPS: [Measure; 4] = [
        Measure::HopVehicleMca,
        Measure::HopMcaIk,
        Measure::HopIkWatchdog,
        Measure::HopWatchdogPlcUdp,
    ];

    /// Short name (file names, JSON keys of the hops).
    pub fn name(self) -> &'static str {
        match self {
            Measure::TimerLateness => "timer_lateness",
            Measure::HopVehicleMca => "vehicle_mca",
            Measure::HopMcaIk => "mca_ik",
            Measure::HopIkWatchdog => "ik_watchdog",
            Measure::HopWatchdogPlcUdp => "watchdog_plc_udp",
            Measure::EndToEnd => "end_to_end",
            Measure::EndToEndReceived => "end_to_end_received",
            Measure::PeriodJitter => "period_jitter",
            Measure::PingHop => "ping_hop",
            Measure::PongHop => "pong_hop",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// A histogram from 1 ns to 10 s at 3 significant digits.
pub fn new_histogram() -> anyhow::Result<Histogram<u64>> {
    Ok(Histogram::new_with_bounds(1, MAX_TRACKED_NS, 3)?)
}

/// Record a value in ns (clamped into range; never allocates).
pub fn record_ns(histogram: &mut Histogram<u64>, value_ns: u64) {
    histogram.saturating_record(value_ns.clamp(1, MAX_TRACKED_NS));
}

/// The histograms of one mode.
#[derive(Debug, Clone)]
pub struct Measures {
    histograms: Vec<Histogram<u64>>,
}

impl Measures {
    /// All histograms, allocated now.
    pub fn new() -> anyhow::Result<Self> {
        let histograms = Measure::ALL
            .iter()
            .map(|_| new_histogram())
            .collect::<anyhow::Result<_>>()?;
        Ok(Self { histograms })
    }

    /// Record one value, ns.
    pub fn record(&mut self, measure: Measure, value_ns: u64) {
        if let Some(histogram) = self.histograms.get_mut(measure.index()) {
            record_ns(histogram, value_ns);
        }
    }

    /// The histogram of a measure.
    pub fn get(&self, measure: Measure) -> Option<&Histogram<u64>> {
        self.histograms.get(measure.index())
    }

    /// The histogram of a measure, mutable (to merge another into it).
    pub fn get_mut(&mut self, measure: Measure) -> Option<&mut Histogram<u64>> {
        self.histograms.get_mut(measure.index())
    }
}

/// Percentiles of one measure, µs. `None` where the source did not provide it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Values recorded.
    pub count: u64,
    /// 50th percentile, µs.
    pub p50: Option<f64>,
    /// 90th percentile, µs.
    pub p90: Option<f64>,
    /// 99th percentile, µs.
    pub p99: Option<f64>,
    /// 99.9th percentile, µs.
    pub p999: Option<f64>,
    /// 99.99th percentile, µs.
    pub p9999: Option<f64>,
    /// Maximum, µs.
    pub max: Option<f64>,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

impl Summary {
    /// The summary of a histogram; all `None` when it is empty.
    pub fn of(histogram: &Histogram<u64>) -> Self {
        if histogram.is_empty() {
            return Self::default();
        }
        let at = |q: f64| Some(us(histogram.value_at_quantile(q)));
        Self {
            count: histogram.len(),
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            p999: at(0.999),
            p9999: at(0.9999),
            max: Some(us(histogram.max())),
        }
    }

    /// A summary from percentiles another process computed (ns); the rest stay `None`.
    pub fn from_percentiles_ns(count: u64, p50: u64, p99: u64, p999: u64, max: u64) -> Self {
        Self {
            count,
            p50: Some(us(p50)),
            p90: None,
            p99: Some(us(p99)),
            p999: Some(us(p999)),
            p9999: None,
            max: Some(us(max)),
        }
    }

    /// The values in table order (p50, p90, p99, p99.9, p99.99, max).
    pub fn values(&self) -> [Option<f64>; 6] {
        [
            self.p50, self.p90, self.p99, self.p999, self.p9999, self.max,
        ]
    }

    /// True when the known percentiles do not decrease.
    pub fn is_ordered(&self) -> bool {
        let known: Vec<f64> = self.values().iter().flatten().copied().collect();
        known.windows(2).all(|pair| pair[0] <= pair[1])
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_a_uniform_distribution() {
        let mut measures = Measures::new().unwrap();
        for value_us in 1..=10_000u64 {
            measures.record(Measure::EndToEnd, value_us * 1000);
        }
        let summary = Summary::of(measures.get(Measure::EndToEnd).unwrap());
        assert_eq!(summary.count, 10_000);
        // Order statistics of 1..=10000 µs within 3 significant digits.
        let close = |got: Option<f64>, want: f64| (got.unwrap() - want).abs() <= want * 1e-3;
        assert!(close(summary.p50, 5_000.0), "{summary:?}");
        assert!(close(summary.p90, 9_000.0), "{summary:?}");
        assert!(close(summary.p99, 9_900.0), "{summary:?}");
        assert!(close(summary.max, 10_000.0), "{summary:?}");
        assert!(summary.is_ordered());
        assert_eq!(
            Summary::of(measures.get(Measure::TimerLateness).unwrap()),
            Summary::default()
        );
    }
}
