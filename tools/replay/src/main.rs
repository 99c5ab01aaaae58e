//! `replay`: the EFDS cores in one thread with simulated time, for a scripted manoeuvre, a
//! recorded driver input or recorded vehicle motion (a CSV, or the `vehicle_motion` of an
//! MCAP recording), as fast as the machine allows.
//! Writes `DIR/trace.csv` (not with `--trace none`), `DIR/metrics.json` (cue quality) and
//! the PNG plots (not with `--no-plots`).

use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use clap::Parser;
use efds_config::input::{InputSourceKind, Scenario};
use efds_config::mca::McaAlgorithm;
use efds_config::platform::Mechanism;
use efds_config::Config;
use efds_mca::vestibular::VestibularModel;
use efds_recording::read::RecordingFile;
use efds_replay::motion::MotionTrack;
use efds_replay::{MotionSource, ReplayOptions, TraceFormat};
use shared_types::VehicleMotion;

/// Replay a manoeuvre or a recorded driver input through the EFDS cores offline.
#[derive(Debug, Parser)]
#[command(name = "replay", version, about)]
struct Args {
    /// The config file (TOML); without it, the built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// A scripted manoeuvre by name: double-lane-change, braking, steady-state-circle,
    /// step-steer or city (`[input] scenario`; the list is efds_config::input::Scenario).
    #[arg(long, value_name = "NAME", conflicts_with_all = ["driver_csv", "motion", "from_mcap"])]
    scenario: Option<String>,
    /// A recorded driver input (t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,...).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["motion", "from_mcap"])]
    driver_csv: Option<PathBuf>,
    /// Recorded vehicle motion in place of driver and vehicle model: a CSV with
    /// t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s
    /// (any sample rate, resampled to the tick; f_z includes gravity).
    #[arg(long, value_name = "FILE", conflicts_with = "from_mcap")]
    motion: Option<PathBuf>,
    /// Recorded vehicle motion from an EFDS recording (`supervisor --record FILE.mcap`):
    /// its `vehicle_motion` samples (time t_s, specific force at the head, body rates),
    /// re-cued as with --motion. Samples that do not decode (a NaN, recorded as null)
    /// are left out and counted on stderr; exact repeats are skipped.
    #[arg(long, value_name = "FILE.mcap")]
    from_mcap: Option<PathBuf>,
    /// The motion-cueing algorithm, overriding `[mca] algorithm`: mca1, mca2 or mpc.
    #[arg(long, value_name = "NAME")]
    mca: Option<String>,
    /// The vestibular model for the cue-quality metrics: meiry, reid-nahon or zacharias.
    #[arg(long, value_name = "NAME", default_value = "meiry")]
    vestibular: String,
    /// Simulated time to run, s (with --motion or --from-mcap: the recording's length when
    /// left out).
    #[arg(long, value_name = "SECS")]
    duration: Option<f64>,
    /// Output directory (created if missing); the trace goes to DIR/trace.csv.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The per-tick trace: csv (DIR/trace.csv, one row per tick) or none (no trace file,
    /// and no time spent formatting it; metrics.json, the plots and the summary are the
    /// same as with csv).
    #[arg(long, value_name = "FORMAT", default_value = "csv")]
    trace: String,
    /// Draw no PNG plots (metrics.json and the summary are the same as with them).
    #[arg(long)]
    no_plots: bool,
    /// post4 rigs: the posts' velocity feed-forward gain of the simulated rig, overriding
    /// `[plc_sim] post4_velocity_feedforward` (0: the dissertation's PI loop, 1: full).
    #[arg(long, value_name = "GAIN")]
    post4_feedforward: Option<f64>,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let trace = TraceFormat::from_name(&args.trace)
        .with_context(|| format!("--trace {:?}: expected {}", args.trace, TraceFormat::NAMES))?;
    let vestibular = VestibularModel::from_name(&args.vestibular).with_context(|| {
        format!(
            "--vestibular {:?}: expected one of meiry, reid-nahon, zacharias",
            args.vestibular
        )
    })?;
    let track = match &args.motion {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read the motion CSV {}", path.display()))?;
            Some(MotionTrack::parse(&text).with_context(|| format!("in {}", path.display()))?)
        }
        None => match &args.from_mcap {
            Some(path) => Some(track_from_mcap(path)?),
            None => None,
        },
    };
    let duration = match (args.duration, &track) {
        (Some(d), _) => d,
        (None, Some(track)) => track.duration_s(),
        (None, None) => bail!("--duration SECS is required (except with --motion or --from-mcap)"),
    };
    if !(duration.is_finite() && duration > 0.0 && duration <= 86_400.0) {
        bail!("--duration {duration}: expected seconds from more than 0 to 86400");
    }
    let mut config = match &args.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    if let Some(name) = &args.scenario {
        config.input.source = InputSourceKind::Scripted;
        config.input.scenario = Scenario::from_name(name).ok_or_else(|| {
            anyhow::anyhow!(
                "--scenario {name} is not allowed: expected one of {}",
                Scenario::names()
            )
        })?;
    }
    if let Some(path) = &args.driver_csv {
        config.input.source = InputSourceKind::Csv;
        config.input.csv_path = path.display().to_string();
    }
    if let Some(name) = &args.mca {
        config.mca.algorithm = match name.as_str() {
            "mca1" => McaAlgorithm::Mca1,
            "mca2" => McaAlgorithm::Mca2,
            "mpc" => McaAlgorithm::Mpc,
            other => bail!("--mca {other:?}: expected mca1, mca2 or mpc"),
        };
    }
    if let Some(gain) = args.post4_feedforward {
        config.plc_sim.post4_velocity_feedforward = gain;
    }
    config.validate()?;
    if args.post4_feedforward.is_some() && config.platform.mechanism != Mechanism::Post4 {
        bail!(
            "--post4-feedforward is for a post4 platform; this config's [platform] mechanism is {}",
            config.platform.mechanism.as_str()
        );
    }
    let csv_text = match config.input.source {
        InputSourceKind::Csv if track.is_none() => Some(
            std::fs::read_to_string(&config.input.csv_path)
                .with_context(|| format!("cannot read the driver CSV {}", config.input.csv_path))?,
        ),
        _ => None,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output directory {}", args.out.display()))?;
    let trace_path = args.out.join("trace.csv");
    let mut trace_file = match trace {
        TraceFormat::Csv => Some(BufWriter::new(
            std::fs::File::create(&trace_path)
                .with_context(|| format!("cannot create {}", trace_path.display()))?,
        )),
        TraceFormat::None => {
            note_stale(&trace_path, "--trace none");
            None
        }
    };
    let mut sink = std::io::sink();
    // The wall time of everything the run does from here: the cores' setup, the ticks
    // (with the trace), the metrics and the plots.
    let started = std::time::Instant::now();
    let source = match &track {
        Some(track) => MotionSource::Recorded(track),
        None => MotionSource::Pipeline {
            csv_text: csv_text.as_deref(),
        },
    };
    let options = ReplayOptions {
        trace,
        vestibular,
        ..ReplayOptions::default()
    };
    let out: &mut dyn Write = match &mut trace_file {
        Some(file) => file,
        None => &mut sink,
    };
    let run = efds_replay::run(&config, source, &options, duration, out)?;
    out.flush().context("cannot write the trace")?;
    drop(trace_file);
    let ticks_wall_s = started.elapsed().as_secs_f64();
    let mut metrics_wall_s = 0.0;
    let mut plots_wall_s = 0.0;
    let mut lines = Vec::new();
    if let Some(recording) = &run.recording {
        let metrics_started = std::time::Instant::now();
        let quality = efds_replay::cue_quality(recording);
        let metrics_path = args.out.join("metrics.json");
        let json = serde_json::to_string_pretty(&quality).context("cannot encode the metrics")?;
        std::fs::write(&metrics_path, json + "\n")
            .with_context(|| format!("cannot write {}", metrics_path.display()))?;
        metrics_wall_s = metrics_started.elapsed().as_secs_f64();
        lines.push(format!(
            "replay: {} ({}, {}): delay pitch {} s, f_x {} s; correlation roll {}, pitch {} -> {}",
            quality.mca,
            quality.vestibular,
            if track.is_some() {
                "recorded motion"
            } else {
                "pipeline"
            },
            show(quality.pitch.delay_s),
            show(quality.f_x.delay_s),
            show(quality.roll.correlation),
            show(quality.pitch.correlation),
            metrics_path.display()
        ));
        if args.no_plots {
            for png in efds_replay::plots::PLOT_FILES
                .into_iter()
                .chain([efds_replay::plots::STEERING_PLOT_FILE])
            {
                note_stale(&args.out.join(png), "--no-plots");
            }
            lines.push("replay: no plots (--no-plots)".to_string());
        } else {
            let plots_started = std::time::Instant::now();
            let plotted =
                efds_replay::plots::write_plots(recording, &args.out).and_then(|mut paths| {
                    if !recording.steering.is_empty() {
                        paths.push(efds_replay::plots::write_steering_plot(
                            recording, &args.out,
                        )?);
                    }
                    Ok(paths)
                });
            match plotted {
                Ok(paths) => {
                    let names: Vec<String> =
                        paths.iter().map(|p| p.display().to_string()).collect();
                    lines.push(format!("replay: plots {}", names.join(", ")));
                }
                Err(err) => eprintln!("replay: warning: no plots: {err}"),
            }
            plots_wall_s = plots_started.elapsed().as_secs_f64();
        }
    }
    if let Some(rig) = &run.rig {
        lines.extend(write_rig(rig, &args.out, args.no_plots)?);
    }
    let wall_s = started.elapsed().as_secs_f64();
    let summary = run.summary;
    println!(
        "replay: {} ticks ({:.1} s simulated) in {:.3} s wall ({:.0}x real time; setup and ticks {:.3} s, metrics {:.3} s, plots {:.3} s) -> {}",
        summary.ticks,
        duration,
        wall_s,
        duration / wall_s.max(1e-9),
        ticks_wall_s,
        metrics_wall_s,
        plots_wall_s,
        match trace {
            TraceFormat::Csv => trace_path.display().to_string(),
            TraceFormat::None => "no trace (--trace none)".to_string(),
        }
    );
    println!(
        "replay: max platform roll {:.2} deg, pitch {:.2} deg; strokes {:.4}..{:.4} m; watchdog {} ({} limit hits); lane departure warnings {} ({:.1} s)",
        summary.max_platform_roll_rad.to_degrees(),
        summary.max_platform_pitch_rad.to_degrees(),
        summary.stroke_range_m.0,
        summary.stroke_range_m.1,
        summary.final_watchdog_state.map_or("-", |s| s.as_str()),
        summary.watchdog_limit_hits,
        summary.lane_departure_warnings,
        summary.lane_departure_ticks as f64 * config.tick_period_s(),
    );
    if let Some((plans, fallbacks)) = summary.mca_plans {
        println!("replay: mpc: {plans} plans, {fallbacks} failed (stopped the tilt rate instead)");
    }
    for line in lines {
        println!("{line}");
    }
    Ok(())
}

/// The topic `--from-mcap` reads.
const VEHICLE_MOTION_TOPIC: &str = "/vehicle_motion";

/// The recorded vehicle motion of an MCAP recording as a track; undecodable samples and
/// skipped repeats are reported on stderr.
fn track_from_mcap(path: &std::path::Path) -> anyhow::Result<MotionTrack> {
    let file = RecordingFile::open(path)?;
    let (samples, undecodable) = file.samples::<VehicleMotion>(VEHICLE_MOTION_TOPIC)?;
    if undecodable > 0 {
        eprintln!(
            "replay: warning: {}: {undecodable} of {} {VEHICLE_MOTION_TOPIC} samples did not decode (a NaN or infinity, recorded as null) and are left out",
            path.display(),
            undecodable + samples.len()
        );
    }
    let made = MotionTrack::from_vehicle_motion(&samples).with_context(|| {
        format!(
            "{}, topic {VEHICLE_MOTION_TOPIC} ({} decoded samples): needs at least 2 samples with increasing t_s",
            path.display(),
            samples.len()
        )
    })?;
    if made.duplicates_skipped > 0 {
        eprintln!(
            "replay: {}: {} repeated {VEHICLE_MOTION_TOPIC} samples (same t_s and values) skipped",
            path.display(),
            made.duplicates_skipped
        );
    }
    eprintln!(
        "replay: {}: {} {VEHICLE_MOTION_TOPIC} samples, t_s {:.3}..{:.3} s",
        path.display(),
        samples.len() - made.duplicates_skipped,
        made.track.start_s(),
        made.track.start_s() + made.track.duration_s()
    );
    Ok(made.track)
}

/// A file that this run does not write but an earlier one did: said on stderr, left as it is.
fn note_stale(path: &std::path::Path, because: &str) {
    if path.exists() {
        eprintln!(
            "replay: note: {} is from an earlier run ({because} writes none; left as it is)",
            path.display()
        );
    }
}

/// post4: `rig.json`, `rig.csv` and (unless `no_plots`) `rig.png`; the summary lines.
fn write_rig(
    rig: &efds_replay::rig::RigReport,
    dir: &std::path::Path,
    no_plots: bool,
) -> anyhow::Result<Vec<String>> {
    let json_path = dir.join("rig.json");
    let json = serde_json::to_string_pretty(rig).context("cannot encode the rig report")?;
    std::fs::write(&json_path, json + "\n")
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    let csv_path = dir.join("rig.csv");
    let mut csv = BufWriter::new(
        std::fs::File::create(&csv_path)
            .with_context(|| format!("cannot create {}", csv_path.display()))?,
    );
    efds_replay::rig::write_rig_csv(&rig.series, &mut csv)
        .and_then(|()| csv.flush())
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    let percent =
        |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{:.0} %", 100.0 * v));
    let mut lines = vec![format!(
        "replay: four-post rig (feed-forward {}): body heave {:.1} mm wanted, amplitude {}, delay {} s; roll {:.2} deg, amplitude {}, delay {} s; pitch {:.2} deg, amplitude {}, delay {} s; posts saturated {} steps -> {}",
        rig.feedforward_gain,
        rig.heave.wanted_peak * 1000.0,
        percent(rig.heave.amplitude_ratio),
        show(rig.heave.delay_s),
        rig.roll.wanted_peak.to_degrees(),
        percent(rig.roll.amplitude_ratio),
        show(rig.roll.delay_s),
        rig.pitch.wanted_peak.to_degrees(),
        percent(rig.pitch.amplitude_ratio),
        show(rig.pitch.delay_s),
        rig.post_saturated_steps,
        json_path.display()
    )];
    let plot_path = dir.join(efds_replay::plots::RIG_PLOT_FILE);
    if no_plots {
        note_stale(&plot_path, "--no-plots");
    } else {
        match efds_replay::plots::write_rig_plot(&rig.series, dir) {
            Ok(path) => lines.push(format!("replay: rig plot {}", path.display())),
            Err(err) => eprintln!("replay: warning: no rig plot: {err}"),
        }
    }
    Ok(lines)
}

fn show(value: Option<f64>) -> String {
    value.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"))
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
