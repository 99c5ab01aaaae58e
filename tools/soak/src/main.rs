//! `soak`: run the default pipeline for a long time and show that nothing degrades.
//!
//! Exit status 0 when the run was clean, 1 when anything went wrong in the pipeline (a
//! fault, a limit hit, a violation, a restart, a failed start or stop, a window
//! missing), 2 when the soak itself could not run.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Parser;
use efds_runtime::clock::{monotonic_ns, sleep_until_ns};
use efds_runtime::ports::quiet_iceoryx2_logging;
use efds_soak::latency::{per_window, read_log, LatencySummary};
use efds_soak::observe::{Observer, Snapshot};
use efds_soak::procfs::pipeline_memory;
use efds_soak::setup::{free_udp_port, private_config, CpuLoad, DEFAULT_CONFIG_TOML};
use efds_soak::summary::{memory_rows, soak_problems, table, windows, SupervisorSummary};

/// Runs the EFDS pipeline through the supervisor for a long time and summarises it per
/// window: ticks, deadline misses, timer floor, end-to-end percentiles, RSS of every
/// process, faults, violations, restarts.
#[derive(Debug, Parser)]
#[command(name = "soak", version)]
struct Cli {
    /// How long the pipeline runs, s (whole seconds, 1 to 172800).
    #[arg(long, value_name = "SECS")]
    duration: u64,
    /// Busy SCHED_OTHER threads competing with the pipeline for the whole run (0 to 64).
    #[arg(long, default_value_t = 0, value_name = "N")]
    cpu_load: usize,
    /// Base config (default: the built-in config/default.toml); the service prefix and
    /// the UDP ports are replaced by the soak's own.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Length of one window, s (whole seconds, at least 1).
    #[arg(long, default_value_t = 600, value_name = "SECS")]
    window_s: u64,
    /// Write the summary as JSON here (default: OUT_DIR/soak.json).
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Directory for the private config, the supervisor's log and report, and plc-sim's
    /// interval log.
    #[arg(long, default_value = "soak-out", value_name = "DIR")]
    out_dir: PathBuf,
    /// Where the supervisor and the stage binaries are (default: beside this binary).
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
}

/// plc-sim reads this (it is started by the supervisor with fixed arguments).
const INTERVAL_LOG_ENV: &str = "EFDS_PLC_SIM_INTERVAL_LOG";
/// The soak's polling period, ns.
const POLL_NS: u64 = 10_000_000;
const SECOND_NS: u64 = 1_000_000_000;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(err) => {
            eprintln!("soak: error: {err:#}");
            ExitCode::from(2)
        }
    }
}

fn bin_dir(cli: &Cli) -> anyhow::Result<PathBuf> {
    let dir = match &cli.bin_dir {
        Some(dir) => dir.clone(),
        None => std::env::current_exe()
            .context("cannot find the soak's own path")?
            .parent()
            .map(Path::to_path_buf)
            .context("the soak's path has no directory")?,
    };
    for name in ["supervisor", "plc-sim"] {
        if !dir.join(name).is_file() {
            bail!(
                "no {name} binary in {} (build the workspace binaries, or pass --bin-dir)",
                dir.display()
            );
        }
    }
    Ok(dir)
}

fn check_args(cli: &Cli) -> anyhow::Result<()> {
    if !(1..=172_800).contains(&cli.duration) {
        bail!(
            "--duration {} is not allowed: expected 1 to 172800 whole seconds",
            cli.duration
        );
    }
    if cli.window_s == 0 {
        bail!("--window-s 0 is not allowed: expected at least 1 whole second");
    }
    if cli.cpu_load > 64 {
        bail!(
            "--cpu-load {} is not allowed: expected 0 to 64 threads",
            cli.cpu_load
        );
    }
    Ok(())
}

/// Send `signal` to a child that has not been reaped (its pid cannot be reused).
fn signal(child: &Child, signal: libc::c_int) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child's.
        unsafe {
            libc::kill(pid, signal);
        }
    }
}

/// Poll the observer until monotonic `deadline_ns`; false when the supervisor exited
/// or a stop was requested first.
fn poll_until(
    observer: &mut Observer,
    child: &mut Child,
    stop: &AtomicBool,
    deadline_ns: u64,
) -> anyhow::Result<bool> {
    loop {
        observer.poll()?;
        if stop.load(Ordering::Relaxed) || child.try_wait()?.is_some() {
            return Ok(false);
        }
        let now_ns = monotonic_ns();
        if now_ns >= deadline_ns {
            return Ok(true);
        }
        let never = || false;
        sleep_until_ns(deadline_ns.min(now_ns + POLL_NS), &never);
    }
}

fn snapshot(observer: &Observer, supervisor_pid: u32, t0_ns: u64) -> Snapshot {
    Snapshot {
        t_s: monotonic_ns().saturating_sub(t0_ns) as f64 / 1e9,
        counters: observer.counters(),
        memory: pipeline_memory(supervisor_pid),
    }
}

/// Wait for the supervisor to exit; SIGTERM once `stop` is set or after `timeout`,
/// SIGKILL 15 s later.
fn wait_for_exit(
    child: &mut Child,
    stop: &AtomicBool,
    timeout: Duration,
) -> anyhow::Result<ExitStatus> {
    let started = Instant::now();
    let mut terminated_at: Option<Instant> = None;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status);
        }
        let must_stop = stop.load(Ordering::Relaxed) || started.elapsed() > timeout;
        match terminated_at {
            None if must_stop => {
                eprintln!("soak: asking the supervisor to park and stop (SIGTERM)");
                signal(child, libc::SIGTERM);
                terminated_at = Some(Instant::now());
            }
            Some(at) if at.elapsed() > Duration::from_secs(15) => {
                eprintln!("soak: the supervisor did not stop within 15 s of SIGTERM: killing it");
                let _ = child.kill();
                return Ok(child.wait()?);
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run(cli: &Cli) -> anyhow::Result<bool> {
    check_args(cli)?;
    let bin_dir = bin_dir(cli)?;
    std::fs::create_dir_all(&cli.out_dir)
        .with_context(|| format!("cannot create {}", cli.out_dir.display()))?;
    let (base_text, origin) = match &cli.config {
        Some(path) => (
            std::fs::read_to_string(path)
                .with_context(|| format!("cannot read the config {}", path.display()))?,
            path.clone(),
        ),
        None => (
            DEFAULT_CONFIG_TOML.to_string(),
            PathBuf::from("<built-in defaults>"),
        ),
    };
    let prefix = format!("efds-soak-{}", std::process::id());
    let (config_text, config) = private_config(
        &base_text,
        &origin,
        &prefix,
        free_udp_port()?,
        free_udp_port()?,
    )?;
    let config_path = cli.out_dir.join("config.toml");
    std::fs::write(&config_path, &config_text)
        .with_context(|| format!("cannot write {}", config_path.display()))?;
    let hlog_path = cli.out_dir.join("end-to-end.hlog");
    let supervisor_report_path = cli.out_dir.join("supervisor-report.json");
    let log_path = cli.out_dir.join("supervisor.log");
    for stale in [&hlog_path, &supervisor_report_path] {
        let _ = std::fs::remove_file(stale);
    }
    let report_path = cli
        .report
        .clone()
        .unwrap_or_else(|| cli.out_dir.join("soak.json"));
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1_000;
    let window_ns = cli.window_s * SECOND_NS;
    let duration_ns = cli.duration * SECOND_NS;
    let expected_windows = usize::try_from(cli.duration.div_ceil(cli.window_s)).unwrap_or(0);

    quiet_iceoryx2_logging();
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .with_context(|| format!("cannot handle signal {sig}"))?;
    }
    let load = CpuLoad::start(cli.cpu_load)?;
    // The machine's own freezes, told apart from the pipeline's (freeze.rs); its times are
    // seconds since the supervisor was started, as the supervisor's status lines.
    let cpus = std::thread::available_parallelism().map_or(1, usize::from);
    let freeze_probe = efds_soak::freeze::FreezeProbe::start(cpus, monotonic_ns());

    // The supervisor runs 2 s longer than the windows: they start on the first whole
    // second after every stage is ready (plc-sim's intervals are whole seconds), up to
    // 1 s after the supervisor's own start.
    let log =
        File::create(&log_path).with_context(|| format!("cannot create {}", log_path.display()))?;
    let log_err = log.try_clone().context("cannot share the log file")?;
    let mut command = Command::new(bin_dir.join("supervisor"));
    command
        .arg("--config")
        .arg(&config_path)
        .args(["--duration", &(cli.duration + 2).to_string()])
        .arg("--report")
        .arg(&supervisor_report_path)
        .arg("--bin-dir")
        .arg(&bin_dir)
        .env(INTERVAL_LOG_ENV, &hlog_path)
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(log_err);
    // SAFETY: the closure runs in the child between fork and exec and only calls prctl,
    // which is async-signal-safe.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = command.spawn().context("cannot start the supervisor")?;
    let supervisor_pid = child.id();
    // Opened once the supervisor has created the services (it refuses to start on
    // services that exist already).
    let mut observer = match Observer::open(&prefix) {
        Ok(observer) => observer,
        Err(err) => {
            let _ = child.kill();
            return Err(err);
        }
    };
    eprintln!(
        "soak: supervisor pid {supervisor_pid}, prefix {prefix}, {} s in windows of {} s, {} busy threads; log {}",
        cli.duration,
        cli.window_s,
        cli.cpu_load,
        log_path.display()
    );

    // Start-up: every stage ready.
    let startup_deadline_ns =
        monotonic_ns() + ((config.supervisor.startup_timeout_s + 10.0) * 1e9) as u64;
    let mut started = false;
    loop {
        observer.poll()?;
        if observer.all_ready() {
            started = true;
            break;
        }
        if stop.load(Ordering::Relaxed) || child.try_wait()?.is_some() {
            break;
        }
        if monotonic_ns() > startup_deadline_ns {
            eprintln!(
                "soak: no ready heartbeat from {} in time",
                observer.not_ready().join(", ")
            );
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }

    let mut snapshots: Vec<Snapshot> = Vec::new();
    let t0_ns = (monotonic_ns() / SECOND_NS + 1) * SECOND_NS;
    if started && poll_until(&mut observer, &mut child, &stop, t0_ns)? {
        snapshots.push(snapshot(&observer, supervisor_pid, t0_ns));
        for k in 1..=expected_windows as u64 {
            let boundary_ns = t0_ns + (k * window_ns).min(duration_ns);
            let reached = poll_until(&mut observer, &mut child, &stop, boundary_ns)?;
            let taken = snapshot(&observer, supervisor_pid, t0_ns);
            let c = &taken.counters;
            eprintln!(
                "soak: window {}/{expected_windows} {}: {} ticks, {} deadline misses, {} timer misses, watchdog {}",
                k - 1,
                if reached { "done" } else { "cut short" },
                c.ticks,
                c.deadline_misses,
                c.timer_deadline_misses,
                c.watchdog_state
            );
            snapshots.push(taken);
            if !reached {
                break;
            }
        }
    }
    let end_ns = t0_ns + snapshots.last().map_or(0, |s| (s.t_s * 1e9) as u64);

    let stop_timeout = Duration::from_secs_f64(
        2.0 + config.supervisor.park_timeout_s + config.supervisor.startup_timeout_s + 60.0,
    );
    let status = wait_for_exit(&mut child, &stop, stop_timeout)?;
    load.stop();
    drop(observer);

    let report_text = std::fs::read_to_string(&supervisor_report_path).ok();
    let report: serde_json::Value = report_text
        .as_deref()
        .and_then(|t| serde_json::from_str(t).ok())
        .unwrap_or(serde_json::Value::Null);
    let supervisor = SupervisorSummary::from_report(&report, status.code());
    let mut problems = Vec::new();
    if report.is_null() {
        problems.push(format!(
            "the supervisor wrote no report {} (see {})",
            supervisor_report_path.display(),
            log_path.display()
        ));
    }
    problems.extend(supervisor.problems());

    let rows = memory_rows(&snapshots);
    let intervals = read_log(&hlog_path).unwrap_or_else(|err| {
        problems.push(format!("{err:#}"));
        Vec::new()
    });
    let (window_results, overall, before, after, straddling) = if snapshots.len() >= 2 {
        let windowed = per_window(&intervals, t0_ns, window_ns, end_ns)?;
        let (w, o) = windows(&snapshots, &windowed, period_ns)?;
        (
            w,
            o,
            LatencySummary::of(&windowed.before, period_ns),
            LatencySummary::of(&windowed.after, period_ns),
            windowed.straddling,
        )
    } else {
        problems.push("the pipeline never ran a window".into());
        Default::default()
    };
    problems.extend(soak_problems(&rows, &window_results, expected_windows));

    let freezes = freeze_probe.finish();
    let json = serde_json::json!({
        "command": {
            "duration_s": cli.duration,
            "window_s": cli.window_s,
            "cpu_load": cli.cpu_load,
            "config": origin.display().to_string(),
            "out_dir": cli.out_dir.display().to_string(),
            "bin_dir": bin_dir.display().to_string(),
            "prefix": prefix,
        },
        "end_to_end_is": "vehicle tick deadline to the kernel's arrival stamp at plc-sim's socket (plc-sim's interval log, exact per window)",
        "deadline_misses_are": "plc-udp: datagram not sent before the next tick's deadline; timer_deadline_misses: the vehicle timer woke later than one period",
        "windows": window_results,
        "overall": overall,
        "end_to_end_before_first_window": before,
        "end_to_end_after_last_window": after,
        "intervals_across_a_window_boundary": straddling,
        "memory": rows,
        "snapshots": snapshots,
        "supervisor": supervisor,
        "machine_freezes": freezes,
        "problems": problems,
        "clean": problems.is_empty(),
    });
    let text = serde_json::to_string_pretty(&json).context("cannot format the summary")?;
    std::fs::write(&report_path, text + "\n")
        .with_context(|| format!("cannot write {}", report_path.display()))?;
    print!(
        "{}",
        table(&window_results, &overall, &rows, &supervisor, &problems)
    );
    let listed: Vec<String> = freezes
        .freezes
        .iter()
        .map(|f| format!("cpu {} at {:.1} s for {:.1} ms", f.cpu, f.at_s, f.length_ms))
        .collect();
    println!(
        "machine: {} freezes over {} ms of a SCHED_FIFO 99 probe per CPU{} (longest {:.1} ms){}{}",
        freezes.count,
        efds_soak::freeze::FREEZE_GAP_NS / 1_000_000,
        if freezes.real_time {
            ""
        } else {
            " (not real-time: no root?)"
        },
        freezes.longest_ms,
        if listed.is_empty() { "" } else { ": " },
        listed.join(", ")
    );
    println!("summary: {}", report_path.display());
    Ok(problems.is_empty())
}
