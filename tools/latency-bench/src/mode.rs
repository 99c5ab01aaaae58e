//! The result of one mode, and the sink that turns the datagrams of a baseline chain into
//! measures.

use std::collections::BTreeMap;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use efds_plc_sim::timing::{self, Arrival};
use efds_plc_sim::wire::decode_setpoint_v1;
use efds_plc_udp::protocol::SETPOINT_V1_LEN;
use hdrhistogram::Histogram;

use crate::chain::{Trace, STAGES};
use crate::record::{Measure, Measures, Summary};

/// The modes, in table order.
pub const MODE_NAMES: [&str; 5] = [
    "iceoryx2",
    "threads_crossbeam",
    "udp_loopback",
    "iceoryx2_pingpong",
    "timer_floor",
];

/// Modes run only when asked for by name (`--modes`): the iceoryx2 pipeline with the
/// side processes a run may add, the recorder (every sample to MCAP) and the live view
/// (a Foxglove WebSocket server, no client), to compare with `iceoryx2` in one run.
pub const EXTRA_MODE_NAMES: [&str; 1] = ["iceoryx2_side"];

/// What one mode measured.
#[derive(Debug, Clone)]
pub struct ModeResult {
    /// `iceoryx2`, `threads_crossbeam`, `udp_loopback` or `timer_floor`.
    pub name: &'static str,
    /// The histograms.
    pub measures: Measures,
    /// Summaries that come from another process's percentiles instead of a histogram here.
    pub overrides: BTreeMap<Measure, Summary>,
    /// Vehicle ticks in the measurement.
    pub ticks: u64,
    /// Ticks whose datagram was not sent before the next tick's deadline (or never).
    pub deadline_misses: u64,
    /// Timer wake-ups later than one period (the timer's own misses).
    pub timer_late_wakeups: u64,
    /// Samples the passive observer did not see (iceoryx2 only; not the pipeline's).
    pub observer_missed: u64,
    /// Payload checks that failed.
    pub payload_errors: u64,
    /// What the reader must know about this mode's numbers.
    pub notes: Vec<String>,
}

impl ModeResult {
    /// An empty result.
    pub fn new(name: &'static str) -> anyhow::Result<Self> {
        Ok(Self {
            name,
            measures: Measures::new()?,
            overrides: BTreeMap::new(),
            ticks: 0,
            deadline_misses: 0,
            timer_late_wakeups: 0,
            observer_missed: 0,
            payload_errors: 0,
            notes: Vec::new(),
        })
    }

    /// The summary of a measure.
    pub fn summary(&self, measure: Measure) -> Summary {
        if let Some(summary) = self.overrides.get(&measure) {
            return *summary;
        }
        self.measures
            .get(measure)
            .map(Summary::of)
            .unwrap_or_default()
    }

    /// Merge a histogram recorded elsewhere into a measure.
    pub fn merge(&mut self, measure: Measure, histogram: &Histogram<u64>) {
        if let Some(target) = self.measures.get_mut(measure) {
            // Same bounds on both sides: cannot fail; a failure would only drop values.
            let _ = target.add(histogram);
        }
    }
}

/// Every non-empty bucket as `[value_ns, count]` (to pass a histogram between processes).
pub fn buckets(histogram: &Histogram<u64>) -> Vec<[u64; 2]> {
    histogram
        .iter_recorded()
        .map(|bucket| [bucket.value_iterated_to(), bucket.count_at_value()])
        .collect()
}

/// Rebuild a histogram from [`buckets`].
pub fn histogram_from_buckets(buckets: &[[u64; 2]]) -> anyhow::Result<Histogram<u64>> {
    let mut histogram = crate::record::new_histogram()?;
    for [value_ns, count] in buckets {
        histogram.saturating_record_n((*value_ns).clamp(1, crate::record::MAX_TRACKED_NS), *count);
    }
    Ok(histogram)
}

/// Turns the datagrams a baseline chain's encoder sends (a v1 setpoint followed by the
/// tick's [`Trace`]) into hops, end-to-end-at-arrival and period jitter, and checks them.
pub struct TraceSink {
    period_ns: u64,
    stroke_max_units: i32,
    payload_check: bool,
    last_arrival_ns: Option<u64>,
    last_tick: Option<u64>,
    last_sequence: Option<u32>,
    /// Datagrams received.
    pub received: u64,
    /// Payload checks that failed.
    pub payload_errors: u64,
    /// The chain's end marker arrived.
    pub ended: bool,
}

/// The one-byte datagram that ends a baseline chain.
pub const END_MARKER: [u8; 1] = [0xE5];

impl TraceSink {
    /// A sink for ticks of `period_ns` on a rig whose strokes go up to `stroke_max_m`.
    pub fn new(period_ns: u64, stroke_max_m: f64, payload_check: bool) -> Self {
        Self {
            period_ns,
            stroke_max_units: (stroke_max_m * 100_000.0).round() as i32,
            payload_check,
            last_arrival_ns: None,
            last_tick: None,
            last_sequence: None,
            received: 0,
            payload_errors: 0,
            ended: false,
        }
    }

    /// One datagram as it arrived.
    pub fn on_datagram(&mut self, datagram: &[u8], arrival: &Arrival, measures: &mut Measures) {
        if datagram == END_MARKER {
            self.ended = true;
            return;
        }
        let (Some(setpoint_bytes), Some(trace)) = (
            datagram.get(..SETPOINT_V1_LEN),
            datagram.get(SETPOINT_V1_LEN..).and_then(Trace::from_bytes),
        ) else {
            self.payload_errors += 1;
            return;
        };
        self.received += 1;
        if self.payload_check && !self.payload_ok(setpoint_bytes, &trace) {
            self.payload_errors += 1;
        }
        for (k, hop) in Measure::HOPS.iter().enumerate().take(STAGES - 1) {
            measures.record(
                *hop,
                trace.receive_ns[k + 1].saturating_sub(trace.publish_ns[k]),
            );
        }
        measures.record(
            Measure::EndToEndReceived,
            arrival.arrival_ns.saturating_sub(trace.t_origin_ns),
        );
        if let Some(last_ns) = self.last_arrival_ns {
            let interval_ns = arrival.arrival_ns.saturating_sub(last_ns);
            measures.record(Measure::PeriodJitter, interval_ns.abs_diff(self.period_ns));
        }
        self.last_arrival_ns = Some(arrival.arrival_ns);
    }

    fn payload_ok(&mut self, setpoint_bytes: &[u8], trace: &Trace) -> bool {
        let Ok(setpoint) = decode_setpoint_v1(setpoint_bytes) else {
            return false;
        };
        let sequence_ok = match (self.last_sequence, setpoint.sequence) {
            (Some(last), Some(now)) => now == last.wrapping_add(1),
            (None, Some(_)) => true,
            (_, None) => false,
        };
        self.last_sequence = setpoint.sequence;
        let tick_ok = self.last_tick.is_none_or(|last| trace.tick > last);
        self.last_tick = Some(trace.tick);
        let count = usize::from(setpoint.actuator_count).min(setpoint.stroke_units.len());
        let strokes_ok = setpoint.stroke_units[..count]
            .iter()
            .all(|units| (0..=self.stroke_max_units).contains(units));
        // The stamps of one tick follow each other along the chain.
        let stamps_ok = trace.receive_ns[0] >= trace.t_origin_ns
            && (0..STAGES).all(|k| trace.publish_ns[k] >= trace.receive_ns[k])
            && (1..STAGES).all(|k| trace.receive_ns[k] >= trace.publish_ns[k - 1]);
        sequence_ok
            && tick_ok
            && strokes_ok
            && stamps_ok
            && setpoint.t_origin_ns == Some(trace.t_origin_ns)
    }

    /// Read the socket until `stop` is set and it is drained, the end marker came or
    /// `until` passed, waking every `poll` (arrival times are the kernel's, so polling
    /// adds nothing to them).
    pub fn run(
        &mut self,
        socket: &UdpSocket,
        measures: &mut Measures,
        stop: &AtomicBool,
        poll: Duration,
        until: Option<Instant>,
    ) {
        let mut buffer = [0_u8; 512];
        loop {
            let stopping = stop.load(Ordering::Relaxed);
            loop {
                match timing::receive(socket, &mut buffer) {
                    Ok(arrival) => {
                        let datagram = buffer.get(..arrival.len).unwrap_or(&buffer);
                        self.on_datagram(datagram, &arrival, measures);
                    }
                    Err(err) if err.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(_) => break,
                }
            }
            if stopping || self.ended || until.is_some_and(|t| Instant::now() >= t) {
                return;
            }
            std::thread::sleep(poll);
        }
    }
}
