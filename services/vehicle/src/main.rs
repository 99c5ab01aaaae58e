//! `vehicle`: the vehicle model and the pipeline's 1 ms clock. Every tick it sleeps to an
//! absolute deadline, holds the latest driver input (which comes every 20 ms), steps the
//! model and publishes the motion at the driver's head, which wakes the MCA.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::LoopStats;
use efds_vehicle::VehicleModel;
use shared_types::{DriverInput, SampleHeader, StageId, VehicleMotion};

/// The EFDS vehicle stage (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "vehicle", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Vehicle, &args.stage)?;
    let config = &context.config;
    let prefix = context.prefix();
    let mut model = VehicleModel::from_config(config).context("cannot set up the vehicle model")?;
    let input =
        SampleService::<DriverInput>::open_or_create(&context.node, prefix)?.subscriber()?;
    let mut motion_out =
        SampleService::<VehicleMotion>::open_or_create(&context.node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;
    let mut stats = LoopStats::new()?;
    let mut held_input = DriverInput::default();
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let mut timer = PeriodicTimer::new(period_ns, monotonic_ns());
    let stale_after_ns = (config.watchdog.driver_input_stale_ms * 1e6) as u64;
    let mut stale_input = StaleInput::default();
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;
    let stop = || context.shutdown.requested();
    while !stop() {
        let tick = timer.wait(&stop);
        stats.lateness.record_ns(tick.lateness_ns());
        // Zero-order hold of the 20 ms driver input; the vehicle keeps time by its own
        // timer and never waits for the input.
        if let Some(latest) = input.receive_latest()? {
            held_input = latest;
        }
        input.clear_notifications()?;
        let (model_input, stale) = coast_if_stale(&held_input, tick.woke_ns, stale_after_ns);
        if stale_input.update(stale) {
            if stale {
                eprintln!(
                    "vehicle: the driver input is older than {} ms: throttle released, coasting",
                    config.watchdog.driver_input_stale_ms
                );
            } else {
                eprintln!(
                    "vehicle: the driver input is fresh again after {} stale ticks in all",
                    stale_input.ticks
                );
            }
        }
        let mut motion = model.step(&model_input);
        motion.header = SampleHeader::for_sample::<VehicleMotion>(tick.tick, tick.deadline_ns);
        // The vehicle's input is its timer: the wake-up time gives the lateness per tick.
        motion.header.t_input_receive_ns = tick.woke_ns;
        let published_ns = motion_out.publish(motion)?;
        stats.record_loop(published_ns.saturating_sub(tick.woke_ns));
        stats.deadline_misses = timer.deadline_misses();
        heartbeat.maybe_send(published_ns, tick.tick, &stats, false)?;
    }
    if stale_input.ticks > 0 {
        eprintln!(
            "vehicle: {} ticks ran on a stale driver input (throttle released)",
            stale_input.ticks
        );
    }
    Ok(())
}

/// The input the model gets this tick, and whether the held input is stale: older than
/// `stale_after_ns` (its publish time to `now_ns`; an unplugged wheel, a stopped input
/// process). A stale input keeps its steering, brake, clutch and gear but has its throttle
/// released, so the car coasts instead of running away. Before the first input (publish
/// time 0) nothing is held that could run away: not stale.
fn coast_if_stale(held: &DriverInput, now_ns: u64, stale_after_ns: u64) -> (DriverInput, bool) {
    let published_ns = held.header.t_publish_ns;
    let stale = published_ns != 0 && now_ns.saturating_sub(published_ns) > stale_after_ns;
    let mut input = *held;
    if stale {
        input.throttle_ratio = 0.0;
    }
    (input, stale)
}

/// Counts the ticks on a stale input and tells when the staleness changes.
#[derive(Debug, Default)]
struct StaleInput {
    stale: bool,
    ticks: u64,
}

impl StaleInput {
    /// This tick's staleness; true when it differs from the previous tick's.
    fn update(&mut self, stale: bool) -> bool {
        if stale {
            self.ticks += 1;
        }
        let changed = stale != self.stale;
        self.stale = stale;
        changed
    }
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("vehicle", run())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_input_releases_the_throttle_and_keeps_the_rest() {
        let mut held = DriverInput {
            steering_wheel_angle_rad: 0.3,
            throttle_ratio: 0.8,
            brake_ratio: 0.1,
            clutch_ratio: 0.2,
            gear: 3,
            ..DriverInput::default()
        };
        held.header.t_publish_ns = 1_000_000_000;
        let limit_ns = 200_000_000;
        // 200 ms old: still fresh, passed through unchanged.
        let (input, stale) = coast_if_stale(&held, 1_200_000_000, limit_ns);
        assert!(!stale);
        assert_eq!(input, held);
        // 200 ms + 1 ns: throttle released, steering, brake, clutch and gear kept.
        let (input, stale) = coast_if_stale(&held, 1_200_000_001, limit_ns);
        assert!(stale);
        assert_eq!(input.throttle_ratio, 0.0);
        assert_eq!(
            (
                input.steering_wheel_angle_rad,
                input.brake_ratio,
                input.clutch_ratio,
                input.gear
            ),
            (0.3, 0.1, 0.2, 3)
        );
        // Nothing received yet: not stale.
        let (_, stale) = coast_if_stale(&DriverInput::default(), 5_000_000_000, limit_ns);
        assert!(!stale);
        // The counter counts stale ticks and reports changes once.
        let mut counter = StaleInput::default();
        let changes: Vec<bool> = [false, true, true, true, false, false, true]
            .iter()
            .map(|stale| counter.update(*stale))
            .collect();
        assert_eq!(changes, [false, true, false, false, true, false, true]);
        assert_eq!(counter.ticks, 4);
    }
}
