//! `ik`: the inverse-kinematics stage. Woken by each platform pose from the MCA, it
//! publishes the actuator strokes and stroke velocities for the watchdog.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_ik::Ik;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::relay::run_relay;
use shared_types::{ActuatorCommand, PlatformPose, StageId};

/// The EFDS inverse-kinematics stage (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "ik", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Ik, &args.stage)?;
    let mut ik = Ik::with_tick(&context.config.platform, context.config.tick_period_s())
        .context("cannot set up the kinematics")?;
    run_relay::<PlatformPose, ActuatorCommand>(&context, |pose| ik.step(pose))
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("ik", run())
}
