//! `latency-bench`: end-to-end and per-hop latency, jitter and deadline misses of the
//! EFDS pipeline, against the timer floor, crossbeam threads and a UDP-loopback chain,
//! all in one invocation.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use clap::{Parser, Subcommand};
use efds_latency_bench::mode::{ModeResult, EXTRA_MODE_NAMES, MODE_NAMES};
use efds_latency_bench::setup::{
    binaries_dir, free_udp_port, private_config, Conditions, CpuLoad, DEFAULT_CONFIG_TOML,
};
use efds_latency_bench::{output, pingpong, pipeline, threads, udp_chain};

/// Measures the EFDS pipeline's latency against the baselines a user would otherwise build.
#[derive(Debug, Parser)]
#[command(name = "latency-bench", version)]
struct Cli {
    #[command(subcommand)]
    command: Option<Hidden>,
    /// Seconds of measurement per mode.
    #[arg(long, default_value_t = 30.0, value_name = "SECS")]
    duration: f64,
    /// Tick rate, Hz (100 to 4000, a whole number of µs per tick: 1000, 2000, 4000 …).
    #[arg(long, default_value_t = 1000, value_name = "HZ")]
    rate_hz: u32,
    /// Keep the config's SCHED_FIFO priorities (the default).
    #[arg(long, overrides_with = "no_fifo")]
    fifo: bool,
    /// Run every process and thread SCHED_OTHER.
    #[arg(long)]
    no_fifo: bool,
    /// Keep the config's CPU pinning (the default).
    #[arg(long, overrides_with = "no_pin")]
    pin: bool,
    /// Leave every process and thread unpinned.
    #[arg(long)]
    no_pin: bool,
    /// Busy SCHED_OTHER threads competing during every mode.
    #[arg(long, default_value_t = 0, value_name = "N")]
    cpu_load: usize,
    /// The CPU wake-up latency held on /dev/cpu_dma_latency for every mode alike, µs
    /// (0: idle CPUs poll; -1: leave the machine as it is). Default: the config's
    /// `pipeline.cpu_dma_latency_us`.
    #[arg(long, value_name = "US", allow_negative_numbers = true)]
    cpu_dma_latency_us: Option<i32>,
    /// Skip the payload checks (headers, CRC, sequence, stroke range).
    #[arg(long)]
    no_payload_check: bool,
    /// The modes to run, comma-separated (default: all five; `iceoryx2_side` adds the
    /// pipeline with the recorder and the live view running).
    #[arg(long, value_delimiter = ',', value_name = "MODES")]
    modes: Vec<String>,
    /// Base config (default: the built-in config/default.toml); rate, prefix, UDP ports
    /// and placement are replaced by the bench's own.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Where the pipeline's binaries are (default: beside this executable).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Write the results as JSON here.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Directory for the HdrHistogram logs, the plot, the private config and the stage
    /// logs (default: latency-bench-out).
    #[arg(long, value_name = "DIR", default_value = "latency-bench-out")]
    out_dir: PathBuf,
}

#[derive(Debug, Subcommand)]
enum Hidden {
    /// One stage of the UDP-loopback chain (started by the bench itself).
    #[command(hide = true)]
    ChainStage {
        #[arg(long)]
        stage: String,
        #[arg(long)]
        config: PathBuf,
        #[arg(long)]
        listen: Option<SocketAddr>,
        #[arg(long)]
        next: SocketAddr,
        #[arg(long)]
        result: PathBuf,
        #[arg(long, default_value_t = 0.0)]
        duration: f64,
    },
    /// The echo of the iceoryx2 ping-pong mode (started by the bench itself).
    #[command(hide = true)]
    PingpongEcho {
        #[arg(long)]
        config: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Hidden::ChainStage {
            stage,
            config,
            listen,
            next,
            result,
            duration,
        }) => udp_chain::run_stage(&udp_chain::StageArgs {
            stage: stage.clone(),
            config: config.clone(),
            listen: *listen,
            next: *next,
            result: result.clone(),
            duration_s: *duration,
        }),
        Some(Hidden::PingpongEcho { config }) => pingpong::run_echo(config),
        None => run(&cli),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("latency-bench: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    let mut conditions = Conditions {
        rate_hz: cli.rate_hz,
        duration_s: cli.duration,
        fifo: !cli.no_fifo,
        pin: !cli.no_pin,
        cpu_load: cli.cpu_load,
        payload_check: !cli.no_payload_check,
        cpu_dma_latency_us: -1,
        cpu_dma_latency_held_us: None,
    };
    let duration = conditions.duration()?;
    conditions.tick_period_us()?;
    if cli.cpu_load > 64 {
        bail!(
            "--cpu-load {} is not allowed: expected 0 to 64 threads",
            cli.cpu_load
        );
    }
    let modes: Vec<&str> = if cli.modes.is_empty() {
        MODE_NAMES.to_vec()
    } else {
        let mut modes = Vec::new();
        for mode in &cli.modes {
            let Some(known) = MODE_NAMES
                .iter()
                .chain(&EXTRA_MODE_NAMES)
                .find(|m| **m == mode.as_str())
            else {
                bail!(
                    "--modes {mode} is not allowed: expected a comma-separated list of {}, {}",
                    MODE_NAMES.join(", "),
                    EXTRA_MODE_NAMES.join(", ")
                );
            };
            modes.push(*known);
        }
        modes
    };
    let base_toml = match &cli.config {
        Some(path) => std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the config {}", path.display()))?,
        None => DEFAULT_CONFIG_TOML.to_string(),
    };
    std::fs::create_dir_all(&cli.out_dir)
        .with_context(|| format!("cannot create {}", cli.out_dir.display()))?;
    let out_dir = cli
        .out_dir
        .canonicalize()
        .with_context(|| format!("cannot resolve {}", cli.out_dir.display()))?;
    let prefix = format!("efds-bench-{}", std::process::id());
    let (config_text, config) = private_config(
        &base_toml,
        &conditions,
        &prefix,
        free_udp_port()?,
        free_udp_port()?,
    )?;
    let config_path = out_dir.join("bench-config.toml");
    std::fs::write(&config_path, &config_text)
        .with_context(|| format!("cannot write {}", config_path.display()))?;
    let bin_dir = binaries_dir(cli.bin_dir.as_deref())?;
    let load_at_start = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.trim().to_string());
    if config.pipeline.lock_memory {
        efds_runtime::lock_memory("latency-bench");
    }
    conditions.cpu_dma_latency_us = cli
        .cpu_dma_latency_us
        .unwrap_or(config.pipeline.cpu_dma_latency_us);
    if !(-1..=1_000_000).contains(&conditions.cpu_dma_latency_us) {
        bail!(
            "--cpu-dma-latency-us {} is not allowed: expected 0 to 1000000 µs, or -1 for none",
            conditions.cpu_dma_latency_us
        );
    }
    // Held for every mode alike (the stages it starts do not ask for it themselves).
    let mut cpu_latency =
        efds_runtime::CpuLatencyRequest::hold("latency-bench", conditions.cpu_dma_latency_us);
    conditions.cpu_dma_latency_held_us = cpu_latency
        .as_mut()
        .and_then(efds_runtime::CpuLatencyRequest::effective_us);
    let _load = CpuLoad::start(conditions.cpu_load)?;

    let mut results: Vec<ModeResult> = Vec::new();
    for mode in modes {
        eprintln!(
            "latency-bench: {mode} at {} Hz for {} s …",
            conditions.rate_hz, conditions.duration_s
        );
        let result = match mode {
            "iceoryx2" | "iceoryx2_side" => pipeline::run_iceoryx2(
                &config,
                &config_path,
                &out_dir,
                &bin_dir,
                &conditions,
                duration,
                mode == "iceoryx2_side",
            ),
            "threads_crossbeam" => threads::run_threads_crossbeam(&config, &conditions, duration),
            "iceoryx2_pingpong" => pingpong::run_iceoryx2_pingpong(
                &config,
                &config_path,
                &out_dir,
                &conditions,
                duration,
            ),
            "udp_loopback" => {
                udp_chain::run_udp_loopback(&config, &config_path, &out_dir, &conditions, duration)
            }
            _ => threads::run_timer_floor(&config, &conditions, duration),
        }
        .with_context(|| format!("mode {mode}"))?;
        results.push(result);
    }

    print!("{}", output::table(&results));
    let mut files = output::write_histogram_logs(&results, &out_dir, duration)?;
    let plot_path = out_dir.join("latency-percentiles.png");
    match output::write_plot(&results, &plot_path, conditions.rate_hz) {
        Ok(()) => files.push(plot_path),
        Err(err) => eprintln!("latency-bench: warning: no plot: {err:#}"),
    }
    let document = output::json_document(
        &results,
        &conditions,
        output::machine(load_at_start),
        &files,
    );
    println!(
        "added end-to-end latency over the timer floor (µs): {}",
        document["added_over_timer_floor_us"]
    );
    println!("goals: {}", document["goals"]);
    if let Some(path) = &cli.json {
        let mut text = serde_json::to_string_pretty(&document)?;
        text.push('\n');
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    println!("files in {}", out_dir.display());
    Ok(())
}
