//! `supervisor`: the binary a user starts. It checks the config and the machine, creates
//! the services, starts every process (and plc-sim when the PLC is simulated), watches
//! their liveness, and on SIGINT/SIGTERM, on `--duration` elapsed or when a process dies,
//! orders the platform parked and waits for it before it stops everything and reports.

mod children;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Parser;
use efds_config::Config;
use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::Node;
use efds_runtime::ports::{
    cleanup_dead_nodes, create_node, quiet_iceoryx2_logging, Ipc, PassiveSubscriber,
    SamplePublisher, SampleService, ServiceScope,
};
use efds_runtime::signals::ShutdownFlag;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, DriverInput, LaneDepartureWarning, OperatorCommand,
    OperatorCommandKind, PlatformPose, PlcState, PlcStatus, SampleHeader, StageHeartbeat, StageId,
    VehicleMotion, WatchdogState, WatchdogStatus, WheelFeedback, OPERATOR_ESTOP,
    SUPERVISOR_HEARTBEAT, SUPERVISOR_STAGE_CODE, VEHICLE_MOTION_EXTERNAL,
};

use children::{Child, ChildSpec};
use efds_supervisor::policy::{self, ExitDecision, RestartPolicy, StopReason, STAGES};
use efds_supervisor::report::{
    CpuLatencyReport, PlcSimReport, ProcessReport, RecordingReport, RestartReport, RunReport,
};

/// Start the EFDS motion pipeline and run it.
#[derive(Debug, Parser)]
#[command(name = "supervisor", version, about)]
struct Args {
    /// The config file (TOML). Without it, the built-in defaults (= config/default.toml).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Run for this long, then park and stop; without it, run until SIGINT/SIGTERM.
    #[arg(long, value_name = "SECS")]
    duration: Option<f64>,
    /// Write a JSON report of the run to this file.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Override `[pipeline] service_prefix` (several pipelines on one machine).
    #[arg(long, value_name = "PREFIX")]
    prefix: Option<String>,
    /// Where the stage binaries are; default: beside this binary.
    #[arg(long, value_name = "DIR")]
    bin_dir: Option<PathBuf>,
    /// Print no status line each second (the summary is still printed).
    #[arg(long)]
    quiet: bool,
    /// Record every sample of the run to this MCAP file (`[recording] path` for one run).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Serve the live view during the run (`[recording] live_view` for one run): a
    /// Foxglove WebSocket server on `[recording] live_view_address`.
    #[arg(long)]
    live: bool,
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(err) => {
            eprintln!("supervisor: error: {err:#}");
            ExitCode::from(2)
        }
    }
}

/// The ports the supervisor holds: it creates every service of the pipeline before any
/// stage starts (with the QoS of the service table, refusing any that exists already), so
/// that they live as long as the run and no other process can set them up first; it reads
/// the status of the pipeline on its own 20 ms clock with passive subscribers (no
/// listener: the 1 ms stages never wake it), and tells the watchdog it is alive.
struct Ports {
    _services: Vec<Box<dyn std::any::Any>>,
    operator: SamplePublisher<OperatorCommand>,
    heartbeats: PassiveSubscriber<StageHeartbeat>,
    watchdog: PassiveSubscriber<WatchdogStatus>,
    plc: PassiveSubscriber<PlcStatus>,
    alive: SamplePublisher<StageHeartbeat>,
    beats: u64,
}

fn create_services(node: &Node<Ipc>, scope: ServiceScope<'_>) -> anyhow::Result<Ports> {
    let operator = SampleService::<OperatorCommand>::create(node, scope)?;
    let heartbeats = SampleService::<StageHeartbeat>::create(node, scope)?;
    let watchdog = SampleService::<WatchdogStatus>::create(node, scope)?;
    let plc = SampleService::<PlcStatus>::create(node, scope)?;
    let alive = SampleService::<StageHeartbeat>::create_as(node, scope, SUPERVISOR_HEARTBEAT)?;
    Ok(Ports {
        operator: operator.publisher()?,
        heartbeats: heartbeats.passive_subscriber()?,
        watchdog: watchdog.passive_subscriber()?,
        plc: plc.passive_subscriber()?,
        alive: alive.publisher()?,
        beats: 0,
        _services: vec![
            Box::new(SampleService::<DriverInput>::create(node, scope)?),
            Box::new(SampleService::<VehicleMotion>::create(node, scope)?),
            Box::new(SampleService::<VehicleMotion>::create_as(
                node,
                scope,
                VEHICLE_MOTION_EXTERNAL,
            )?),
            Box::new(SampleService::<PlatformPose>::create(node, scope)?),
            Box::new(SampleService::<ActuatorCommand>::create(node, scope)?),
            Box::new(SampleService::<ApprovedSetpoint>::create(node, scope)?),
            Box::new(SampleService::<LaneDepartureWarning>::create(node, scope)?),
            Box::new(SampleService::<WheelFeedback>::create(node, scope)?),
            Box::new(SampleService::<OperatorCommand>::create_as(
                node,
                scope,
                OPERATOR_ESTOP,
            )?),
            Box::new(operator),
            Box::new(heartbeats),
            Box::new(watchdog),
            Box::new(plc),
            Box::new(alive),
        ],
    })
}

impl Ports {
    /// Tell the watchdog the supervisor is alive (every turn of every supervisor loop).
    fn beat(&mut self) -> anyhow::Result<()> {
        self.beats += 1;
        let now_ns = monotonic_ns();
        self.alive.publish(StageHeartbeat {
            header: SampleHeader::for_sample::<StageHeartbeat>(0, now_ns),
            loops: self.beats,
            stage: SUPERVISOR_STAGE_CODE,
            pid: std::process::id(),
            cpu: -1,
            ..StageHeartbeat::default()
        })?;
        Ok(())
    }
}

/// The latest of everything the pipeline reports.
#[derive(Default)]
struct Observed {
    heartbeats: [Option<StageHeartbeat>; 6],
    heartbeat_seen: [Option<Instant>; 6],
    /// The pid the supervisor started for each stage (heartbeats from others are ignored).
    stage_pid: [Option<u32>; 6],
    /// Heartbeats ignored because they came from another pid.
    foreign_heartbeats: u64,
    watchdog: Option<WatchdogStatus>,
    plc: Option<PlcStatus>,
}

impl Observed {
    fn poll(&mut self, ports: &mut Ports) -> anyhow::Result<()> {
        ports.beat()?;
        while let Some(beat) = ports.heartbeats.receive()? {
            let Some(slot) = stage_index(beat.stage) else {
                continue;
            };
            // Only the process started for that stage speaks for it: a beat with another
            // pid (a stray or foreign process on the service) is counted and ignored.
            if self.stage_pid[slot].is_some_and(|pid| pid != beat.pid) {
                self.foreign_heartbeats += 1;
                if self.foreign_heartbeats.is_power_of_two() {
                    eprintln!(
                        "supervisor: ignored a heartbeat for stage code {} from pid {} (started: pid {:?}); {} ignored so far",
                        beat.stage, beat.pid, self.stage_pid[slot], self.foreign_heartbeats
                    );
                }
                continue;
            }
            self.heartbeats[slot] = Some(beat);
            self.heartbeat_seen[slot] = Some(Instant::now());
        }
        if let Some(status) = ports.watchdog.receive_latest()? {
            self.watchdog = Some(status);
        }
        if let Some(status) = ports.plc.receive_latest()? {
            self.plc = Some(status);
        }
        Ok(())
    }

    fn heartbeat(&self, stage: StageId) -> Option<&StageHeartbeat> {
        stage_index(stage.code()).and_then(|i| self.heartbeats[i].as_ref())
    }

    fn watchdog_state(&self) -> Option<WatchdogState> {
        self.watchdog
            .and_then(|s| WatchdogState::from_code(s.state))
    }

    fn plc_state(&self) -> Option<PlcState> {
        self.plc.and_then(|s| PlcState::from_code(s.plc_state))
    }
}

fn stage_index(code: u32) -> Option<usize> {
    let index = code as usize;
    (index < 6).then_some(index)
}

fn send_operator(ports: &mut Ports, kind: OperatorCommandKind) -> anyhow::Result<()> {
    let now_ns = monotonic_ns();
    ports.operator.publish(OperatorCommand {
        header: SampleHeader::for_sample::<OperatorCommand>(0, now_ns),
        command: kind.code(),
        reserved: 0,
    })?;
    Ok(())
}

fn check_machine(config: &Config) -> anyhow::Result<()> {
    let cpus = efds_runtime::placement::online_cpu_count();
    for (name, placement) in config.placement.all() {
        if placement.cpu >= 0 && placement.cpu as usize >= cpus {
            bail!(
                "config key `placement.{name}.cpu` = {} is not allowed: this machine has CPUs 0 to {} (or -1 for unpinned)",
                placement.cpu,
                cpus - 1
            );
        }
    }
    let mut addresses = vec![("plc.host_address", config.plc.host_socket_addr()?)];
    if config.plc.simulated {
        addresses.push(("plc.plc_address", config.plc.plc_socket_addr()?));
    }
    for (key, address) in addresses {
        std::net::UdpSocket::bind(address).with_context(|| {
            format!("config key `{key}` = {address}: cannot bind this UDP address (in use by another process, or not an address of this machine)")
        })?;
    }
    Ok(())
}

fn binary_dir(args: &Args) -> anyhow::Result<PathBuf> {
    if let Some(dir) = &args.bin_dir {
        return Ok(dir.clone());
    }
    let exe = std::env::current_exe().context("cannot find the supervisor's own path")?;
    exe.parent()
        .map(Path::to_path_buf)
        .context("the supervisor's path has no directory")
}

fn run() -> anyhow::Result<ExitCode> {
    let args = Args::parse();
    let mut config =
        efds_runtime::cli::load_config(args.config.as_deref(), args.prefix.as_deref())?;
    if let Some(duration) = args.duration {
        if !(duration.is_finite() && duration > 0.0) {
            bail!("--duration {duration}: expected a positive number of seconds");
        }
    }
    // One prefix for every child, also when the default comes from the config.
    let prefix = config.pipeline.service_prefix.clone();
    config.pipeline.service_prefix = prefix.clone();
    config.mca.check_live()?;
    check_machine(&config)?;
    // Held for the whole run, dropped (released) when the supervisor ends.
    let mut cpu_latency_request =
        efds_runtime::CpuLatencyRequest::hold("supervisor", config.pipeline.cpu_dma_latency_us);
    let cpu_latency = CpuLatencyReport {
        requested_us: config.pipeline.cpu_dma_latency_us,
        held: cpu_latency_request.is_some(),
        effective_us: cpu_latency_request
            .as_mut()
            .and_then(efds_runtime::CpuLatencyRequest::effective_us),
    };
    let bin_dir = binary_dir(&args)?;
    let mut specs: Vec<ChildSpec> = Vec::new();
    if config.plc.simulated {
        specs.push(ChildSpec::plc_sim(&bin_dir, args.config.as_deref())?);
    }
    for stage in STAGES {
        specs.push(ChildSpec::stage(
            &bin_dir,
            stage,
            args.config.as_deref(),
            &prefix,
        )?);
    }

    let shutdown = ShutdownFlag::install().context("cannot install SIGINT/SIGTERM handlers")?;
    quiet_iceoryx2_logging();
    let node = create_node(&format!("supervisor-{}", std::process::id()))?;
    let cleaned = cleanup_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("supervisor: cleaned up {cleaned} dead iceoryx2 node(s) of an earlier run");
    }
    let mut ports = create_services(&node, ServiceScope::of(&config.pipeline)).context(
        "cannot set up the pipeline's services (is another pipeline with this prefix running? `--prefix` picks another)",
    )?;
    ports.beat()?;
    let mut observed = Observed::default();

    // Side processes off the 1 ms path, started before the stages so that the recording
    // has the run from its first sample; not watched as stages are (their failure never
    // stops the pipeline), stopped after everything else.
    let record_path = args.record.clone().or_else(|| {
        (!config.recording.path.is_empty()).then(|| PathBuf::from(&config.recording.path))
    });
    let report_for_recording =
        std::env::temp_dir().join(format!("efds-report-{}.json", std::process::id()));
    let mut recorder = match &record_path {
        Some(out) => Some(
            ChildSpec::recorder(
                &bin_dir,
                args.config.as_deref(),
                &prefix,
                out,
                &report_for_recording,
            )?
            .spawn()?,
        ),
        None => None,
    };

    let mut live_view = if args.live || config.recording.live_view {
        Some(ChildSpec::live_view(&bin_dir, args.config.as_deref(), &prefix)?.spawn()?)
    } else {
        None
    };

    let started = Instant::now();
    let mut children: Vec<Child> = Vec::new();
    for spec in specs {
        match spec.spawn() {
            Ok(child) => children.push(child),
            Err(err) => {
                stop_children(&mut children);
                return Err(err);
            }
        }
    }
    for child in &children {
        if let Some(slot) = STAGES
            .iter()
            .find(|stage| stage.as_str() == child.name)
            .and_then(|stage| stage_index(stage.code()))
        {
            observed.stage_pid[slot] = Some(child.pid);
        }
    }
    // Pinned only now: a child inherits its parent's CPU mask and priority.
    let placement = efds_runtime::apply_placement("supervisor", &config.placement.supervisor);
    let mut stop_reason =
        wait_until_ready(&config, &mut ports, &mut observed, &mut children, &shutdown)?;
    if stop_reason.is_none() && config.supervisor.auto_start {
        send_operator(&mut ports, OperatorCommandKind::Start)?;
    }
    let run_started = Instant::now();
    let mut next_status = Instant::now() + Duration::from_secs(1);
    let mut last_vehicle_loops = 0u64;
    let mut restarts: Vec<RestartReport> = Vec::new();
    while stop_reason.is_none() {
        std::thread::sleep(Duration::from_millis(20));
        observed.poll(&mut ports)?;
        if shutdown.requested() {
            stop_reason = Some(StopReason::Signal);
        } else if args
            .duration
            .is_some_and(|d| run_started.elapsed().as_secs_f64() >= d)
        {
            stop_reason = Some(StopReason::DurationElapsed);
        } else if let Some(index) = children.iter_mut().position(|c| c.check_exit().is_some()) {
            stop_reason = on_dead_child(
                &config,
                &mut ports,
                &mut observed,
                &mut children,
                index,
                run_started,
                &mut restarts,
            )?;
        } else if let Some(stale) = policy::stale_heartbeat(
            Instant::now(),
            Duration::from_secs_f64(config.supervisor.heartbeat_timeout_s),
            |stage| stage_index(stage.code()).and_then(|i| observed.heartbeat_seen[i]),
        ) {
            stop_reason = Some(stale);
        }
        if Instant::now() >= next_status {
            next_status += Duration::from_secs(1);
            let loops = observed.heartbeat(StageId::Vehicle).map_or(0, |b| b.loops);
            if !args.quiet {
                println!(
                    "{}",
                    status_line(
                        run_started.elapsed(),
                        loops - last_vehicle_loops.min(loops),
                        &observed
                    )
                );
            }
            last_vehicle_loops = loops;
        }
    }
    let stop_reason = stop_reason.unwrap_or(StopReason::Signal);
    let run_s = run_started.elapsed().as_secs_f64();
    eprintln!("supervisor: stopping ({stop_reason}): parking the platform");
    let parked = park(&config, &mut ports, &mut observed, &mut children)?;
    // Stop upstream first so that nothing new reaches the watchdog while it still runs.
    stop_children(&mut children);
    let plc_sim = config.plc.simulated.then(|| {
        let text = children
            .iter()
            .find(|c| c.name == "plc-sim")
            .and_then(Child::read_report);
        PlcSimReport::from_text(text.as_deref())
    });
    let report = build_report(
        run_s,
        started.elapsed().as_secs_f64(),
        stop_reason,
        parked,
        &observed,
        &children,
        plc_sim,
        placement,
        restarts,
        cpu_latency,
    );
    let mut report = report;
    if let Some(mut live) = live_view.take() {
        live.terminate(Duration::from_secs(5));
        report.live_view = Some(live.exit_text());
    }
    if let Some(mut recorder) = recorder.take() {
        // The recording gets the report of the run (all but its own counts), then ends.
        let _ = report.write(&report_for_recording);
        recorder.terminate(Duration::from_secs(20));
        let _ = std::fs::remove_file(&report_for_recording);
        report.recording = Some(RecordingReport::from_text(
            record_path.as_deref().unwrap_or(Path::new("")),
            recorder.read_report().as_deref(),
            recorder.exit_text(),
        ));
    }
    println!("{}", report.summary());
    if let Some(path) = &args.report {
        report
            .write(path)
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    // Success: an ordered stop (duration or signal) with everything clean; a dead or
    // stalled process or a failed start-up is a failure even when the platform parked.
    let problems = report.problems();
    for problem in &problems {
        eprintln!("supervisor: not clean: {problem}");
    }
    Ok(if problems.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn wait_until_ready(
    config: &Config,
    ports: &mut Ports,
    observed: &mut Observed,
    children: &mut [Child],
    shutdown: &ShutdownFlag,
) -> anyhow::Result<Option<StopReason>> {
    let deadline = Instant::now() + Duration::from_secs_f64(config.supervisor.startup_timeout_s);
    loop {
        observed.poll(ports)?;
        if let Some(description) = children.iter_mut().find_map(Child::check_exit) {
            return Ok(Some(StopReason::ProcessEnded { description }));
        }
        if shutdown.requested() {
            return Ok(Some(StopReason::SignalDuringStartup));
        }
        let missing = policy::missing_ready(|stage| {
            observed
                .heartbeat(stage)
                .is_some_and(|beat| beat.ready != 0)
        });
        if missing.is_empty() {
            return Ok(None);
        }
        if Instant::now() >= deadline {
            return Ok(Some(StopReason::StartupTimeout {
                missing,
                timeout_s: config.supervisor.startup_timeout_s,
            }));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn status_line(elapsed: Duration, ticks_last_second: u64, observed: &Observed) -> String {
    let state = observed.watchdog_state().map_or("-", WatchdogState::as_str);
    // End to end: ticks whose datagram was not sent before the next tick's deadline.
    let misses = observed.plc.map_or(0, |p| p.send_deadline_misses);
    let (p50, p99, plc_state, sent) = observed.plc.map_or((0, 0, "-", 0), |p| {
        (
            p.e2e_latency_p50_ns,
            p.e2e_latency_p99_ns,
            PlcState::from_code(p.plc_state).map_or("?", PlcState::as_str),
            p.datagrams_sent,
        )
    });
    format!(
        "t={:6.1}s  state={:<10} tick_rate={:5}/s  deadline_misses={:<5} e2e_p50={:6.1}us e2e_p99={:6.1}us  plc={:<8} sent={}",
        elapsed.as_secs_f64(),
        state,
        ticks_last_second,
        misses,
        p50 as f64 / 1e3,
        p99 as f64 / 1e3,
        plc_state,
        sent
    )
}

/// Order the platform parked and wait until the watchdog and the PLC say parked.
fn park(
    config: &Config,
    ports: &mut Ports,
    observed: &mut Observed,
    children: &mut [Child],
) -> anyhow::Result<bool> {
    send_operator(ports, OperatorCommandKind::Park)?;
    let deadline = Instant::now() + Duration::from_secs_f64(config.supervisor.park_timeout_s);
    let watchdog_alive = |children: &mut [Child]| {
        children
            .iter_mut()
            .find(|c| c.name == "watchdog")
            .is_some_and(|c| c.check_exit().is_none())
    };
    while Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
        observed.poll(ports)?;
        let watchdog_done = !watchdog_alive(children)
            || matches!(
                observed.watchdog_state(),
                Some(WatchdogState::Parked | WatchdogState::Fault | WatchdogState::EStop)
            );
        let plc_fresh = observed
            .plc
            .is_some_and(|p| monotonic_ns().saturating_sub(p.t_last_status_ns) < 200_000_000);
        let plc_parked = observed.plc_state() == Some(PlcState::Parked) && plc_fresh;
        if watchdog_done && plc_parked {
            return Ok(true);
        }
    }
    eprintln!(
        "supervisor: warning: the platform did not report parked within {} s (watchdog {:?}, PLC {:?})",
        config.supervisor.park_timeout_s,
        observed.watchdog_state(),
        observed.plc_state()
    );
    Ok(false)
}

fn stop_children(children: &mut [Child]) {
    // Reverse start order: input and vehicle first, plc-udp (which sends a final park)
    // and plc-sim (which writes its report) last.
    for child in children.iter_mut().rev() {
        child.terminate(Duration::from_secs(3));
    }
}

#[allow(clippy::too_many_arguments)]
fn build_report(
    run_s: f64,
    total_s: f64,
    stop_reason: StopReason,
    parked: bool,
    observed: &Observed,
    children: &[Child],
    plc_sim: Option<PlcSimReport>,
    supervisor_placement: efds_runtime::PlacementOutcome,
    restarts: Vec<RestartReport>,
    cpu_latency: CpuLatencyReport,
) -> RunReport {
    let processes = children
        .iter()
        .map(|child| {
            let beat = StageId::ALL
                .iter()
                .find(|s| s.as_str() == child.name)
                .and_then(|s| observed.heartbeat(*s));
            ProcessReport::new(
                &child.name,
                child.pid,
                child.exit_text(),
                child.exited_ok(),
                beat,
            )
        })
        .collect();
    RunReport {
        run_s,
        total_s,
        stop_reason,
        parked,
        vehicle: observed.heartbeat(StageId::Vehicle).copied(),
        watchdog: observed.watchdog,
        plc_link: observed.plc,
        plc_sim,
        processes,
        supervisor_placement,
        restarts,
        cpu_latency,
        foreign_heartbeats: observed.foreign_heartbeats,
        recording: None,
        live_view: None,
    }
}

/// A child died: the stop reason, or `None` when the policy restarted it. Every case
/// parks first; `park-and-restart` then restarts a dead model process (after cleaning
/// its dead iceoryx2 node so that the new one can open the same services) and waits for
/// its ready heartbeat. It never starts motion: the watchdog stays parked (or in its
/// latched fault) until an operator start (and reset).
fn on_dead_child(
    config: &Config,
    ports: &mut Ports,
    observed: &mut Observed,
    children: &mut [Child],
    index: usize,
    run_started: Instant,
    restarts: &mut Vec<RestartReport>,
) -> anyhow::Result<Option<StopReason>> {
    let dead = children[index].check_exit().unwrap_or_default();
    let name = children[index].name.clone();
    let restarts_so_far = restarts.iter().filter(|r| r.name == name).count();
    let policy = RestartPolicy::from_config(&config.supervisor);
    if let ExitDecision::Stop(reason) = policy.decide(&name, restarts_so_far, &dead) {
        return Ok(Some(reason));
    }
    let Some(stage) = policy::model_stage(&name) else {
        return Ok(Some(StopReason::ProcessEnded { description: dead }));
    };
    let t_s = run_started.elapsed().as_secs_f64();
    let watchdog_state = observed
        .watchdog_state()
        .map_or("?", WatchdogState::as_str)
        .to_string();
    eprintln!("supervisor: {dead}: parking the platform, then restarting it");
    let parked = park(config, ports, observed, children)?;
    // The fault the dead process caused (e.g. stale input) is latched by now.
    let fault_limit = observed
        .watchdog
        .and_then(|w| shared_types::LimitKind::from_code(w.fault_limit))
        .map(|k| k.as_str().to_string());
    let mut record = RestartReport {
        name: name.clone(),
        old_pid: children[index].pid,
        exit: children[index].exit_text(),
        t_s,
        parked,
        new_pid: None,
        watchdog_state,
        fault_limit,
    };
    if !parked {
        restarts.push(record);
        return Ok(Some(StopReason::NotParkedForRestart { description: dead }));
    }
    // The dead child is reaped (check_exit); its node is now dead and can be cleaned.
    let cleaned = cleanup_dead_nodes()?;
    if cleaned > 0 {
        eprintln!("supervisor: cleaned up {cleaned} dead iceoryx2 node(s) of {name}");
    }
    if let Some(slot) = stage_index(stage.code()) {
        observed.heartbeats[slot] = None;
        observed.heartbeat_seen[slot] = None;
    }
    let mut child = match children[index].respawn() {
        Ok(child) => child,
        Err(err) => {
            restarts.push(record);
            return Ok(Some(StopReason::RestartFailed {
                description: dead,
                error: format!("{err:#}"),
            }));
        }
    };
    record.new_pid = Some(child.pid);
    if let Some(slot) = stage_index(stage.code()) {
        observed.stage_pid[slot] = Some(child.pid);
    }
    let deadline = Instant::now() + Duration::from_secs_f64(config.supervisor.startup_timeout_s);
    loop {
        observed.poll(ports)?;
        if let Some(exit) = child.check_exit() {
            children[index] = child;
            restarts.push(record);
            return Ok(Some(StopReason::RestartedProcessEnded {
                description: exit,
            }));
        }
        if observed
            .heartbeat(stage)
            .is_some_and(|beat| beat.ready != 0)
        {
            break;
        }
        if Instant::now() >= deadline {
            children[index] = child;
            restarts.push(record);
            return Ok(Some(StopReason::RestartNotReady {
                name,
                timeout_s: config.supervisor.startup_timeout_s,
            }));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!(
        "supervisor: restarted {name} (pid {}); the platform stays parked until an operator start",
        child.pid
    );
    children[index] = child;
    restarts.push(record);
    Ok(None)
}
