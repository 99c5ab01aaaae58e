//! `efds-inspect FILE.mcap`: what a recording holds: duration, channels with their
//! message counts and missed samples, the watchdog's state changes with their times, the
//! limit hits by kind, the run's metadata and attachments. `--json` prints the same as
//! JSON; `--csv DIR` writes each channel to `DIR/<topic>.csv`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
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
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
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
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("efds-inspect", run())
}
