//! An HdrHistogram interval log of the end-to-end latency the PLC sees (vehicle tick
//! deadline to the kernel's arrival stamp, the same value as `arrival_timing.end_to_end`),
//! one histogram per interval (1 s by default), for endurance runs: a reader adds up
//! the intervals of any window and gets that window's exact percentiles, not an
//! average of per-second ones.
//!
//! Intervals are aligned to whole multiples of the interval on `CLOCK_MONOTONIC` (the
//! first one is partial, from the start), so that a reader that starts its windows on
//! such a boundary gets whole intervals. Timestamps in the log are `CLOCK_MONOTONIC`
//! seconds of this host: the log's `BaseTime` is the wall-clock time of its zero.
//!
//! The serve loop never allocates or writes a file for it: the loop records into the
//! current histogram and, at an interval's end, swaps it for a spare and hands the full
//! one to a writer thread over a bounded channel; the writer serialises it (V2 +
//! deflate, base64, one line), flushes, clears it and hands it back as the next spare.
//! If no spare has come back yet (the writer is slow), the interval simply goes on and
//! the log shows one longer interval: nothing is lost, and the merge is counted.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime};

use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;
use serde::Serialize;

/// Highest value tracked, ns (as the arrival timing's histograms).
const MAX_TRACKED_NS: u64 = 10_000_000_000;

/// One finished interval on its way to the writer.
#[derive(Debug)]
struct Interval {
    histogram: Histogram<u64>,
    start_ns: u64,
    end_ns: u64,
}

/// What the writer thread did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct IntervalLogReport {
    /// The log file.
    pub path: PathBuf,
    /// The interval length asked for, ms.
    pub interval_ms: u64,
    /// Intervals written.
    pub intervals_written: u64,
    /// Interval ends at which no spare histogram was back from the writer, so the
    /// interval went on (the log then has a longer interval there).
    pub intervals_merged: u64,
    /// The first error writing the log, if any (the log stops there).
    pub error: Option<String>,
}

/// The histogram every interval uses: 1 ns to 10 s at 3 significant digits.
fn new_histogram() -> Result<Histogram<u64>, hdrhistogram::CreationError> {
    Histogram::new_with_bounds(1, MAX_TRACKED_NS, 3)
}

/// The recording side, owned by the serve loop.
#[derive(Debug)]
pub struct IntervalLog {
    path: PathBuf,
    period_ns: u64,
    current: Histogram<u64>,
    spare: Option<Histogram<u64>>,
    start_ns: u64,
    next_end_ns: u64,
    to_writer: Option<SyncSender<Interval>>,
    from_writer: Receiver<Histogram<u64>>,
    writer: Option<JoinHandle<(u64, Option<String>)>>,
    merged: u64,
}

fn write_log(
    file: File,
    intervals: &Receiver<Interval>,
    spares: &SyncSender<Histogram<u64>>,
    period_ms: u64,
    monotonic_now_ns: u64,
) -> (u64, Option<String>) {
    // The writer is not real-time work: off the simulator's SCHED_FIFO priority, so that
    // serialising a histogram never delays a stage sharing the CPU. A refusal changes
    // nothing (then it stays at the thread's inherited policy).
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pthread_self() is this live thread; `param` is a valid sched_param.
    unsafe {
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param);
    }
    let mut out = BufWriter::new(file);
    let mut serializer = V2DeflateSerializer::new();
    // The wall-clock time at which CLOCK_MONOTONIC was zero: BaseTime + timestamp is the
    // interval's wall-clock time, the timestamp itself the monotonic one.
    let base_time = SystemTime::now()
        .checked_sub(Duration::from_nanos(monotonic_now_ns))
        .unwrap_or(SystemTime::UNIX_EPOCH);
    let mut builder = IntervalLogWriterBuilder::new();
    builder
        .add_comment("plc-sim: end-to-end latency, vehicle tick deadline (t_origin_ns) to the kernel's arrival stamp at the PLC socket, ns")
        .add_comment(&format!("interval {period_ms} ms, aligned to multiples of it on CLOCK_MONOTONIC; timestamps are CLOCK_MONOTONIC seconds (BaseTime: its zero)"))
        .with_base_time(base_time)
        // Values are ns; the divisor makes the standard HdrHistogram plotters show µs
        // (as latency-bench's logs).
        .with_max_value_divisor(1000.0);
    let mut log = match builder.begin_log_with(&mut out, &mut serializer) {
        Ok(log) => log,
        Err(err) => return (0, Some(format!("cannot start the log: {err}"))),
    };
    let mut written = 0;
    let mut error = None;
    while let Ok(mut interval) = intervals.recv() {
        if error.is_none() {
            let start = Duration::from_nanos(interval.start_ns);
            let length = Duration::from_nanos(interval.end_ns.saturating_sub(interval.start_ns));
            match log.write_histogram(&interval.histogram, start, length, None) {
                Ok(()) => written += 1,
                Err(err) => error = Some(format!("cannot write an interval: {err:?}")),
            }
        }
        interval.histogram.reset();
        // The loop may be gone (the last interval): then the histogram is dropped here.
        let _ = spares.try_send(interval.histogram);
    }
    drop(log);
    if let Err(err) = out.flush() {
        error.get_or_insert(format!("cannot flush the log: {err}"));
    }
    (written, error)
}

impl IntervalLog {
    /// Create the log file and its writer thread; the first interval starts at `now_ns`
    /// (monotonic) and ends at the next multiple of `period_ns`.
    pub fn create(path: &Path, period_ns: u64, now_ns: u64) -> io::Result<Self> {
        if period_ns == 0 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "the interval must be longer than 0",
            ));
        }
        let histogram = || new_histogram().map_err(|e| io::Error::other(format!("{e:?}")));
        let current = histogram()?;
        let spare = histogram()?;
        let file = File::create(path)?;
        let (to_writer, intervals) = sync_channel::<Interval>(2);
        let (spares, from_writer) = sync_channel::<Histogram<u64>>(2);
        let period_ms = period_ns / 1_000_000;
        let writer = std::thread::Builder::new()
            .name("plc-sim-hlog".into())
            // Small: under mlockall a stack is resident; the deflate state is on the heap.
            .stack_size(1 << 20)
            .spawn(move || write_log(file, &intervals, &spares, period_ms, now_ns))?;
        Ok(Self {
            path: path.to_path_buf(),
            period_ns,
            current,
            spare: Some(spare),
            start_ns: now_ns,
            next_end_ns: (now_ns / period_ns + 1).saturating_mul(period_ns),
            to_writer: Some(to_writer),
            from_writer,
            writer: Some(writer),
            merged: 0,
        })
    }

    /// Record one latency, ns (clamped to 1 ns … 10 s). Never allocates.
    pub fn record(&mut self, latency_ns: u64) {
        self.current
            .saturating_record(latency_ns.clamp(1, MAX_TRACKED_NS));
    }

    /// End the interval if `now_ns` (monotonic) is past its end. Never allocates.
    pub fn rotate_if_due(&mut self, now_ns: u64) {
        if now_ns < self.next_end_ns {
            return;
        }
        let end_ns = self.next_end_ns;
        // After a stall the next end is the next boundary after now.
        self.next_end_ns = (now_ns / self.period_ns + 1).saturating_mul(self.period_ns);
        if self.spare.is_none() {
            self.spare = self.from_writer.try_recv().ok();
        }
        let (Some(spare), Some(to_writer)) = (self.spare.take(), self.to_writer.as_ref()) else {
            self.merged += 1;
            return;
        };
        let full = std::mem::replace(&mut self.current, spare);
        let interval = Interval {
            histogram: full,
            start_ns: self.start_ns,
            end_ns,
        };
        match to_writer.try_send(interval) {
            Ok(()) => self.start_ns = end_ns,
            Err(TrySendError::Full(interval) | TrySendError::Disconnected(interval)) => {
                // Keep recording into the full one: the interval goes on.
                let spare = std::mem::replace(&mut self.current, interval.histogram);
                self.spare = Some(spare);
                self.merged += 1;
            }
        }
    }

    /// Write the last (partial) interval up to `now_ns`, stop the writer and report.
    pub fn finish(self, now_ns: u64) -> IntervalLogReport {
        let IntervalLog {
            path,
            period_ns,
            current,
            start_ns,
            to_writer,
            writer,
            merged,
            ..
        } = self;
        if let Some(to_writer) = to_writer {
            let last = Interval {
                histogram: current,
                start_ns,
                end_ns: now_ns.max(start_ns),
            };
            // Blocking is fine here: the loop has ended. Dropping the sender then ends
            // the writer.
            let _ = to_writer.send(last);
        }
        let (intervals_written, error) = match writer.map(JoinHandle::join) {
            Some(Ok(outcome)) => outcome,
            Some(Err(_)) => (0, Some("the log writer thread panicked".into())),
            None => (0, None),
        };
        IntervalLogReport {
            path,
            interval_ms: period_ns / 1_000_000,
            intervals_written,
            intervals_merged: merged,
            error,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    use hdrhistogram::serialization::Deserializer;

    fn decode(encoded: &str) -> Histogram<u64> {
        use base64::Engine;
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(encoded)
            .unwrap();
        Deserializer::new()
            .deserialize(&mut std::io::Cursor::new(bytes))
            .unwrap()
    }

    #[test]
    fn intervals_are_aligned_complete_and_readable() {
        let dir = std::env::temp_dir().join(format!("plc-sim-hlog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("e2e.hlog");
        let second = 1_000_000_000_u64;
        // Start 0.25 s into second 100; record one value every 0.1 s until 103.5 s,
        // k ms in second k: intervals [100.25, 101), [101, 102), [102, 103), [103, 103.55).
        let start = 100 * second + second / 4;
        let mut log = IntervalLog::create(&path, second, start).unwrap();
        let mut now = start;
        while now < 103 * second + second / 2 {
            log.record((now / second) * 1_000);
            now += second / 10;
            log.rotate_if_due(now);
            // Give the writer time to hand the spare back, as 1 s does in a run.
            std::thread::sleep(Duration::from_millis(2));
        }
        let report = log.finish(now);
        assert_eq!(report.error, None);
        assert_eq!(report.intervals_merged, 0);
        assert_eq!(report.intervals_written, 4);
        let text = std::fs::read(&path).unwrap();
        let intervals: Vec<(f64, f64, Histogram<u64>)> = IntervalLogIterator::new(&text)
            .filter_map(|entry| match entry.unwrap() {
                LogEntry::Interval(i) => Some((
                    i.start_timestamp().as_secs_f64(),
                    i.duration().as_secs_f64(),
                    decode(i.encoded_histogram()),
                )),
                _ => None,
            })
            .collect();
        let starts: Vec<f64> = intervals.iter().map(|i| i.0).collect();
        let expected = [100.25, 101.0, 102.0, 103.0];
        assert_eq!(starts.len(), expected.len(), "{starts:?}");
        for (got, want) in starts.iter().zip(expected) {
            assert!((got - want).abs() < 1e-6, "{starts:?}");
        }
        assert!((intervals[1].1 - 1.0).abs() < 1e-6);
        assert!((intervals[3].1 - 0.55).abs() < 1e-6);
        let total: u64 = intervals.iter().map(|i| i.2.len()).sum();
        assert_eq!(total, 33);
        for (start_s, _, histogram) in &intervals[1..3] {
            let expected_ns = (*start_s as u64) * 1_000;
            assert!(
                histogram.equivalent(histogram.max(), expected_ns),
                "{start_s}: {}",
                histogram.max()
            );
            assert_eq!(histogram.len(), 10);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
