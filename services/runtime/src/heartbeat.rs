//! The liveness sample every stage sends to the supervisor about every 100 ms.

use shared_types::{SampleHeader, StageHeartbeat, StageId};

use crate::cli::StageContext;
use crate::placement::PlacementOutcome;
use crate::ports::{PortError, SamplePublisher, SampleService};
use crate::stats::LoopStats;

/// Heartbeat period, ns.
pub const HEARTBEAT_PERIOD_NS: u64 = 100_000_000;

/// Sends [`StageHeartbeat`]s at most every [`HEARTBEAT_PERIOD_NS`].
pub struct HeartbeatSender {
    publisher: SamplePublisher<StageHeartbeat>,
    stage: StageId,
    placement: PlacementOutcome,
    next_ns: u64,
}

impl HeartbeatSender {
    /// Open the heartbeat service for this stage.
    pub fn new(context: &StageContext) -> Result<Self, PortError> {
        let service =
            SampleService::<StageHeartbeat>::open_or_create(&context.node, context.prefix())?;
        Ok(Self {
            publisher: service.publisher()?,
            stage: context.stage,
            placement: context.placement,
            next_ns: 0,
        })
    }

    /// Send a heartbeat if one is due at `now_ns` (or at once when `force`).
    pub fn maybe_send(
        &mut self,
        now_ns: u64,
        last_tick: u64,
        stats: &LoopStats,
        force: bool,
    ) -> Result<(), PortError> {
        if !force && now_ns < self.next_ns {
            return Ok(());
        }
        self.next_ns = now_ns + HEARTBEAT_PERIOD_NS;
        let heartbeat = StageHeartbeat {
            header: SampleHeader::for_sample::<StageHeartbeat>(last_tick, now_ns),
            loops: stats.loops,
            deadline_misses: stats.deadline_misses,
            loop_time_p99_ns: stats.loop_time.quantile_ns(0.99),
            loop_time_max_ns: stats.loop_time.max_ns(),
            lateness_p99_ns: stats.lateness.quantile_ns(0.99),
            lateness_max_ns: stats.lateness.max_ns(),
            stage: self.stage.code(),
            pid: std::process::id(),
            cpu: self
                .placement
                .cpu
                .map_or(-1, |cpu| i32::try_from(cpu).unwrap_or(-1)),
            policy: self.placement.policy.code(),
            priority: self.placement.priority,
            ready: 1,
        };
        self.publisher.publish(heartbeat).map(|_| ())
    }
}
