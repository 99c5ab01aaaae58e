//! `mca-design`: chooses the motion-cueing gains and the heave corner for a rig and its
//! thresholds by simulating worst-case step responses (see the library's docs), and prints
//! the `[mca]` keys it chose with the evidence for each.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_config::Config;
use efds_mca_design::{design, toml_lines, WorstCase};

/// Design the `[mca]` gains by simulation.
#[derive(Debug, Parser)]
#[command(name = "mca-design", version, about)]
struct Args {
    /// The config whose `[mca]` gives orders, corners, dampings, limits and thresholds
    /// (and whose `[pipeline]` gives the tick); without it, the built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Worst-case step of longitudinal / lateral specific force, g.
    #[arg(long, default_value_t = 0.5)]
    horizontal_step_g: f64,
    /// Worst-case sustained acceleration, m/s².
    #[arg(long, default_value_t = 3.0)]
    sustained_m_s2: f64,
    /// Worst-case vertical step, g.
    #[arg(long, default_value_t = 0.5)]
    vertical_step_g: f64,
    /// Roll / pitch rate step the onset channels are verified with, deg/s.
    #[arg(long, default_value_t = 10.0)]
    rate_step_deg_s: f64,
    /// Fraction of `heave_limit_m` the vertical step may use.
    #[arg(long, default_value_t = 0.85)]
    heave_margin: f64,
    /// Amplitude of the weave MCA 2's coupling is sized for, g.
    #[arg(long, default_value_t = 0.7)]
    weave_g: f64,
    /// Frequency of that weave, Hz.
    #[arg(long, default_value_t = 0.4)]
    weave_hz: f64,
    /// Length of each simulated step response, s.
    #[arg(long, default_value_t = 30.0)]
    duration: f64,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let config = match &args.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    let worst = WorstCase {
        horizontal_step_g: args.horizontal_step_g,
        sustained_m_s2: args.sustained_m_s2,
        vertical_step_g: args.vertical_step_g,
        rate_step_deg_s: args.rate_step_deg_s,
        heave_margin: args.heave_margin,
        duration_s: args.duration,
        weave_g: args.weave_g,
        weave_hz: args.weave_hz,
        tick_period_s: config.tick_period_s(),
    };
    let result = design(&config.mca, &worst).context("design failed")?;
    for finding in &result.findings {
        println!("# {} = {}: {}", finding.key, finding.value, finding.note);
    }
    println!("[mca]");
    print!("{}", toml_lines(&result));
    if result.params == config.mca {
        println!("# = the [mca] section given (nothing to change)");
    } else {
        println!("# differs from the [mca] section given: replace the keys above");
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("mca-design: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
