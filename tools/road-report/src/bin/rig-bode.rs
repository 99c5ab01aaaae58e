//! `rig-bode`: the Bode plot of one hydraulic post of the four-post rig in its position
//! loop, from swept-sine simulations (docs/models.md §7): a small (5 mm) and a manoeuvre
//! (100 mm) amplitude, each without and with velocity feed-forward.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use clap::Parser;
use efds_ride::hydraulic::PostActuatorParams;
use efds_road_report::bode::{sweep, write_bode_png, BodeCurve};

/// Frequency response of a rig post (ZXH63/28-250 on its servo valve, PI loop, ±1 V).
#[derive(Debug, Parser)]
#[command(name = "rig-bode", version)]
struct Cli {
    /// Write the Bode plot here.
    #[arg(long, value_name = "FILE.png")]
    png: Option<PathBuf>,
    /// Print the curves as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Lowest frequency, Hz.
    #[arg(long, default_value_t = 0.1)]
    from_hz: f64,
    /// Highest frequency, Hz.
    #[arg(long, default_value_t = 10.0)]
    to_hz: f64,
    /// Frequencies per curve (log-spaced).
    #[arg(long, default_value_t = 25)]
    points: usize,
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    if !(cli.from_hz.is_finite()
        && cli.from_hz >= 0.01
        && cli.to_hz <= 50.0
        && cli.to_hz > cli.from_hz)
    {
        bail!(
            "--from-hz {} --to-hz {} is not allowed: expected 0.01 <= from < to <= 50 Hz",
            cli.from_hz,
            cli.to_hz
        );
    }
    if !(2..=200).contains(&cli.points) {
        bail!("--points {} is not allowed: expected 2 to 200", cli.points);
    }
    let params = PostActuatorParams::default();
    let curves: Vec<BodeCurve> = [(0.005, false), (0.005, true), (0.1, false), (0.1, true)]
        .iter()
        .map(|&(amplitude, ff)| sweep(params, amplitude, ff, cli.from_hz, cli.to_hz, cli.points))
        .collect();
    if cli.json {
        println!("{}", serde_json::to_string_pretty(&curves)?);
    } else {
        for curve in &curves {
            let at = |f: f64| {
                let i = curve
                    .frequency_hz
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (a.1 - f).abs().total_cmp(&(b.1 - f).abs()))
                    .map_or(0, |(i, _)| i);
                format!(
                    "{:.2} Hz {:+.1} dB {:+.0}°",
                    curve.frequency_hz[i], curve.gain_db[i], curve.phase_deg[i]
                )
            };
            println!(
                "{:<24} -3 dB at {:>9} | {} | {} | {}",
                curve.name,
                curve
                    .minus_3_db_hz
                    .map_or_else(|| "beyond".into(), |f| format!("{f:.2} Hz")),
                at(0.5),
                at(1.0),
                at(2.0)
            );
        }
    }
    if let Some(path) = &cli.png {
        write_bode_png(&curves, path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("rig-bode: wrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(&Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("rig-bode: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
