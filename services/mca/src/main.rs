//! `mca`: motion cueing. Woken by each vehicle motion sample, it publishes the wanted
//! platform pose for the IK.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_mca::Mca;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::relay::run_relay;
use shared_types::{PlatformPose, StageId, VehicleMotion};

/// The EFDS motion-cueing stage (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "mca", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Mca, &args.stage)?;
    context.config.mca.check_live()?;
    let mut mca = Mca::new(&context.config.mca, context.config.tick_period_s())
        .context("cannot set up the motion-cueing algorithm")?;
    run_relay::<VehicleMotion, PlatformPose>(&context, |motion| mca.step(motion))
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("mca", run())
}
