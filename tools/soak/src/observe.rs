//! A passive observer of the running pipeline: one more subscriber (without a listener,
//! so no stage ever notifies it) on the heartbeats, the watchdog's status and plc-udp's
//! status, drained on the soak's own 10 ms clock. Every counter it reads is cumulative,
//! so a sample it misses costs nothing but resolution.

use std::collections::BTreeMap;

use efds_runtime::ports::{create_node, Ipc, Node, PassiveSubscriber, SampleService};
use serde::Serialize;
use shared_types::{PlcStatus, StageHeartbeat, StageId, WatchdogState, WatchdogStatus};

use crate::procfs::Memory;

/// The pipeline's cumulative counters at one moment.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Counters {
    /// Vehicle ticks (its loops), from its last heartbeat (about every 100 ms).
    pub ticks: u64,
    /// When that heartbeat was published, monotonic ns (0: none yet).
    pub ticks_at_ns: u64,
    /// The vehicle timer's own late wake-ups (later than one period): the floor.
    pub timer_deadline_misses: u64,
    /// Ticks whose datagram plc-udp did not send before the next tick's deadline, from
    /// its last status (every 10 ms).
    pub deadline_misses: u64,
    /// Setpoint datagrams plc-udp sent.
    pub datagrams_sent: u64,
    /// Every limit hit the watchdog counted, all kinds.
    pub watchdog_limit_hits: u64,
    /// The watchdog's state.
    pub watchdog_state: String,
}

/// The counters and every process's memory at one moment.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Snapshot {
    /// Seconds since the first window started.
    pub t_s: f64,
    /// The counters.
    pub counters: Counters,
    /// Memory of the supervisor and each of its children, by name.
    pub memory: BTreeMap<String, Memory>,
}

/// The observer's ports and the latest of everything.
pub struct Observer {
    plc: PassiveSubscriber<PlcStatus>,
    heartbeats: PassiveSubscriber<StageHeartbeat>,
    watchdog: PassiveSubscriber<WatchdogStatus>,
    latest_plc: Option<PlcStatus>,
    latest_watchdog: Option<WatchdogStatus>,
    beats: [Option<StageHeartbeat>; 6],
    _services: (
        SampleService<PlcStatus>,
        SampleService<StageHeartbeat>,
        SampleService<WatchdogStatus>,
    ),
    _node: Node<Ipc>,
}

impl Observer {
    /// Open the services under `prefix`, waiting up to 30 s for the supervisor to create
    /// them (this never creates them).
    pub fn open(prefix: &str) -> anyhow::Result<Self> {
        let node = create_node(&format!("soak-{}", std::process::id()))?;
        let wait = std::time::Duration::from_secs(30);
        let plc = SampleService::<PlcStatus>::open_waiting(&node, prefix, wait)?;
        let heartbeats = SampleService::<StageHeartbeat>::open_waiting(&node, prefix, wait)?;
        let watchdog = SampleService::<WatchdogStatus>::open_waiting(&node, prefix, wait)?;
        Ok(Self {
            plc: plc.passive_subscriber()?,
            heartbeats: heartbeats.passive_subscriber()?,
            watchdog: watchdog.passive_subscriber()?,
            latest_plc: None,
            latest_watchdog: None,
            beats: [None; 6],
            _services: (plc, heartbeats, watchdog),
            _node: node,
        })
    }

    /// Take everything queued.
    pub fn poll(&mut self) -> anyhow::Result<()> {
        while let Some(status) = self.plc.receive()? {
            self.latest_plc = Some(status);
        }
        while let Some(status) = self.watchdog.receive()? {
            self.latest_watchdog = Some(status);
        }
        while let Some(beat) = self.heartbeats.receive()? {
            if let Some(slot) = usize::try_from(beat.stage)
                .ok()
                .and_then(|i| self.beats.get_mut(i))
            {
                *slot = Some(beat);
            }
        }
        Ok(())
    }

    /// True once every stage sent a ready heartbeat.
    pub fn all_ready(&self) -> bool {
        self.beats.iter().all(|b| b.is_some_and(|b| b.ready != 0))
    }

    /// The stages that have not reported ready yet.
    pub fn not_ready(&self) -> Vec<&'static str> {
        StageId::ALL
            .iter()
            .filter(|stage| {
                usize::try_from(stage.code())
                    .ok()
                    .and_then(|i| self.beats.get(i))
                    .is_none_or(|b| b.is_none_or(|b| b.ready == 0))
            })
            .map(|stage| stage.as_str())
            .collect()
    }

    /// The counters now.
    pub fn counters(&self) -> Counters {
        let vehicle = usize::try_from(StageId::Vehicle.code())
            .ok()
            .and_then(|i| self.beats.get(i).copied().flatten());
        Counters {
            ticks: vehicle.map_or(0, |b| b.loops),
            ticks_at_ns: vehicle.map_or(0, |b| b.header.t_publish_ns),
            timer_deadline_misses: vehicle.map_or(0, |b| b.deadline_misses),
            deadline_misses: self.latest_plc.map_or(0, |p| p.send_deadline_misses),
            datagrams_sent: self.latest_plc.map_or(0, |p| p.datagrams_sent),
            watchdog_limit_hits: self
                .latest_watchdog
                .map_or(0, |w| w.limit_hits.iter().sum()),
            watchdog_state: self
                .latest_watchdog
                .and_then(|w| WatchdogState::from_code(w.state))
                .map_or("-", WatchdogState::as_str)
                .to_string(),
        }
    }
}
