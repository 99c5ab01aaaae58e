//! `efds-inspect FILE.mcap`: what a recording holds: duration, channels with their
//! message counts and missed samples, the watchdog's state changes with their times, the
//! limit hits by kind, the run's metadata and attachments. `--json` prints the same as
//! JSON; `--csv DIR` writes each channel to `DIR/<topic>.csv`; `--png DIR` draws the
//! figures replay draws (roll_pitch.png, perceived.png, strokes.png) from the recorded
//! vehicle motion, platform pose and strokes, and latency.png (end to end per tick, to the
//! watchdog's publish; the hops below), see [`efds_inspect`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_mca::vestibular::VestibularModel;
use efds_recording::read::RecordingFile;

/// Summarise an EFDS recording (MCAP) and export its channels.
#[derive(Debug, Parser)]
#[command(name = "efds-inspect", version, about)]
struct Args {
    /// The recording.
    file: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Write every channel to DIR/<topic>.csv (created if missing).
    #[arg(long, value_name = "DIR")]
    csv: Option<PathBuf>,
    /// Draw roll_pitch.png, perceived.png, strokes.png and latency.png into DIR (created
    /// if missing), with the recording's config (its config.toml attachment).
    #[arg(long, value_name = "DIR")]
    png: Option<PathBuf>,
    /// The vestibular model for perceived.png (with --png): meiry, reid-nahon or
    /// zacharias.
    #[arg(long, value_name = "NAME", default_value = "meiry", requires = "png")]
    vestibular: String,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let vestibular = VestibularModel::from_name(&args.vestibular).with_context(|| {
        format!(
            "--vestibular {:?}: expected one of meiry, reid-nahon, zacharias",
            args.vestibular
        )
    })?;
    let file = RecordingFile::open(&args.file)?;
    let summary = file.summary()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {:.3} s, {} messages, missed samples: {}{}",
            summary.path,
            summary.duration_s,
            summary.messages,
            summary.missed_total.map_or_else(
                || "not recorded (the file did not end cleanly)".to_string(),
                |n| n.to_string()
            ),
            summary
                .stopped_early
                .as_ref()
                .map_or_else(String::new, |why| format!("; stopped early: {why}"))
        );
        for (key, value) in &summary.run {
            println!("  {key} = {value}");
        }
        println!(
            "  {:<26} {:<28} {:>9} {:>8} {:>9}",
            "channel", "schema", "messages", "missed", "rate Hz"
        );
        for channel in &summary.channels {
            println!(
                "  {:<26} {:<28} {:>9} {:>8} {:>9.1}",
                channel.topic,
                channel.schema,
                channel.messages,
                channel
                    .missed
                    .map_or_else(|| "-".to_string(), |n| n.to_string()),
                channel.rate_hz
            );
        }
        println!(
            "  watchdog: first recorded state {}; state changes:",
            summary.initial_state.as_deref().unwrap_or("-")
        );
        for change in &summary.state_changes {
            println!(
                "    t={:>9.3} s  {} -> {} ({}{})",
                change.t_s,
                change.from,
                change.to,
                change.reason,
                change
                    .fault_limit
                    .as_ref()
                    .map_or_else(String::new, |k| format!(", fault kind {k}"))
            );
        }
        if summary.limit_hits.is_empty() {
            println!("  limit hits: none");
        } else {
            let hits: Vec<String> = summary
                .limit_hits
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            println!("  limit hits: {}", hits.join(", "));
        }
        let attachments: Vec<String> = summary
            .attachments
            .iter()
            .map(|(name, bytes)| format!("{name} ({bytes} bytes)"))
            .collect();
        println!("  attachments: {}", attachments.join(", "));
    }
    if let Some(dir) = &args.csv {
        let files = file.export_csv(dir)?;
        eprintln!(
            "efds-inspect: {} CSV files in {}",
            files.len(),
            dir.display()
        );
    }
    if let Some(dir) = &args.png {
        write_png(&file, &args.file, dir, vestibular)?;
    }
    Ok(())
}

fn write_png(
    file: &RecordingFile,
    path: &std::path::Path,
    dir: &std::path::Path,
    vestibular: VestibularModel,
) -> anyhow::Result<()> {
    let name = path.display().to_string();
    let (config, note) = efds_inspect::recorded_config(file, path);
    if let Some(note) = note {
        eprintln!("efds-inspect: {name}: {note}");
    }
    let samples = efds_inspect::chain_samples(file)?;
    for (topic, n) in &samples.undecodable {
        eprintln!(
            "efds-inspect: warning: {name}: {n} {topic} samples did not decode (a NaN or infinity, recorded as null) and are left out of the figures"
        );
    }
    let figures = efds_inspect::figures(&name, &config, &samples, vestibular)?;
    let aligned = &figures.aligned;
    eprintln!(
        "efds-inspect: {} ticks aligned (vehicle motion, platform pose, strokes from {}); {} vehicle ticks without a platform pose or strokes (before every stage ran, or missed samples), {} out of order",
        aligned.recording.t_s.len(),
        figures.strokes_topic,
        aligned.unmatched_ticks,
        aligned.out_of_order_ticks
    );
    let paths = efds_inspect::write_png(&figures, dir)?;
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    eprintln!("efds-inspect: plots {}", names.join(", "));
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("efds-inspect", run())
}
