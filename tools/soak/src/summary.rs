//! From the snapshots, the per-window latency and the supervisor's report to the
//! windows, the verdict, the table and the JSON.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use hdrhistogram::Histogram;
use serde::Serialize;
use serde_json::Value;

use crate::latency::{LatencySummary, Windowed};
use crate::observe::Snapshot;
use crate::procfs::Memory;

/// Every process whose memory the soak follows: the supervisor and its children.
pub const PROCESSES: [&str; 8] = [
    "supervisor",
    "input",
    "vehicle",
    "mca",
    "ik",
    "watchdog",
    "plc-udp",
    "plc-sim",
];

/// Watchdog limit kinds that are counted and reported but are not faults by themselves:
/// `path-attitude` is the watchdog shortening its own path's step to stay within the tilt
/// limits; `stale` is a command that arrived after the freshness limit (the machine
/// stalled), refused while the watchdog holds its own path. Either becomes a failure only
/// when it latches a fault (a stale input that persists past `park_after_stale_ms`).
pub const NOT_FAULTS: [&str; 2] = ["path-attitude", "stale"];

/// One window (or the whole run).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct WindowResult {
    /// "0", "1", … or "all".
    pub window: String,
    /// Start, s since the first window started.
    pub from_s: f64,
    /// End, s.
    pub to_s: f64,
    /// Vehicle ticks, between the last vehicle heartbeats before the window's start and
    /// end (they come about every 100 ms, so a window's count is off by at most that
    /// much at each end; the counts add up exactly over the run).
    pub ticks: u64,
    /// Ticks per second over the time between those two heartbeats.
    pub tick_rate_hz: f64,
    /// End-to-end deadline misses (plc-udp: datagram not sent before the next tick's
    /// deadline).
    pub deadline_misses: u64,
    /// The vehicle timer's own late wake-ups: the floor under the deadline misses.
    pub timer_deadline_misses: u64,
    /// Setpoint datagrams plc-udp sent.
    pub datagrams_sent: u64,
    /// Limit hits the watchdog counted.
    pub watchdog_limit_hits: u64,
    /// The watchdog's state at the end.
    pub watchdog_state_at_end: String,
    /// End to end at the PLC: tick deadline to the kernel's arrival stamp (plc-sim).
    pub end_to_end: LatencySummary,
    /// Resident memory of each process at the end, kB.
    pub rss_kb_at_end: BTreeMap<String, u64>,
    /// Their sum, kB.
    pub rss_total_kb_at_end: u64,
}

fn window_between(
    name: String,
    from: &Snapshot,
    to: &Snapshot,
    latency: &Histogram<u64>,
    period_ns: u64,
) -> WindowResult {
    let (a, b) = (&from.counters, &to.counters);
    let ticks = b.ticks.saturating_sub(a.ticks);
    let heartbeats_s = b.ticks_at_ns.saturating_sub(a.ticks_at_ns) as f64 / 1e9;
    let tick_rate_hz = if heartbeats_s > 0.0 {
        (ticks as f64 / heartbeats_s * 10.0).round() / 10.0
    } else {
        0.0
    };
    let rss_kb_at_end: BTreeMap<String, u64> = to
        .memory
        .iter()
        .map(|(name, m)| (name.clone(), m.rss_kb))
        .collect();
    WindowResult {
        window: name,
        from_s: from.t_s,
        to_s: to.t_s,
        ticks,
        tick_rate_hz,
        deadline_misses: b.deadline_misses.saturating_sub(a.deadline_misses),
        timer_deadline_misses: b
            .timer_deadline_misses
            .saturating_sub(a.timer_deadline_misses),
        datagrams_sent: b.datagrams_sent.saturating_sub(a.datagrams_sent),
        watchdog_limit_hits: b.watchdog_limit_hits.saturating_sub(a.watchdog_limit_hits),
        watchdog_state_at_end: b.watchdog_state.clone(),
        end_to_end: LatencySummary::of(latency, period_ns),
        rss_total_kb_at_end: rss_kb_at_end.values().sum(),
        rss_kb_at_end,
    }
}

/// The windows between consecutive snapshots, and the whole run (first to last).
pub fn windows(
    snapshots: &[Snapshot],
    latency: &Windowed,
    period_ns: u64,
) -> anyhow::Result<(Vec<WindowResult>, WindowResult)> {
    let (Some(first), Some(last)) = (snapshots.first(), snapshots.last()) else {
        anyhow::bail!("no snapshot of the pipeline was taken");
    };
    let mut all = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3)
        .map_err(|err| anyhow::anyhow!("cannot allocate a histogram: {err:?}"))?;
    let mut results = Vec::new();
    for (index, pair) in snapshots.windows(2).enumerate() {
        let empty = Histogram::<u64>::new(3)
            .map_err(|err| anyhow::anyhow!("cannot allocate a histogram: {err:?}"))?;
        let histogram = latency.windows.get(index).unwrap_or(&empty);
        all.add(histogram)
            .map_err(|err| anyhow::anyhow!("cannot add a histogram: {err:?}"))?;
        results.push(window_between(
            index.to_string(),
            &pair[0],
            &pair[1],
            histogram,
            period_ns,
        ));
    }
    let overall = window_between("all".into(), first, last, &all, period_ns);
    Ok((results, overall))
}

/// What the supervisor's report says, the parts the soak judges by.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SupervisorSummary {
    /// The supervisor's exit code (None: killed by a signal or not run).
    pub exit_code: Option<i32>,
    /// Why it stopped.
    pub stop_reason: String,
    /// The platform parked before the stop.
    pub parked: bool,
    /// Ticks of the whole run (start-up and parking included).
    pub ticks: u64,
    /// End-to-end deadline misses of the whole run.
    pub deadline_misses: u64,
    /// The vehicle timer's late wake-ups of the whole run.
    pub timer_deadline_misses: u64,
    /// Restarts of model processes.
    pub restarts: u64,
    /// plc-udp's own end-to-end latency (to `send` returned), whole run, µs.
    pub plc_udp_end_to_end_us: Value,
    /// The watchdog's final state.
    pub watchdog_final_state: String,
    /// The fault it latched, if any.
    pub watchdog_fault: Option<String>,
    /// Its limit hits by kind (only the kinds that occurred).
    pub watchdog_faults_by_kind: BTreeMap<String, u64>,
    /// plc-sim: datagrams received.
    pub plc_datagrams_received: u64,
    /// plc-sim: violations.
    pub plc_violations: u64,
    /// plc-sim: violations by kind (only the kinds that occurred).
    pub plc_violations_by_kind: BTreeMap<String, u64>,
    /// plc-sim: malformed datagrams.
    pub plc_malformed: u64,
    /// plc-sim: sequence errors (gaps, repeats, steps back).
    pub plc_sequence_errors: u64,
    /// plc-sim: comm timeouts (it parked by itself).
    pub plc_comm_timeouts: u64,
    /// plc-sim's final state.
    pub plc_final_state: String,
    /// plc-sim's interval log: intervals written and merged, error.
    pub plc_interval_log: Value,
    /// How each process ended, by name.
    pub process_exits: BTreeMap<String, String>,
}

fn nonzero(map: &Value) -> BTreeMap<String, u64> {
    map.as_object()
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| Some((k.clone(), v.as_u64()?)))
                .filter(|(_, n)| *n > 0)
                .collect()
        })
        .unwrap_or_default()
}

fn sum(map: &Value) -> u64 {
    map.as_object()
        .map(|m| m.values().filter_map(Value::as_u64).sum())
        .unwrap_or(0)
}

impl SupervisorSummary {
    /// From the supervisor's `--report` JSON and its exit code.
    pub fn from_report(report: &Value, exit_code: Option<i32>) -> Self {
        let text = |v: &Value| v.as_str().unwrap_or("?").to_string();
        let watchdog = &report["watchdog"];
        let plc = &report["plc"];
        Self {
            exit_code,
            stop_reason: text(&report["stop_reason"]),
            parked: report["parked"].as_bool().unwrap_or(false),
            ticks: report["ticks"].as_u64().unwrap_or(0),
            deadline_misses: report["deadline_misses"].as_u64().unwrap_or(0),
            timer_deadline_misses: report["timer_deadline_misses"].as_u64().unwrap_or(0),
            restarts: report["restarts"].as_array().map_or(0, |r| r.len() as u64),
            plc_udp_end_to_end_us: report["end_to_end_latency_us"].clone(),
            watchdog_final_state: text(&watchdog["final_state"]),
            watchdog_fault: watchdog["fault_limit"].as_str().map(str::to_string),
            watchdog_faults_by_kind: nonzero(&watchdog["faults"]),
            plc_datagrams_received: plc["datagrams_received"].as_u64().unwrap_or(0),
            plc_violations: plc["violations"].as_u64().unwrap_or(0),
            plc_violations_by_kind: nonzero(&plc["violations_by_kind"]),
            plc_malformed: sum(&plc["datagrams_malformed"]),
            plc_sequence_errors: plc["sequence_errors"].as_u64().unwrap_or(0),
            plc_comm_timeouts: plc["comm_timeouts"].as_u64().unwrap_or(0),
            plc_final_state: text(&plc["final_state"]),
            plc_interval_log: plc["interval_log"].clone(),
            process_exits: report["processes"]
                .as_array()
                .map(|ps| {
                    ps.iter()
                        .map(|p| (text(&p["name"]), text(&p["exit"])))
                        .collect()
                })
                .unwrap_or_default(),
        }
    }

    /// What went wrong, in words (empty: nothing).
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        if self.exit_code != Some(0) {
            problems.push(format!(
                "the supervisor exited with {:?} ({})",
                self.exit_code, self.stop_reason
            ));
        }
        if self.plc_violations > 0 {
            problems.push(format!(
                "plc-sim counted {} violations {:?}",
                self.plc_violations, self.plc_violations_by_kind
            ));
        }
        let limit_hits: u64 = self
            .watchdog_faults_by_kind
            .iter()
            .filter(|(kind, _)| !NOT_FAULTS.contains(&kind.as_str()))
            .map(|(_, n)| n)
            .sum();
        if limit_hits > 0 || self.watchdog_fault.is_some() {
            problems.push(format!(
                "the watchdog counted {limit_hits} limit hits {:?}, latched fault {:?}",
                self.watchdog_faults_by_kind, self.watchdog_fault
            ));
        }
        if matches!(self.watchdog_final_state.as_str(), "fault" | "e-stop") {
            problems.push(format!(
                "the watchdog ended in state {}",
                self.watchdog_final_state
            ));
        }
        if self.restarts > 0 {
            problems.push(format!("{} model process restarts", self.restarts));
        }
        if !self.parked {
            problems.push("the platform did not report parked before the stop".into());
        }
        problems
    }
}

/// Memory at the start and the end, with the change, for the table and the JSON.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MemoryRow {
    /// The process.
    pub name: String,
    /// At the start of the first window.
    pub start: Option<Memory>,
    /// At the end of the last window.
    pub end: Option<Memory>,
    /// RSS end − start, kB.
    pub change_kb: Option<i64>,
}

/// One row per process of [`PROCESSES`].
pub fn memory_rows(snapshots: &[Snapshot]) -> Vec<MemoryRow> {
    let first = snapshots.first();
    let last = snapshots.last();
    PROCESSES
        .iter()
        .map(|name| {
            let start = first.and_then(|s| s.memory.get(*name)).copied();
            let end = last.and_then(|s| s.memory.get(*name)).copied();
            let change_kb = match (start, end) {
                (Some(a), Some(b)) => Some(b.rss_kb as i64 - a.rss_kb as i64),
                _ => None,
            };
            MemoryRow {
                name: (*name).to_string(),
                start,
                end,
                change_kb,
            }
        })
        .collect()
}

/// Problems the soak itself found: memory not read, windows missing, no latency.
pub fn soak_problems(
    rows: &[MemoryRow],
    windows: &[WindowResult],
    expected_windows: usize,
) -> Vec<String> {
    let mut problems = Vec::new();
    for row in rows {
        if row.start.is_none() || row.end.is_none() {
            problems.push(format!("no RSS of {} at the start or the end", row.name));
        } else if let (Some(a), Some(b)) = (row.start, row.end) {
            if a.pid != b.pid {
                problems.push(format!(
                    "{} was a different process at the end (pid {} → {})",
                    row.name, a.pid, b.pid
                ));
            }
        }
    }
    if windows.len() < expected_windows {
        problems.push(format!(
            "the run ended after {} of {expected_windows} windows",
            windows.len()
        ));
    }
    if windows.iter().any(|w| w.end_to_end.count == 0) {
        problems.push("a window without any end-to-end latency from plc-sim".into());
    }
    problems
}

fn opt_kb(memory: Option<Memory>) -> String {
    memory.map_or("-".into(), |m| m.rss_kb.to_string())
}

/// The table printed on stdout.
pub fn table(
    windows: &[WindowResult],
    overall: &WindowResult,
    rows: &[MemoryRow],
    supervisor: &SupervisorSummary,
    problems: &[String],
) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>6} {:>8} {:>8} {:>9} {:>7} {:>9} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>6} {:>9}",
        "window",
        "from_s",
        "to_s",
        "ticks",
        "tick/s",
        "sent",
        "e2e_miss",
        "tmr_miss",
        "late@plc",
        "p50_us",
        "p99_us",
        "p99.9_us",
        "max_us",
        "limits",
        "rss_kB"
    );
    for w in windows.iter().chain(std::iter::once(overall)) {
        let e = &w.end_to_end;
        let _ = writeln!(
            out,
            "{:>6} {:>8.1} {:>8.1} {:>9} {:>7.1} {:>9} {:>8} {:>8} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>6} {:>9}",
            w.window,
            w.from_s,
            w.to_s,
            w.ticks,
            w.tick_rate_hz,
            w.datagrams_sent,
            w.deadline_misses,
            w.timer_deadline_misses,
            e.late,
            e.p50_us,
            e.p99_us,
            e.p999_us,
            e.max_us,
            w.watchdog_limit_hits,
            w.rss_total_kb_at_end
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "{:<10} {:>8} {:>13} {:>11} {:>10} {:>9}",
        "process", "pid", "rss_start_kB", "rss_end_kB", "change_kB", "peak_kB"
    );
    for row in rows {
        let _ = writeln!(
            out,
            "{:<10} {:>8} {:>13} {:>11} {:>10} {:>9}",
            row.name,
            row.end
                .or(row.start)
                .map_or("-".into(), |m| m.pid.to_string()),
            opt_kb(row.start),
            opt_kb(row.end),
            row.change_kb.map_or("-".into(), |c| c.to_string()),
            row.end.map_or("-".into(), |m| m.peak_kb.to_string()),
        );
    }
    let _ = writeln!(out);
    let s = supervisor;
    let _ = writeln!(
        out,
        "supervisor: exit {:?} ({}), parked {}, restarts {}; whole run {} ticks, {} deadline misses, {} timer misses",
        s.exit_code, s.stop_reason, s.parked, s.restarts, s.ticks, s.deadline_misses, s.timer_deadline_misses
    );
    let _ = writeln!(
        out,
        "watchdog: final state {}, latched fault {}, limit hits {:?}",
        s.watchdog_final_state,
        s.watchdog_fault.as_deref().unwrap_or("none"),
        s.watchdog_faults_by_kind
    );
    let _ = writeln!(
        out,
        "plc-sim: {} datagrams, {} violations {:?}, {} malformed, {} sequence errors, {} comm timeouts, final state {}",
        s.plc_datagrams_received,
        s.plc_violations,
        s.plc_violations_by_kind,
        s.plc_malformed,
        s.plc_sequence_errors,
        s.plc_comm_timeouts,
        s.plc_final_state
    );
    let _ = writeln!(
        out,
        "plc-udp (whole run, tick deadline to send returned, us): {}",
        s.plc_udp_end_to_end_us
    );
    if problems.is_empty() {
        let _ = writeln!(out, "verdict: clean (no fault, no violation, no restart)");
    } else {
        for problem in problems {
            let _ = writeln!(out, "verdict: FAILED: {problem}");
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::observe::Counters;
    use serde_json::json;

    fn snapshot(t_s: f64, ticks: u64, rss_kb: u64) -> Snapshot {
        let memory = PROCESSES
            .iter()
            .enumerate()
            .map(|(i, n)| {
                (
                    (*n).to_string(),
                    Memory {
                        pid: 100 + i as u32,
                        rss_kb,
                        peak_kb: rss_kb,
                    },
                )
            })
            .collect();
        Snapshot {
            t_s,
            counters: Counters {
                ticks,
                ticks_at_ns: (t_s * 1e9) as u64,
                timer_deadline_misses: ticks / 1000,
                deadline_misses: ticks / 500,
                datagrams_sent: ticks,
                watchdog_limit_hits: 0,
                watchdog_state: "active".into(),
            },
            memory,
        }
    }

    #[test]
    fn windows_are_differences_of_snapshots() {
        let snapshots = [
            snapshot(0.0, 0, 1000),
            snapshot(3.0, 3000, 1000),
            snapshot(5.0, 5000, 1010),
        ];
        let mut latency = Windowed {
            windows: Vec::new(),
            before: Histogram::new(3).unwrap(),
            after: Histogram::new(3).unwrap(),
            straddling: 0,
        };
        for v in [100_000, 200_000] {
            let mut h = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).unwrap();
            h.record(v).unwrap();
            latency.windows.push(h);
        }
        let (windows, overall) = windows(&snapshots, &latency, 1_000_000).unwrap();
        assert_eq!(windows.len(), 2);
        assert_eq!(windows[1].ticks, 2000);
        assert_eq!(windows[1].tick_rate_hz, 1000.0);
        assert_eq!(windows[1].deadline_misses, 4);
        assert_eq!(overall.ticks, 5000);
        assert_eq!(overall.end_to_end.count, 2);
        assert_eq!(overall.rss_total_kb_at_end, 8 * 1010);
        let rows = memory_rows(&snapshots);
        assert_eq!(rows.len(), PROCESSES.len());
        assert!(rows.iter().all(|r| r.change_kb == Some(10)));
        assert!(soak_problems(&rows, &windows, 2).is_empty());
        assert_eq!(soak_problems(&rows, &windows, 3).len(), 1);
    }

    #[test]
    fn the_supervisor_report_is_judged() {
        let report = json!({
            "stop_reason": "duration elapsed", "parked": true, "ticks": 5000,
            "deadline_misses": 3, "timer_deadline_misses": 1, "restarts": [],
            "end_to_end_latency_us": {"p50": 90.0},
            "watchdog": {"final_state": "parked", "fault_limit": null,
                          "faults": {"stroke-speed": 0, "tilt": 0}},
            "plc": {"datagrams_received": 5000, "violations": 0,
                     "violations_by_kind": {"speed": 0}, "datagrams_malformed": {"crc": 0},
                     "sequence_errors": 0, "comm_timeouts": 0, "final_state": "parked"},
            "processes": [{"name": "vehicle", "exit": "ok"}]
        });
        let clean = SupervisorSummary::from_report(&report, Some(0));
        assert!(clean.problems().is_empty(), "{:?}", clean.problems());
        // The watchdog shaping its own path is counted, not a fault.
        let mut shaped = report.clone();
        shaped["watchdog"]["faults"]["path-attitude"] = json!(7);
        let shaped = SupervisorSummary::from_report(&shaped, Some(0));
        assert_eq!(shaped.watchdog_faults_by_kind["path-attitude"], 7);
        assert!(shaped.problems().is_empty(), "{:?}", shaped.problems());
        // A command refused as stale in a machine stall is counted, not a fault ...
        let mut late = report.clone();
        late["watchdog"]["faults"]["stale"] = json!(1);
        let late_summary = SupervisorSummary::from_report(&late, Some(0));
        assert!(
            late_summary.problems().is_empty(),
            "{:?}",
            late_summary.problems()
        );
        // ... unless the stale input persisted and latched a fault.
        late["watchdog"]["fault_limit"] = json!("stale");
        late["watchdog"]["final_state"] = json!("fault");
        let latched = SupervisorSummary::from_report(&late, Some(1));
        assert!(!latched.problems().is_empty());
        let mut bad = report.clone();
        bad["plc"]["violations"] = json!(2);
        bad["plc"]["violations_by_kind"]["speed"] = json!(2);
        bad["watchdog"]["faults"]["tilt"] = json!(1);
        let failed = SupervisorSummary::from_report(&bad, Some(1));
        let problems = failed.problems();
        assert_eq!(problems.len(), 3, "{problems:?}");
        assert_eq!(failed.plc_violations_by_kind["speed"], 2);
        let text = table(&[], &WindowResult::default(), &[], &failed, &problems);
        assert!(text.contains("FAILED"));
    }
}
