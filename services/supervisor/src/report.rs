//! The JSON report and the summary printed at the end of a run.

use std::path::Path;

use efds_runtime::PlacementOutcome;
use serde_json::{json, Value};
use shared_types::{
    LimitKind, PlcLinkState, PlcState, PlcStatus, SchedPolicy, StageHeartbeat, StartRefusal,
    TransitionReason, WatchdogState, WatchdogStatus,
};

use efds_plc_sim::SimReport;

use crate::policy::StopReason;

/// One process in the report.
#[derive(Debug, Clone)]
pub struct ProcessReport {
    name: String,
    pid: u32,
    exit: String,
    exited_ok: bool,
    heartbeat: Option<StageHeartbeat>,
}

impl ProcessReport {
    /// A process: its name, pid, how it ended ("ok", "exit code N", "signal N",
    /// "running"), whether that was exit code 0, and its last heartbeat (stages only).
    pub fn new(
        name: &str,
        pid: u32,
        exit: String,
        exited_ok: bool,
        heartbeat: Option<&StageHeartbeat>,
    ) -> Self {
        Self {
            name: name.to_string(),
            pid,
            exit,
            exited_ok,
            heartbeat: heartbeat.copied(),
        }
    }

    fn to_json(&self) -> Value {
        let mut value = json!({ "name": self.name, "pid": self.pid, "exit": self.exit });
        if let Some(beat) = &self.heartbeat {
            value["cpu"] = if beat.cpu >= 0 {
                json!(beat.cpu)
            } else {
                Value::Null
            };
            value["policy"] =
                json!(SchedPolicy::from_code(beat.policy).map_or("?", SchedPolicy::as_str));
            value["priority"] = json!(beat.priority);
            value["loops"] = json!(beat.loops);
            value["deadline_misses"] = json!(beat.deadline_misses);
            value["loop_time_p99_us"] = json!(us(beat.loop_time_p99_ns));
            value["loop_time_max_us"] = json!(us(beat.loop_time_max_ns));
            if beat.lateness_max_ns > 0 {
                value["timer_lateness_p99_us"] = json!(us(beat.lateness_p99_ns));
                value["timer_lateness_max_us"] = json!(us(beat.lateness_max_ns));
            }
        }
        value
    }
}

fn us(ns: u64) -> f64 {
    (ns as f64 / 1e3 * 10.0).round() / 10.0
}

/// One restart of a dead model process (policy `park-and-restart`).
#[derive(Debug, Clone)]
pub struct RestartReport {
    /// The process's binary name.
    pub name: String,
    /// The pid of the process that died.
    pub old_pid: u32,
    /// How it ended ("signal 9", "exit code 1").
    pub exit: String,
    /// When it was found dead, s since the run started.
    pub t_s: f64,
    /// True when the watchdog and the PLC reported parked before the restart.
    pub parked: bool,
    /// The pid of the new process (None: it could not be started or never got ready).
    pub new_pid: Option<u32>,
    /// The watchdog's state and fault kind when the process was found dead.
    pub watchdog_state: String,
    /// The watchdog's latched fault kind at that time, if any.
    pub fault_limit: Option<String>,
}

impl RestartReport {
    fn to_json(&self) -> Value {
        json!({
            "name": self.name,
            "old_pid": self.old_pid,
            "exit": self.exit,
            "t_s": (self.t_s * 1000.0).round() / 1000.0,
            "parked": self.parked,
            "new_pid": self.new_pid,
            "watchdog_state": self.watchdog_state,
            "fault_limit": self.fault_limit,
        })
    }
}

/// plc-sim's report: its JSON as written (kept whole in the run's report) and the same
/// text read as plc-sim's own [`SimReport`] (what the verdict uses). A report that does
/// not read as a `SimReport` (none written, a renamed or missing field) makes the run not
/// clean: a missing count is never taken for zero.
#[derive(Debug, Clone)]
pub struct PlcSimReport {
    /// The JSON as plc-sim wrote it (Null when there was none or it is not JSON).
    pub json: Value,
    /// The typed counts, or why they could not be read.
    pub parsed: Result<SimReport, String>,
}

impl PlcSimReport {
    /// From the report file's text (None: plc-sim wrote none).
    pub fn from_text(text: Option<&str>) -> Self {
        let Some(text) = text else {
            return Self {
                json: Value::Null,
                parsed: Err("plc-sim wrote no report".to_string()),
            };
        };
        Self {
            json: serde_json::from_str(text).unwrap_or(Value::Null),
            parsed: serde_json::from_str::<SimReport>(text)
                .map_err(|err| format!("plc-sim's report does not read as its SimReport: {err}")),
        }
    }
}

/// The recorder's outcome (`supervisor --record`, `[recording] path`).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingReport {
    /// The MCAP file.
    pub path: String,
    /// The recorder's summary as it wrote it (Null when there was none).
    pub json: Value,
    /// How the recorder process ended ("ok", "exit code 1", ...).
    pub exit: String,
}

impl RecordingReport {
    /// From the recorder's summary file (None: it wrote none) and its exit.
    pub fn from_text(path: &Path, text: Option<&str>, exit: String) -> Self {
        Self {
            path: path.display().to_string(),
            json: text
                .and_then(|t| serde_json::from_str(t).ok())
                .unwrap_or(Value::Null),
            exit,
        }
    }

    /// "ok", or why the recording is not whole.
    pub fn outcome(&self) -> String {
        match self.json["outcome"].as_str() {
            Some("ok") if self.exit == "ok" => "ok".to_string(),
            Some("ok") => format!("the recorder ended with {}", self.exit),
            Some(why) => why.to_string(),
            None => format!(
                "the recorder wrote no summary (it ended with {})",
                self.exit
            ),
        }
    }

    fn to_json(&self) -> Value {
        json!({
            "path": self.path,
            "outcome": self.outcome(),
            "messages": self.json["messages"],
            "missed": self.json["missed"],
            "channels": self.json["channels"],
        })
    }
}

/// The CPU wake-up latency request the supervisor held for the run
/// (`pipeline.cpu_dma_latency_us`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuLatencyReport {
    /// What the config asked for, µs (negative: nothing).
    pub requested_us: i32,
    /// True when the request was held for the run.
    pub held: bool,
    /// The limit in force at the start as the kernel reported it, µs.
    pub effective_us: Option<i32>,
}

impl CpuLatencyReport {
    fn to_json(self) -> Value {
        json!({
            "requested_us": (self.requested_us >= 0).then_some(self.requested_us),
            "held": self.held,
            "effective_us": self.effective_us,
        })
    }
}

/// Everything the supervisor learned about a run.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// From the start command to the stop decision, s.
    pub run_s: f64,
    /// From the first child started to the report, s.
    pub total_s: f64,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// True when the watchdog and the PLC reported parked before the stop.
    pub parked: bool,
    /// The vehicle's last heartbeat.
    pub vehicle: Option<StageHeartbeat>,
    /// The watchdog's last status.
    pub watchdog: Option<WatchdogStatus>,
    /// plc-udp's last status.
    pub plc_link: Option<PlcStatus>,
    /// plc-sim's own report, when the PLC was simulated (None: a real PLC).
    pub plc_sim: Option<PlcSimReport>,
    /// Every process.
    pub processes: Vec<ProcessReport>,
    /// The supervisor's own placement.
    pub supervisor_placement: PlacementOutcome,
    /// Restarts of dead model processes, in order.
    pub restarts: Vec<RestartReport>,
    /// The CPU wake-up latency request.
    pub cpu_latency: CpuLatencyReport,
    /// Heartbeats ignored because another pid than the one started for that stage sent
    /// them (a stray or foreign process on the heartbeat service).
    pub foreign_heartbeats: u64,
    /// The recording, when the run was recorded.
    pub recording: Option<RecordingReport>,
    /// How the live view ended ("ok" after the supervisor stopped it), when it was served.
    pub live_view: Option<String>,
}

impl RunReport {
    /// Ticks whose datagram was not sent before the next tick's deadline (end to end;
    /// each process's own count is in its entry).
    fn deadline_misses(&self) -> u64 {
        self.plc_link.map_or(0, |p| p.send_deadline_misses)
    }

    fn ticks(&self) -> u64 {
        self.vehicle.map_or(0, |b| b.loops)
    }

    /// Why the run is not clean, one line each; empty when it parked without a latched
    /// fault, every process exited cleanly, none had to be restarted, the PLC saw no
    /// violation and the stop was ordered (duration or signal).
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        if !self.stop_reason.is_ordered() {
            problems.push(format!("stopped by {}", self.stop_reason));
        }
        if !self.parked {
            problems.push("the platform did not report parked at the stop".to_string());
        }
        match self
            .watchdog
            .map(|w| (WatchdogState::from_code(w.state), w))
        {
            None => problems.push("no watchdog status was seen".to_string()),
            Some((Some(WatchdogState::Fault | WatchdogState::EStop) | None, w)) => {
                problems.push(format!(
                    "watchdog ended in {} (fault kind {})",
                    WatchdogState::from_code(w.state).map_or("?", WatchdogState::as_str),
                    LimitKind::from_code(w.fault_limit).map_or("-", LimitKind::as_str)
                ))
            }
            Some(_) => {}
        }
        for restart in &self.restarts {
            problems.push(format!(
                "{} was restarted at {:.1} s ({})",
                restart.name, restart.t_s, restart.exit
            ));
        }
        for process in self.processes.iter().filter(|p| !p.exited_ok) {
            problems.push(format!("{} ended: {}", process.name, process.exit));
        }
        if let Some(plc_sim) = &self.plc_sim {
            match &plc_sim.parsed {
                Err(why) => problems.push(why.clone()),
                Ok(report) if report.violations > 0 => problems.push(format!(
                    "the PLC counted {} violation(s) {:?}",
                    report.violations,
                    report
                        .violations_by_kind
                        .iter()
                        .filter(|(_, n)| **n > 0)
                        .collect::<Vec<_>>()
                )),
                Ok(_) => {}
            }
        }
        if let Some(exit) = self.live_view.as_ref().filter(|e| *e != "ok") {
            problems.push(format!("the live view (efds-live) ended: {exit}"));
        }
        if let Some(recording) = &self.recording {
            let outcome = recording.outcome();
            if outcome != "ok" {
                problems.push(format!(
                    "the recording {} is not whole: {outcome}",
                    recording.path
                ));
            }
        }
        problems
    }

    /// True when [`Self::problems`] finds nothing.
    pub fn clean(&self) -> bool {
        self.problems().is_empty()
    }

    /// The report as JSON.
    pub fn to_json(&self) -> Value {
        let watchdog = self.watchdog.map_or(Value::Null, |w| {
            let faults: serde_json::Map<String, Value> = LimitKind::ALL
                .iter()
                .map(|k| (k.as_str().to_string(), json!(w.limit_hits[k.code() as usize])))
                .collect();
            json!({
                "final_state": WatchdogState::from_code(w.state).map_or("?", WatchdogState::as_str),
                "last_transition_reason": TransitionReason::from_code(w.reason).map_or("?", TransitionReason::as_str),
                "fault_limit": LimitKind::from_code(w.fault_limit).map(LimitKind::as_str),
                "transitions": w.transitions,
                "commands_received": w.commands_received,
                "ticks_without_command": w.ticks_without_command,
                "start_refusal": StartRefusal::from_code(w.start_refusal).map_or("?", StartRefusal::as_str),
                "operator_commands_dropped": w.operator_commands_dropped,
                "faults": faults,
            })
        });
        let plc_link = self.plc_link.map_or(Value::Null, |p| {
            json!({
                "datagrams_sent": p.datagrams_sent,
                "status_received": p.status_received,
                "status_malformed": p.status_malformed,
                "status_foreign": p.status_foreign,
                "setpoints_rejected": p.setpoints_rejected,
                "send_deadline_misses": p.send_deadline_misses,
                "send_errors": p.send_errors,
                "link_state": PlcLinkState::from_code(p.link_state).map_or("?", PlcLinkState::as_str),
                "plc_state": PlcState::from_code(p.plc_state).map_or("?", PlcState::as_str),
            })
        });
        let latency = self.plc_link.map_or(Value::Null, |p| {
            json!({
                "p50": us(p.e2e_total_p50_ns),
                "p99": us(p.e2e_total_p99_ns),
                "p999": us(p.e2e_total_p999_ns),
                "max": us(p.e2e_total_max_ns),
            })
        });
        let mut plc = self
            .plc_sim
            .as_ref()
            .map_or(Value::Null, |p| p.json.clone());
        if plc.is_null() {
            if let Some(p) = &self.plc_link {
                // A real PLC: what its status datagrams said.
                plc = json!({
                    "final_state": PlcState::from_code(p.plc_state).map_or("?", PlcState::as_str),
                    "final_strokes_m": &p.actual_stroke_m[..3],
                });
            }
        }
        let tick_rate_hz = if self.run_s > 0.0 {
            self.ticks() as f64 / self.total_s.max(self.run_s)
        } else {
            0.0
        };
        let mut processes: Vec<Value> = self.processes.iter().map(ProcessReport::to_json).collect();
        processes.push(json!({
            "name": "supervisor",
            "pid": std::process::id(),
            "cpu": self.supervisor_placement.cpu,
            "policy": self.supervisor_placement.policy.as_str(),
            "priority": self.supervisor_placement.priority,
            "exit": "ok",
        }));
        json!({
            "duration_s": (self.run_s * 1000.0).round() / 1000.0,
            "ticks": self.ticks(),
            "tick_rate_hz": (tick_rate_hz * 10.0).round() / 10.0,
            "deadline_misses": self.deadline_misses(),
            "timer_deadline_misses": self.vehicle.map_or(0, |b| b.deadline_misses),
            "stop_reason": self.stop_reason.to_string(),
            "parked": self.parked,
            "clean": self.clean(),
            "problems": self.problems(),
            "restarts": self.restarts.iter().map(RestartReport::to_json).collect::<Vec<_>>(),
            "foreign_heartbeats": self.foreign_heartbeats,
            "cpu_dma_latency": self.cpu_latency.to_json(),
            "end_to_end_latency_us": latency,
            "processes": processes,
            "recording": self.recording.as_ref().map_or(Value::Null, RecordingReport::to_json),
            "live_view": self.live_view,
            "watchdog": watchdog,
            "plc_link": plc_link,
            "plc": plc,
        })
    }

    /// Write the JSON report.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(&self.to_json()).map_err(std::io::Error::other)?;
        std::fs::write(path, text + "\n")
    }

    /// The human summary.
    pub fn summary(&self) -> String {
        let value = self.to_json();
        let plc = &value["plc"];
        let latency = &value["end_to_end_latency_us"];
        format!(
            "summary: ran {:.1} s ({}), {} ticks, {} deadline misses; end-to-end latency p50 {} us, p99 {} us, p99.9 {} us, max {} us\n\
             summary: watchdog {} ; PLC {} with {} datagrams received, {} violations, strokes {} m; platform parked: {}",
            self.run_s,
            self.stop_reason,
            self.ticks(),
            self.deadline_misses(),
            latency["p50"],
            latency["p99"],
            latency["p999"],
            latency["max"],
            value["watchdog"]["final_state"],
            plc["final_state"],
            plc["datagrams_received"],
            plc["violations"],
            plc["final_strokes_m"],
            self.parked
        ) + &self.recording.as_ref().map_or_else(String::new, |r| {
            format!(
                "\nsummary: recording {}: {} messages, {} missed; {}",
                r.path,
                r.json["messages"],
                r.json["missed"],
                r.outcome()
            )
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A plc-sim report as plc-sim writes it, with `violations` speed violations.
    fn plc_sim_report(violations: u64) -> PlcSimReport {
        let mut sim = efds_plc_sim::PlcSim::new(efds_plc_sim::SimSettings::from_config(
            &efds_config::Config::default(),
        ))
        .unwrap();
        sim.step();
        let mut value = serde_json::to_value(sim.report()).unwrap();
        value["exit_reason"] = json!("duration elapsed");
        value["violations"] = json!(violations);
        value["violations_by_kind"]["speed"] = json!(violations);
        PlcSimReport::from_text(Some(&value.to_string()))
    }

    fn parked_report() -> RunReport {
        let watchdog = WatchdogStatus {
            state: WatchdogState::Parked.code(),
            ..WatchdogStatus::default()
        };
        RunReport {
            run_s: 10.0,
            total_s: 11.0,
            stop_reason: StopReason::DurationElapsed,
            parked: true,
            vehicle: None,
            watchdog: Some(watchdog),
            plc_link: None,
            plc_sim: Some(plc_sim_report(0)),
            processes: vec![ProcessReport {
                name: "mca".to_string(),
                pid: 7,
                exit: "ok".to_string(),
                exited_ok: true,
                heartbeat: None,
            }],
            supervisor_placement: PlacementOutcome {
                cpu: None,
                policy: SchedPolicy::Other,
                priority: 0,
            },
            foreign_heartbeats: 0,
            restarts: Vec::new(),
            cpu_latency: CpuLatencyReport {
                requested_us: 0,
                held: true,
                effective_us: Some(0),
            },
            recording: None,
            live_view: None,
        }
    }

    #[test]
    fn a_parked_ordered_run_is_clean_and_each_problem_is_named() {
        let report = parked_report();
        assert!(report.clean(), "{:?}", report.problems());
        assert_eq!(report.to_json()["clean"], true);

        let mut report = parked_report();
        report.restarts.push(RestartReport {
            name: "mca".to_string(),
            old_pid: 7,
            exit: "signal 9".to_string(),
            t_s: 3.25,
            parked: true,
            new_pid: Some(8),
            watchdog_state: "parked".to_string(),
            fault_limit: None,
        });
        report.processes[0].exited_ok = false;
        report.processes[0].exit = "signal 9".to_string();
        report.plc_sim = Some(plc_sim_report(2));
        report.watchdog.as_mut().unwrap().state = WatchdogState::Fault.code();
        report.watchdog.as_mut().unwrap().fault_limit = LimitKind::Spike.code();
        report.parked = false;
        report.stop_reason = StopReason::HeartbeatStale {
            stage: "ik",
            silent_s: 1.2,
        };
        let problems = report.problems();
        assert_eq!(problems.len(), 6, "{problems:#?}");
        for needle in [
            "stopped by process ik",
            "did not report parked",
            "watchdog ended in fault (fault kind spike)",
            "mca was restarted at 3.2 s (signal 9)",
            "mca ended: signal 9",
            "2 violation",
        ] {
            assert!(
                problems.iter().any(|p| p.contains(needle)),
                "{needle}: {problems:#?}"
            );
        }
        assert_eq!(report.to_json()["clean"], false);
    }

    /// A plc-sim report that is missing, not JSON, or has its `violations` key renamed is
    /// a problem of its own, never a clean zero; with a real PLC there is none to read.
    #[test]
    fn an_unreadable_plc_sim_report_is_never_clean() {
        let mut report = parked_report();
        report.plc_sim = Some(PlcSimReport::from_text(None));
        assert_eq!(
            report.problems(),
            vec!["plc-sim wrote no report".to_string()]
        );
        report.plc_sim = Some(PlcSimReport::from_text(Some("{ not json")));
        assert_eq!(report.problems().len(), 1, "{:?}", report.problems());
        let mut renamed = plc_sim_report(0).json;
        let count = renamed["violations"].take();
        renamed.as_object_mut().unwrap().remove("violations");
        renamed["violation_count"] = count;
        report.plc_sim = Some(PlcSimReport::from_text(Some(&renamed.to_string())));
        let problems = report.problems();
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("violations"), "{problems:?}");
        report.plc_sim = None;
        assert!(report.clean(), "{:?}", report.problems());
    }

    /// The wake-up latency request is reported as held or not, and a refused or switched
    /// off request is no problem of the run (it is a machine setting, warned about once).
    #[test]
    fn the_cpu_latency_request_is_reported_and_never_a_problem() {
        let mut report = parked_report();
        let json = report.to_json();
        assert_eq!(json["cpu_dma_latency"]["requested_us"], 0);
        assert_eq!(json["cpu_dma_latency"]["held"], true);
        assert_eq!(json["cpu_dma_latency"]["effective_us"], 0);
        report.cpu_latency = CpuLatencyReport {
            requested_us: -1,
            held: false,
            effective_us: None,
        };
        let json = report.to_json();
        assert!(json["cpu_dma_latency"]["requested_us"].is_null(), "{json}");
        assert_eq!(json["cpu_dma_latency"]["held"], false);
        assert!(report.clean(), "{:?}", report.problems());
    }
}
