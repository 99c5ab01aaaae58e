//! `kinematics`: inverse and forward kinematics, the workspace and the double-lane-change
//! strokes of any EFDS mechanism, from a TOML file with a `[platform]` table (the main
//! config included). Poses are relative to neutral; Euler angles as in docs/models.md §0.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use efds_kinematics::{
    build_ik, double_lane_change, fk_report, ik_report, load_geometry, parse_pose, parse_strokes,
    plot, workspace,
};

/// Kinematics of an EFDS motion platform.
#[derive(Debug, Parser)]
#[command(name = "kinematics", version)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inverse kinematics of one pose: legs, strokes, parasitic motion, verdict (JSON).
    Ik {
        /// TOML file with a [platform] table.
        #[arg(long)]
        geometry: PathBuf,
        /// e.g. heave_m=0.05,roll_deg=3,pitch_deg=-2[,yaw_deg=..,surge_m=..,sway_m=..]
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
    },
    /// Forward kinematics: the pose of measured strokes (JSON).
    Fk {
        /// TOML file with a [platform] table.
        #[arg(long)]
        geometry: PathBuf,
        /// One stroke per actuator, m, comma-separated.
        #[arg(long = "strokes-m", allow_hyphen_values = true)]
        strokes_m: String,
    },
    /// Sweep the pose space: the range of each DOF alone and roll × pitch at a few heaves.
    Workspace {
        /// TOML file with a [platform] table.
        #[arg(long)]
        geometry: PathBuf,
        /// Draw the reachable roll × pitch region to this PNG.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Strokes and stroke velocities for the platform poses of a replay (default config:
    /// the double lane change) on this geometry.
    Dlc {
        /// TOML file with a [platform] table.
        #[arg(long)]
        geometry: PathBuf,
        /// Simulated seconds.
        #[arg(long, default_value_t = 30.0)]
        duration_s: f64,
    },
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let output = match args.command {
        Command::Ik { geometry, pose } => {
            let params = load_geometry(&geometry)?;
            let mut ik = build_ik(&params, &geometry)?;
            let pose = parse_pose(&pose)?;
            ik_report(&mut ik, &pose)
        }
        Command::Fk {
            geometry,
            strokes_m,
        } => {
            let params = load_geometry(&geometry)?;
            let mut ik = build_ik(&params, &geometry)?;
            let strokes = parse_strokes(&strokes_m)?;
            fk_report(&mut ik, &strokes)?
        }
        Command::Workspace { geometry, png } => {
            let params = load_geometry(&geometry)?;
            let mut ik = build_ik(&params, &geometry)?;
            let sweep = workspace(&mut ik);
            if let Some(png) = png {
                if !plot::draw_workspace(&sweep, &png)? {
                    eprintln!(
                        "kinematics: warning: no DejaVu font found; {} has no labels",
                        png.display()
                    );
                }
            }
            serde_json::to_value(&sweep).context("cannot encode the workspace")?
        }
        Command::Dlc {
            geometry,
            duration_s,
        } => {
            if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 3600.0) {
                anyhow::bail!("--duration-s {duration_s} is not allowed: expected 0 < s <= 3600");
            }
            let params = load_geometry(&geometry)?;
            let mut ik = build_ik(&params, &geometry)?;
            double_lane_change(&mut ik, &efds_config::Config::default(), duration_s)?
        }
    };
    let text = serde_json::to_string_pretty(&output).context("cannot encode JSON")?;
    println!("{text}");
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("kinematics: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
