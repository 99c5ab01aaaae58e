//! The loop of an event-driven stage (mca, ik): woken by its input, it runs its core on
//! every input sample in order and publishes the result with the input's tick and origin,
//! the input's publish time and the time this stage received it.

use core::time::Duration;

use shared_types::{Carried, SampleHeader};

use crate::cli::StageContext;
use crate::clock::monotonic_ns;
use crate::heartbeat::HeartbeatSender;
use crate::ports::SampleService;
use crate::stats::LoopStats;

/// How long a stage blocks waiting for input before it checks for a stop request and
/// sends a heartbeat (not a clock: iceoryx2 rounds it to whole milliseconds).
pub const IDLE_WAIT: Duration = Duration::from_millis(50);

/// Run `step` on every sample of `I` until SIGINT/SIGTERM, publishing each `O`.
///
/// A sample processed after the next tick's deadline (origin + one period) counts as a
/// deadline miss.
pub fn run_relay<I: Carried, O: Carried>(
    context: &StageContext,
    mut step: impl FnMut(&I) -> O,
) -> anyhow::Result<()> {
    let prefix = context.prefix();
    let input = SampleService::<I>::open_or_create(&context.node, prefix)?.subscriber()?;
    let mut output = SampleService::<O>::open_or_create(&context.node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(context)?;
    let period_ns = u64::from(context.config.pipeline.tick_period_us) * 1000;
    let mut stats = LoopStats::new()?;
    let mut last_tick = 0;
    heartbeat.maybe_send(monotonic_ns(), last_tick, &stats, true)?;
    while !context.shutdown.requested() {
        input.wait(IDLE_WAIT)?;
        while let Some(sample) = input.receive()? {
            let started_ns = monotonic_ns();
            let header = *sample.header();
            let mut result = step(&sample);
            // The hop from the upstream stage to this one travels with the sample.
            *result.header_mut() = SampleHeader::relayed::<O>(&header, started_ns);
            let published_ns = output.publish(result)?;
            stats.record_loop(published_ns.saturating_sub(started_ns));
            if published_ns > header.t_origin_ns + period_ns {
                stats.deadline_misses += 1;
            }
            last_tick = header.tick;
        }
        heartbeat.maybe_send(monotonic_ns(), last_tick, &stats, false)?;
    }
    Ok(())
}
