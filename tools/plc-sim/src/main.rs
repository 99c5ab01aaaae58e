//! `plc-sim`: a simulated PLC on UDP, the independent judge of what plc-udp sends.
//!
//! Listens on `[plc].plc_address`, answers to `[plc].host_address`, in `[plc].format`;
//! the rig from `[platform]`, the model and limits from `[plc_sim]`. Stops on SIGINT,
//! SIGTERM or `--duration`, prints a summary and writes the JSON report (`--report`),
//! also when it stops on an error. SIGUSR1 restarts the arrival timing (latency and
//! period jitter of the datagrams, `arrival_timing` in the report) from that moment.
//! `--interval-log FILE` (or the environment variable `EFDS_PLC_SIM_INTERVAL_LOG`, for a
//! plc-sim the supervisor starts) writes the end-to-end latency as an HdrHistogram
//! interval log, one histogram per `--interval-ms` (interval_log.rs).

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use efds_config::Config;
use efds_plc_sim::interval_log::IntervalLog;
use efds_plc_sim::{serve_with_log, ExitReason, PlcSim, ServeOutcome, SimSettings};
use serde::Serialize;

/// A simulated PLC speaking EFDS protocol v1 (or the bare format) on UDP.
#[derive(Debug, Parser)]
#[command(name = "plc-sim", version)]
struct Cli {
    /// The EFDS config file (default: the built-in defaults).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Address to listen on (default: plc.plc_address).
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Address the status datagrams go to (default: plc.host_address).
    #[arg(long, value_name = "ADDR")]
    reply_to: Option<SocketAddr>,
    /// Write the JSON report here when it stops.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_name = "SECS")]
    duration: Option<f64>,
    /// Write the end-to-end latency of every timed datagram as an HdrHistogram interval
    /// log here (default: the file named by EFDS_PLC_SIM_INTERVAL_LOG, if set; else none).
    #[arg(long, value_name = "FILE")]
    interval_log: Option<PathBuf>,
    /// Length of one interval of the interval log, ms (10 to 3600000).
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    interval_ms: u64,
}

/// The environment variable that asks for the interval log when plc-sim is started by
/// the supervisor (which passes only --config and --report).
const INTERVAL_LOG_ENV: &str = "EFDS_PLC_SIM_INTERVAL_LOG";

/// The JSON report: the simulator's counts, the shell's, and why it stopped.
#[derive(Debug, Serialize)]
struct Report {
    exit_reason: String,
    listen: String,
    reply_to: String,
    #[serde(flatten)]
    sim: efds_plc_sim::SimReport,
    #[serde(flatten)]
    shell: efds_plc_sim::ShellCounters,
    /// What `[plc_sim.impairments]` did to the link.
    impairments: efds_plc_sim::ImpairmentCounts,
    /// Arrival latency and period jitter of the setpoint stream.
    arrival_timing: efds_plc_sim::timing::ArrivalReport,
    /// The interval log of the end-to-end latency, if asked for.
    interval_log: Option<efds_plc_sim::interval_log::IntervalLogReport>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (report, ok) = match run(&cli) {
        Ok((report, ok)) => (report, ok),
        Err(err) => {
            eprintln!("plc-sim: {err:#}");
            // Nothing ran: the report says why.
            let report = serde_json::json!({ "exit_reason": format!("error: {err:#}") });
            (report, false)
        }
    };
    let mut ok = ok;
    if let Some(path) = &cli.report {
        if let Err(err) = write_report(path, &report) {
            eprintln!("plc-sim: {err:#}");
            ok = false;
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn write_report(path: &Path, report: &serde_json::Value) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(report).context("cannot format the report")?;
    text.push('\n');
    std::fs::write(path, text)
        .with_context(|| format!("cannot write the report {}", path.display()))
}

/// Run to the end; the report, and whether it ended well (duration or signal).
fn run(cli: &Cli) -> anyhow::Result<(serde_json::Value, bool)> {
    let config = match &cli.config {
        // The config error's message already names its cause; keep it to one line.
        Some(path) => Config::load(path).map_err(|err| anyhow::anyhow!("{err}"))?,
        None => Config::default(),
    };

    // Pinned and prioritised like the pipeline's processes, before the socket and the
    // loop exist; a refusal prints one warning and falls back.
    if config.pipeline.lock_memory {
        efds_runtime::lock_memory("plc-sim");
    }
    efds_runtime::apply_placement("plc-sim", &config.placement.plc_sim);

    let listen = match cli.listen {
        Some(address) => address,
        None => config.plc.plc_socket_addr()?,
    };
    let reply_to = match cli.reply_to {
        Some(address) => address,
        None => config.plc.host_socket_addr()?,
    };
    let duration = match cli.duration {
        None => None,
        Some(secs) if secs.is_finite() && secs > 0.0 => Some(
            Duration::try_from_secs_f64(secs)
                .with_context(|| format!("--duration {secs} is too long"))?,
        ),
        Some(secs) => bail!("--duration {secs}: expected a positive number of seconds"),
    };
    let interval_log_path = cli
        .interval_log
        .clone()
        .or_else(|| std::env::var_os(INTERVAL_LOG_ENV).map(PathBuf::from))
        .filter(|path| !path.as_os_str().is_empty());
    if !(10..=3_600_000).contains(&cli.interval_ms) {
        bail!(
            "--interval-ms {} is not allowed: expected 10 to 3600000 ms",
            cli.interval_ms
        );
    }
    let interval_log = match &interval_log_path {
        Some(path) => Some(
            IntervalLog::create(
                path,
                cli.interval_ms * 1_000_000,
                efds_runtime::clock::monotonic_ns(),
            )
            .with_context(|| format!("cannot create the interval log {}", path.display()))?,
        ),
        None => None,
    };
    let settings = SimSettings::from_config(&config);
    let mut sim = PlcSim::new(settings).context("cannot set up the simulator")?;

    let stop = Arc::new(AtomicBool::new(false));
    efds_plc_sim::timing::reset_on_sigusr1().context("cannot handle SIGUSR1")?;
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .with_context(|| format!("cannot handle signal {signal}"))?;
    }

    let outcome = match UdpSocket::bind(listen) {
        Ok(socket) => {
            println!(
                "plc-sim: listening on {listen} ({} format, {} actuators), status to {reply_to}",
                sim.report().format,
                config.platform.actuator_count()
            );
            serve_with_log(&socket, &mut sim, reply_to, duration, &stop, interval_log)
        }
        Err(err) => ServeOutcome {
            exit: ExitReason::Error(format!("cannot bind {listen}: {err}")),
            counters: efds_plc_sim::ShellCounters {
                wall_time_s: 0.0,
                status_sent: 0,
                status_send_errors: 0,
                receive_errors: 0,
                late_steps: 0,
            },
            impairments: efds_plc_sim::ImpairmentCounts::default(),
            arrivals: Default::default(),
            interval_log: interval_log.map(|log| log.finish(efds_runtime::clock::monotonic_ns())),
        },
    };
    let ok = !matches!(outcome.exit, ExitReason::Error(_));
    let report = Report {
        exit_reason: outcome.exit.describe(),
        listen: listen.to_string(),
        reply_to: reply_to.to_string(),
        sim: sim.report(),
        shell: outcome.counters,
        impairments: outcome.impairments,
        arrival_timing: outcome.arrivals,
        interval_log: outcome.interval_log,
    };
    print_summary(&report);
    if let ExitReason::Error(message) = &outcome.exit {
        eprintln!("plc-sim: {message}");
    }
    let value = serde_json::to_value(&report).context("cannot build the report")?;
    Ok((value, ok))
}

fn print_summary(report: &Report) {
    let sim = &report.sim;
    println!(
        "plc-sim: stopped ({}) after {:.3} s simulated, {:.3} s real",
        report.exit_reason, sim.sim_time_s, report.shell.wall_time_s
    );
    println!(
        "  datagrams: {} received, {} accepted, {} dropped, malformed {:?}",
        sim.datagrams_received,
        sim.datagrams_accepted,
        sim.datagrams_dropped,
        sim.datagrams_malformed
    );
    println!(
        "  sequence errors: {} {:?}, {} missing, {} restarts",
        sim.sequence_errors,
        sim.sequence_errors_by_kind,
        sim.missing_datagrams,
        sim.sequence_restarts
    );
    let nonzero: Vec<String> = sim
        .violations_by_kind
        .iter()
        .filter(|(_, count)| **count > 0)
        .map(|(kind, count)| format!("{kind} {count}"))
        .collect();
    println!("  violations: {} [{}]", sim.violations, nonzero.join(", "));
    println!(
        "  comm timeouts {}, mode changes {}, state changes {}, status sent {}, late steps {}",
        sim.comm_timeouts,
        sim.mode_changes,
        sim.state_changes,
        report.shell.status_sent,
        report.shell.late_steps
    );
    println!(
        "  final state {}, strokes {:?} m",
        sim.final_state, sim.final_strokes_m
    );
    if let Some(log) = &report.interval_log {
        println!(
            "  interval log {}: {} intervals of {} ms, {} merged{}",
            log.path.display(),
            log.intervals_written,
            log.interval_ms,
            log.intervals_merged,
            log.error
                .as_ref()
                .map_or(String::new(), |e| format!(", error: {e}"))
        );
    }
}
