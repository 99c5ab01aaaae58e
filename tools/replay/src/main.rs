//! `replay`: the EFDS cores in one thread with simulated time, for a scripted manoeuvre or
//! a recorded driver input, as fast as the machine allows. Writes `DIR/trace.csv`.

use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use clap::Parser;
use efds_config::input::InputSourceKind;
use efds_config::Config;

/// Replay a manoeuvre or a recorded driver input through the EFDS cores offline.
#[derive(Debug, Parser)]
#[command(name = "replay", version, about)]
struct Args {
    /// The config file (TOML); without it, the built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// A scripted manoeuvre by name (e.g. double-lane-change, braking).
    #[arg(long, value_name = "NAME", conflicts_with = "driver_csv")]
    scenario: Option<String>,
    /// A recorded driver input (t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,...).
    #[arg(long, value_name = "FILE")]
    driver_csv: Option<PathBuf>,
    /// Simulated time to run, s.
    #[arg(long, value_name = "SECS")]
    duration: f64,
    /// Output directory (created if missing); the trace goes to DIR/trace.csv.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 86_400.0) {
        bail!(
            "--duration {}: expected seconds from more than 0 to 86400",
            args.duration
        );
    }
    let mut config = match &args.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    if let Some(name) = &args.scenario {
        config.input.source = InputSourceKind::Scripted;
        config.input.scenario = name.clone();
    }
    if let Some(path) = &args.driver_csv {
        config.input.source = InputSourceKind::Csv;
        config.input.csv_path = path.display().to_string();
    }
    config.validate()?;
    let csv_text = match config.input.source {
        InputSourceKind::Csv => Some(
            std::fs::read_to_string(&config.input.csv_path)
                .with_context(|| format!("cannot read the driver CSV {}", config.input.csv_path))?,
        ),
        _ => None,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output directory {}", args.out.display()))?;
    let trace_path = args.out.join("trace.csv");
    let file = std::fs::File::create(&trace_path)
        .with_context(|| format!("cannot create {}", trace_path.display()))?;
    let mut writer = BufWriter::new(file);
    let started = std::time::Instant::now();
    let summary =
        efds_replay::run_replay(&config, csv_text.as_deref(), args.duration, &mut writer)?;
    std::io::Write::flush(&mut writer).context("cannot write the trace")?;
    let wall_s = started.elapsed().as_secs_f64();
    println!(
        "replay: {} ticks ({:.1} s simulated) in {:.2} s wall ({:.0}x real time) -> {}",
        summary.ticks,
        args.duration,
        wall_s,
        args.duration / wall_s.max(1e-9),
        trace_path.display()
    );
    println!(
        "replay: max platform roll {:.2} deg, pitch {:.2} deg; strokes {:.4}..{:.4} m; watchdog {} ({} limit hits)",
        summary.max_platform_roll_rad.to_degrees(),
        summary.max_platform_pitch_rad.to_degrees(),
        summary.stroke_range_m.0,
        summary.stroke_range_m.1,
        summary.final_watchdog_state.map_or("-", |s| s.as_str()),
        summary.watchdog_limit_hits
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("replay: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
