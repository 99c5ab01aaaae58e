//! `input`: the driver. Every input period (20 ms) it runs the scripted driver or the CSV
//! playback on the latest vehicle motion and publishes the driver's controls.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_config::input::InputSourceKind;
use efds_input::InputCore;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::LoopStats;
use shared_types::{DriverInput, StageId, VehicleMotion};

/// The EFDS driver-input stage (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "input", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Input, &args.stage)?;
    let config = &context.config;
    let csv_text = match config.input.source {
        InputSourceKind::Csv => Some(
            std::fs::read_to_string(&config.input.csv_path).with_context(|| {
                format!("cannot read input.csv_path = {:?}", config.input.csv_path)
            })?,
        ),
        _ => None,
    };
    let mut core = InputCore::new(
        &config.input,
        config.vehicle.steering_ratio,
        csv_text.as_deref(),
    )
    .context("cannot set up the driver input")?;
    let prefix = context.prefix();
    let motion =
        SampleService::<VehicleMotion>::open_or_create(&context.node, prefix)?.subscriber()?;
    let mut input_out =
        SampleService::<DriverInput>::open_or_create(&context.node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;
    let mut stats = LoopStats::new()?;
    let period_ns = u64::from(config.pipeline.input_period_ms) * 1_000_000;
    let period_s = period_ns as f64 * 1e-9;
    let mut latest_motion: Option<VehicleMotion> = None;
    let mut timer = PeriodicTimer::new(period_ns, monotonic_ns());
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;
    let stop = || context.shutdown.requested();
    while !stop() {
        let tick = timer.wait(&stop);
        stats.lateness.record_ns(tick.lateness_ns());
        if let Some(sample) = motion.receive_latest()? {
            latest_motion = Some(sample);
        }
        motion.clear_notifications()?;
        // Scenario time counts input periods from the start of this process.
        let t_s = (tick.tick - 1) as f64 * period_s;
        let sample = core.step(t_s, latest_motion.as_ref());
        let published_ns = input_out.publish(sample)?;
        stats.record_loop(published_ns.saturating_sub(tick.woke_ns));
        stats.deadline_misses = timer.deadline_misses();
        heartbeat.maybe_send(published_ns, sample.header.tick, &stats, false)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("input", run())
}
