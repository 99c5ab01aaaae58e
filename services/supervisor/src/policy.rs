//! The supervisor's decisions, pure: why a run stops, whether a dead process is restarted,
//! which stage is missing at start-up, which heartbeat went silent.

use std::fmt;
use std::time::{Duration, Instant};

use efds_config::pipeline::{ModelExitPolicy, SupervisorParams};
use shared_types::StageId;

/// The model processes that `[supervisor] on_model_exit = "park-and-restart"` restarts. The
/// watchdog, plc-udp and plc-sim are never restarted: their death stops the run.
pub const MODEL_STAGES: [StageId; 4] =
    [StageId::Input, StageId::Vehicle, StageId::Mca, StageId::Ik];

/// The stage processes, downstream first so that every subscriber exists before its
/// publisher starts.
pub const STAGES: [StageId; 6] = [
    StageId::PlcUdp,
    StageId::Watchdog,
    StageId::Ik,
    StageId::Mca,
    StageId::Vehicle,
    StageId::Input,
];

/// Why a run stopped. Only [`StopReason::DurationElapsed`] and [`StopReason::Signal`] are
/// ordered stops; every other reason makes the run fail even when the platform parked.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// `--duration` elapsed.
    DurationElapsed,
    /// SIGINT or SIGTERM while running.
    Signal,
    /// SIGINT or SIGTERM before every stage was ready.
    SignalDuringStartup,
    /// Not every stage reported ready within `supervisor.startup_timeout_s`.
    StartupTimeout {
        /// The stages without a ready heartbeat.
        missing: Vec<&'static str>,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// A process ended and is not restarted ("process X (pid N) exited: …").
    ProcessEnded {
        /// How it ended.
        description: String,
    },
    /// A model process ended once more than `supervisor.max_model_restarts` allows.
    RestartLimit {
        /// How it ended.
        description: String,
        /// Restarts it already had.
        restarts: usize,
        /// The limit.
        max_restarts: u32,
    },
    /// A model process ended, and the platform did not park: it was not restarted.
    NotParkedForRestart {
        /// How it ended.
        description: String,
    },
    /// Starting the process again failed.
    RestartFailed {
        /// How the first one ended.
        description: String,
        /// Why it could not be started.
        error: String,
    },
    /// The restarted process ended before it was ready.
    RestartedProcessEnded {
        /// How it ended.
        description: String,
    },
    /// The restarted process sent no ready heartbeat in time.
    RestartNotReady {
        /// The process.
        name: String,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// A stage sent no heartbeat for longer than `supervisor.heartbeat_timeout_s`.
    HeartbeatStale {
        /// The stage.
        stage: &'static str,
        /// How long it has been silent, s.
        silent_s: f64,
    },
}

impl StopReason {
    /// True for an ordered stop: `--duration` elapsed or SIGINT/SIGTERM while running.
    pub fn is_ordered(&self) -> bool {
        matches!(self, StopReason::DurationElapsed | StopReason::Signal)
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::DurationElapsed => write!(f, "duration elapsed"),
            StopReason::Signal => write!(f, "SIGINT/SIGTERM"),
            StopReason::SignalDuringStartup => write!(f, "SIGINT/SIGTERM during start-up"),
            StopReason::StartupTimeout { missing, timeout_s } => write!(
                f,
                "start-up timeout: no ready heartbeat from {} within {timeout_s} s",
                missing.join(", ")
            ),
            StopReason::ProcessEnded { description } => write!(f, "{description}"),
            StopReason::RestartLimit {
                description,
                restarts,
                max_restarts,
            } => write!(
                f,
                "{description} (restarted {restarts} time(s) already, `supervisor.max_model_restarts` = {max_restarts})"
            ),
            StopReason::NotParkedForRestart { description } => {
                write!(f, "{description}; not restarted: the platform did not park")
            }
            StopReason::RestartFailed { description, error } => {
                write!(f, "{description}; restart failed: {error}")
            }
            StopReason::RestartedProcessEnded { description } => {
                write!(f, "restarted {description}")
            }
            StopReason::RestartNotReady { name, timeout_s } => write!(
                f,
                "restarted {name} sent no ready heartbeat within {timeout_s} s"
            ),
            StopReason::HeartbeatStale { stage, silent_s } => write!(
                f,
                "process {stage} sent no heartbeat for {silent_s:.1} s (stalled?)"
            ),
        }
    }
}

/// What to do about a process that ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ExitDecision {
    /// Park, then start it again (the platform stays parked until an operator start).
    ParkAndRestart,
    /// Park and stop the run.
    Stop(StopReason),
}

/// `[supervisor] on_model_exit` and `max_model_restarts`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RestartPolicy {
    /// What to do when a model process ends.
    pub on_model_exit: ModelExitPolicy,
    /// Restarts allowed per model process.
    pub max_model_restarts: u32,
}

impl RestartPolicy {
    /// From the config.
    pub fn from_config(params: &SupervisorParams) -> Self {
        Self {
            on_model_exit: params.on_model_exit,
            max_model_restarts: params.max_model_restarts,
        }
    }

    /// The process `name` ended as `description` after `restarts_so_far` restarts of it.
    /// Only a model process (input, vehicle, mca, ik) is ever restarted, only under
    /// `park-and-restart`, and at most `max_model_restarts` times.
    pub fn decide(&self, name: &str, restarts_so_far: usize, description: &str) -> ExitDecision {
        let ended = || StopReason::ProcessEnded {
            description: description.to_string(),
        };
        if model_stage(name).is_none() || self.on_model_exit != ModelExitPolicy::ParkAndRestart {
            return ExitDecision::Stop(ended());
        }
        if restarts_so_far >= self.max_model_restarts as usize {
            return ExitDecision::Stop(StopReason::RestartLimit {
                description: description.to_string(),
                restarts: restarts_so_far,
                max_restarts: self.max_model_restarts,
            });
        }
        ExitDecision::ParkAndRestart
    }
}

/// The model stage of that process name, if it is one.
pub fn model_stage(name: &str) -> Option<StageId> {
    MODEL_STAGES.iter().find(|s| s.as_str() == name).copied()
}

/// The stages of [`STAGES`] whose `ready(stage)` is false, in start order.
pub fn missing_ready(ready: impl Fn(StageId) -> bool) -> Vec<&'static str> {
    STAGES
        .iter()
        .filter(|stage| !ready(**stage))
        .map(|stage| stage.as_str())
        .collect()
}

/// The first stage whose last heartbeat (`seen(stage)`, None: never) is older than
/// `timeout` at `now`. A stage never heard of is not stale here: start-up has its own
/// timeout.
pub fn stale_heartbeat(
    now: Instant,
    timeout: Duration,
    seen: impl Fn(StageId) -> Option<Instant>,
) -> Option<StopReason> {
    STAGES.iter().find_map(|stage| {
        let silent = now.saturating_duration_since(seen(*stage)?);
        (silent > timeout).then(|| StopReason::HeartbeatStale {
            stage: stage.as_str(),
            silent_s: silent.as_secs_f64(),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(on_model_exit: ModelExitPolicy) -> RestartPolicy {
        RestartPolicy {
            on_model_exit,
            max_model_restarts: 2,
        }
    }

    #[test]
    fn only_model_processes_are_restarted_under_park_and_restart_up_to_the_limit() {
        let restart = policy(ModelExitPolicy::ParkAndRestart);
        let stop = policy(ModelExitPolicy::ParkAndStop);
        let dead = "process mca (pid 7) exited: signal 9";
        // (policy, process, restarts so far, restarted?)
        let table = [
            (restart, "mca", 0, true),
            (restart, "vehicle", 1, true),
            (restart, "input", 0, true),
            (restart, "ik", 0, true),
            (restart, "ik", 2, false),
            (restart, "watchdog", 0, false),
            (restart, "plc-udp", 0, false),
            (restart, "plc-sim", 0, false),
            (stop, "mca", 0, false),
            (stop, "watchdog", 0, false),
        ];
        for (policy, name, so_far, restarted) in table {
            let decision = policy.decide(name, so_far, dead);
            assert_eq!(
                decision == ExitDecision::ParkAndRestart,
                restarted,
                "{name} after {so_far}: {decision:?}"
            );
        }
        let limit = restart.decide("ik", 2, dead);
        assert_eq!(
            limit,
            ExitDecision::Stop(StopReason::RestartLimit {
                description: dead.to_string(),
                restarts: 2,
                max_restarts: 2
            })
        );
        let ExitDecision::Stop(reason) = limit else {
            unreachable!()
        };
        assert!(!reason.is_ordered());
        assert_eq!(
            reason.to_string(),
            "process mca (pid 7) exited: signal 9 (restarted 2 time(s) already, `supervisor.max_model_restarts` = 2)"
        );
    }

    /// The report's `stop_reason` strings are what users and tests read: they keep their
    /// wording, and only the duration and the signal are ordered stops.
    #[test]
    fn stop_reasons_keep_their_words_and_only_two_are_ordered() {
        let table: [(StopReason, &str, bool); 6] = [
            (StopReason::DurationElapsed, "duration elapsed", true),
            (StopReason::Signal, "SIGINT/SIGTERM", true),
            (
                StopReason::SignalDuringStartup,
                "SIGINT/SIGTERM during start-up",
                false,
            ),
            (
                StopReason::StartupTimeout {
                    missing: vec!["ik", "mca"],
                    timeout_s: 10.0,
                },
                "start-up timeout: no ready heartbeat from ik, mca within 10 s",
                false,
            ),
            (
                StopReason::HeartbeatStale {
                    stage: "vehicle",
                    silent_s: 1.25,
                },
                "process vehicle sent no heartbeat for 1.2 s (stalled?)",
                false,
            ),
            (
                StopReason::NotParkedForRestart {
                    description: "process ik (pid 3) exited: exit code 1".into(),
                },
                "process ik (pid 3) exited: exit code 1; not restarted: the platform did not park",
                false,
            ),
        ];
        for (reason, text, ordered) in table {
            assert_eq!(reason.to_string(), text);
            assert_eq!(reason.is_ordered(), ordered, "{text}");
        }
    }

    #[test]
    fn the_missing_and_the_stale_stages_are_named_in_start_order() {
        assert_eq!(
            missing_ready(|s| !matches!(s, StageId::Mca | StageId::Watchdog)),
            vec!["watchdog", "mca"]
        );
        assert!(missing_ready(|_| true).is_empty());
        let now = Instant::now();
        let timeout = Duration::from_secs(1);
        let ago = |ms: u64| now.checked_sub(Duration::from_millis(ms));
        // Everyone fresh, or never heard of: nothing stale.
        assert_eq!(stale_heartbeat(now, timeout, |_| ago(100)), None);
        assert_eq!(stale_heartbeat(now, timeout, |_| None), None);
        let stale = stale_heartbeat(now, timeout, |s| {
            if s == StageId::Ik {
                ago(1500)
            } else {
                ago(10)
            }
        });
        let Some(StopReason::HeartbeatStale { stage, silent_s }) = stale else {
            panic!("{stale:?}");
        };
        assert_eq!(stage, "ik");
        assert!((silent_s - 1.5).abs() < 1e-6, "{silent_s}");
    }
}
