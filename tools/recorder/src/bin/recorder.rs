//! `recorder`: records every sample of every service of a running pipeline to an MCAP
//! file, off the 1 ms path: passive subscribers with the service's largest buffer
//! (256 samples), drained every `[recording] poll_period_ms` on a normal-priority thread
//! on the supervisor's CPU; no listener, so no stage ever wakes it or waits for it.
//!
//! It ends on SIGTERM/SIGINT (or when its supervisor dies): a last drain, the
//! missed-sample counts into the file's metadata, the supervisor's report attached
//! (`--report-from`, when that file exists by then), the file's summary and footer; then
//! `--summary` gets the counts as JSON for the supervisor's report. A write error (a full
//! disk) ends the recording at once with a message and exit status 1; the pipeline does
//! not notice.

use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use efds_recording::taps::{open_taps, realtime_minus_monotonic_ns, SampleSink};
use efds_recording::write::{ChannelCounts, RecordError, Recording, RunInfo};
use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, PortError};
use efds_runtime::signals::ShutdownFlag;
use serde::Serialize;
use shared_types::Sample;

/// Record a running EFDS pipeline to MCAP.
#[derive(Debug, Parser)]
#[command(name = "recorder", version, about)]
struct Args {
    /// The pipeline's config file; default: built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Override `[pipeline] service_prefix`.
    #[arg(long, value_name = "PREFIX")]
    prefix: Option<String>,
    /// The MCAP file to write (replaced if it exists).
    #[arg(long, value_name = "FILE.mcap")]
    out: PathBuf,
    /// Write the per-channel counts and the outcome as JSON here at the end.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Attach this JSON file (the supervisor's report) at the end, if it exists by then.
    #[arg(long, value_name = "FILE.json")]
    report_from: Option<PathBuf>,
    /// How long to wait for the pipeline's services, s.
    #[arg(long, default_value_t = 10.0)]
    wait_s: f64,
}

/// The recording as the taps' sink.
struct Sink(Recording<BufWriter<std::fs::File>>);

#[derive(Debug, thiserror::Error)]
enum Failure {
    #[error(transparent)]
    Port(#[from] PortError),
    #[error(transparent)]
    Record(#[from] RecordError),
}

impl SampleSink for Sink {
    type Error = Failure;
    fn put<S: Sample + Serialize>(
        &mut self,
        index: usize,
        publisher: u128,
        sample: &S,
    ) -> Result<(), Failure> {
        Ok(self.0.write(index, publisher, sample)?)
    }
}

/// What `--summary` gets.
#[derive(Debug, Serialize)]
struct Outcome<'a> {
    path: String,
    /// "ok", or why the recording stopped early.
    outcome: String,
    messages: u64,
    missed: u64,
    channels: &'a [ChannelCounts],
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let shutdown = ShutdownFlag::install().context("cannot install SIGINT/SIGTERM handlers")?;
    let (counts, outcome) = match record(&args, &shutdown) {
        Ok(done) => done,
        Err(err) => (Vec::new(), format!("{err:#}")),
    };
    let ok = outcome == "ok";
    if !ok {
        eprintln!(
            "recorder: error: {outcome}: the recording {} stopped (the pipeline goes on)",
            args.out.display()
        );
    }
    if let Some(path) = &args.summary {
        let summary = Outcome {
            path: args.out.display().to_string(),
            outcome,
            messages: counts.iter().map(|c| c.messages).sum(),
            missed: counts.iter().map(|c| c.missed).sum(),
            channels: &counts,
        };
        let text = serde_json::to_string_pretty(&summary)?;
        std::fs::write(path, text + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if ok {
        return Ok(());
    }
    // The recording ended early: hold on until told to stop, so that the supervisor sees
    // one outcome at the end, not a side process gone midway.
    while !shutdown.requested() {
        std::thread::sleep(Duration::from_millis(100));
    }
    anyhow::bail!("the recording stopped early")
}

/// Record until SIGTERM or a failure; the counts and "ok" or why it stopped early.
fn record(args: &Args, shutdown: &ShutdownFlag) -> anyhow::Result<(Vec<ChannelCounts>, String)> {
    if !(args.wait_s.is_finite() && args.wait_s > 0.0 && args.wait_s <= 600.0) {
        anyhow::bail!("--wait-s {}: expected seconds in (0, 600]", args.wait_s);
    }
    let config = efds_runtime::cli::load_config(args.config.as_deref(), args.prefix.as_deref())?;
    let config_toml = match &args.config {
        Some(path) => std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the config {}", path.display()))?,
        None => "# built-in defaults (config/default.toml)\n".to_string(),
    };
    quiet_iceoryx2_logging();
    let prefix = config.pipeline.service_prefix.clone();
    let node = create_node(&format!("recorder-{}", std::process::id()))?;
    let mut taps = open_taps::<Sink>(&node, &prefix, Duration::from_secs_f64(args.wait_s))
        .context("cannot open the pipeline's services")?;
    efds_runtime::apply_placement("recorder", &config.placement.supervisor);
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let info = RunInfo {
        prefix: prefix.clone(),
        git_version: env!("EFDS_GIT_VERSION").to_string(),
        config_path: args
            .config
            .as_ref()
            .map_or_else(String::new, |p| p.display().to_string()),
        config_toml,
        realtime_minus_monotonic_ns: realtime_minus_monotonic_ns(),
        t_start_monotonic_ns: monotonic_ns(),
    };
    let mut sink = Sink(
        Recording::create(BufWriter::with_capacity(1 << 20, file), &info)
            .context("cannot start the recording")?,
    );
    let period = Duration::from_millis(u64::from(config.recording.poll_period_ms));
    let mut failure: Option<String> = None;
    loop {
        let stopping = shutdown.requested();
        for (index, tap) in taps.iter_mut().enumerate() {
            if let Err(err) = tap.drain(index, &mut sink) {
                // With its causes: the I/O error under the writer's is the one that says
                // "No space left on device".
                failure = Some(format!("{:#}", anyhow::Error::from(err)));
                break;
            }
        }
        if stopping || failure.is_some() {
            break;
        }
        std::thread::sleep(period);
    }
    drop(taps);
    let report = args
        .report_from
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok());
    let recording = sink.0;
    let counts = recording.counts();
    Ok(
        match (
            recording.finish(report.as_deref(), failure.as_deref()),
            failure,
        ) {
            (Ok(counts), None) => (counts, "ok".to_string()),
            (Ok(counts), Some(why)) => (counts, why),
            (Err(err), None) => (counts, format!("cannot finish the file: {err}")),
            (Err(err), Some(why)) => (counts, format!("{why}; cannot finish the file: {err}")),
        },
    )
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("recorder", run())
}
