//! `road-report`: ride comfort on an ISO 8608 road at a constant speed: the seat and head
//! vertical acceleration (rms), their spectra, the vibration level in pal and vibrar with
//! the DIN 4150 category; optionally the generated profile as CSV and the spectra as PNG.
//!
//! `road-report --class C --speed-m-s 20 --duration-s 120 [--seed N] [--profile-csv FILE] [--png FILE] [--json]`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_ride::road::RoadClass;
use efds_road_report::{
    plot::write_spectra_png, report, road_of, simulate, spectra, text, write_profile_csv,
    RideOptions, RigMode,
};

fn parse_class(value: &str) -> Result<RoadClass, String> {
    RoadClass::from_letter(value).ok_or_else(|| {
        format!("`{value}` is not an ISO 8608 road class: expected one of A, B, C, D, E, F, G, H")
    })
}

/// Ride comfort on an ISO 8608 road (seven-DOF body, seated human, DIN 4150 level).
#[derive(Debug, Parser)]
#[command(name = "road-report", version, about)]
struct Args {
    /// ISO 8608 road class, A (very good) … H.
    #[arg(long, value_parser = parse_class)]
    class: RoadClass,
    /// Constant driving speed, m/s (0 < v ≤ 70).
    #[arg(long)]
    speed_m_s: f64,
    /// Length of the analysed run, s (10–3600; after 5 s of warm-up).
    #[arg(long)]
    duration_s: f64,
    /// Seed of the random profile.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the profile under the front axle, `t_s, x_m, z_left_m, z_right_m`, at the model step.
    #[arg(long, value_name = "FILE")]
    profile_csv: Option<PathBuf>,
    /// Write a PNG of the spectra.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Also play the road through the four-post rig (inverse comfort model, hydraulic
    /// posts, the car on them): seat and head on the rig against the road's.
    #[arg(long)]
    rig: bool,
    /// With --rig: the posts with velocity feed-forward.
    #[arg(long, requires = "rig")]
    rig_feedforward: bool,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let options = RideOptions {
        class: args.class,
        speed_m_s: args.speed_m_s,
        duration_s: args.duration_s,
        seed: args.seed,
        rig: match (args.rig, args.rig_feedforward) {
            (false, _) => RigMode::Off,
            (true, false) => RigMode::Posts,
            (true, true) => RigMode::PostsFeedforward,
        },
    };
    options.validate()?;
    let road = road_of(&options).context("cannot build the road")?;
    let ride = simulate(&road, &options)?;
    let spectra = spectra(&ride, options.speed_m_s)?;
    let report = report(&options, &ride, &spectra);
    if let Some(path) = &args.profile_csv {
        write_profile_csv(&ride, path)?;
    }
    if let Some(path) = &args.png {
        let title = format!(
            "class {:?}, {} m/s, {} s, seed {}",
            options.class, options.speed_m_s, options.duration_s, options.seed
        );
        write_spectra_png(&spectra, options.class, &title, path)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", text(&report));
        if let Some(path) = &args.profile_csv {
            println!("profile: {}", path.display());
        }
        if let Some(path) = &args.png {
            println!("spectra: {}", path.display());
        }
    }
    if report.distance_m > report.profile_period_m {
        eprintln!(
            "road-report: note: {:.0} m driven is more than the profile period {:.0} m: the road repeats",
            report.distance_m, report.profile_period_m
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("road-report: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
