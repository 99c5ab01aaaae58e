//! The real pipeline: the stage binaries and plc-sim on loopback, started with a private
//! config (own service prefix, own UDP ports), watched by a passive observer.
//!
//! The observer is one more subscriber on each service; it creates no listener, so no
//! stage notifies it: it drains its subscribers on its own sleep (twice per period, at
//! most every millisecond; the buffers hold four samples). Each sample carries its own
//! hop in its header (`t_input_publish_ns` → `t_input_receive_ns`), so nothing needs to
//! be matched across services; ticks the observer did not see are counted.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use efds_config::Config;
use efds_runtime::clock::{monotonic_ns, sleep_until_ns};
use efds_runtime::ports::{cleanup_dead_nodes, create_node, quiet_iceoryx2_logging, SampleService};
use serde::Deserialize;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, OperatorCommand, OperatorCommandKind, PlatformPose,
    PlcStatus, Sample, SampleHeader, StageHeartbeat, StageId, VehicleMotion,
};

use crate::mode::{histogram_from_buckets, ModeResult};
use crate::record::{Measure, Summary};
use crate::setup::Conditions;
use crate::udp_chain::wait_or_kill;

/// The stage binaries, downstream first so that every subscriber exists before its
/// publisher starts (as the supervisor starts them).
const STAGE_BINARIES: [&str; 6] = ["plc-udp", "watchdog", "ik", "mca", "vehicle", "input"];

/// How long the stages get to report ready.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(15);
/// Run after the start command before measuring (soft start, caches, first page faults).
const WARM_UP: Duration = Duration::from_millis(500);

/// The children, terminated (SIGTERM, then SIGKILL) when dropped.
struct Children(Vec<(String, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        // The chain's head first, so that nothing downstream reports a silent upstream.
        for (_, child) in self.0.iter_mut().rev() {
            signal(child, libc::SIGTERM);
        }
        for (_, child) in &mut self.0 {
            wait_or_kill(child, Duration::from_secs(5));
        }
    }
}

/// Send a signal to a child that has not been reaped (so its pid cannot be reused).
fn signal(child: &Child, signal: libc::c_int) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child's.
        unsafe {
            libc::kill(pid, signal);
        }
    }
}

/// SIGTERM, then wait (SIGKILL after 5 s).
fn terminate(child: &mut Child) {
    signal(child, libc::SIGTERM);
    wait_or_kill(child, Duration::from_secs(5));
}

fn spawn(
    bin_dir: &Path,
    name: &str,
    args: &[&std::ffi::OsStr],
    log: &Path,
) -> anyhow::Result<Child> {
    let path = bin_dir.join(name);
    if !path.is_file() {
        bail!(
            "no {name} binary at {} (build the workspace binaries, or pass --bin-dir)",
            path.display()
        );
    }
    let stderr = File::create(log).with_context(|| format!("cannot create {}", log.display()))?;
    Command::new(&path)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .with_context(|| format!("cannot start {}", path.display()))
}

/// The part of plc-sim's report the bench reads: its counts as plc-sim's own
/// [`efds_plc_sim::SimReport`] (a renamed or missing count is an error, never a zero),
/// and the arrival timing.
#[derive(Debug, Deserialize)]
struct PlcSimReport {
    #[serde(flatten)]
    sim: efds_plc_sim::SimReport,
    arrival_timing: ArrivalTiming,
}

#[derive(Debug, Deserialize)]
struct ArrivalTiming {
    datagrams_timed: u64,
    kernel_stamped: u64,
    late_datagrams: u64,
    end_to_end: Buckets,
    period_jitter: Buckets,
}

#[derive(Debug, Deserialize)]
struct Buckets {
    buckets: Vec<[u64; 2]>,
}

/// Counts gaps in a per-service tick sequence.
#[derive(Debug, Default)]
struct TickGaps {
    last: Option<u64>,
    seen: u64,
    missed: u64,
}

impl TickGaps {
    /// Note a tick; false when it is not newer than the last (a repeat).
    fn note(&mut self, tick: u64) -> bool {
        match self.last {
            Some(last) if tick <= last => return false,
            Some(last) => self.missed += tick - last - 1,
            None => {}
        }
        self.last = Some(tick);
        self.seen += 1;
        true
    }
}

fn header_ok<S: Sample>(header: &SampleHeader) -> bool {
    header.layout_version == S::LAYOUT_VERSION
        && header.t_publish_ns >= header.t_input_receive_ns
        && header.t_input_receive_ns >= header.t_input_publish_ns
        && header.t_input_receive_ns >= header.t_origin_ns
}

/// Run the pipeline for `duration` after start-up and warm-up; with `side_processes`
/// also the recorder (to `work_dir/side.mcap`) and the live view (on a free port, no
/// client), started after the stages as the supervisor starts them before.
pub fn run_iceoryx2(
    config: &Config,
    config_path: &Path,
    work_dir: &Path,
    bin_dir: &Path,
    conditions: &Conditions,
    duration: Duration,
    side_processes: bool,
) -> anyhow::Result<ModeResult> {
    quiet_iceoryx2_logging();
    if let Err(err) = cleanup_dead_nodes() {
        eprintln!("latency-bench: warning: {err}");
    }
    let prefix = efds_runtime::ports::ServiceScope::of(&config.pipeline);
    let node = create_node(&format!("latency-bench-{}", std::process::id()))?;
    // The observer's ports exist before the stages start, as the supervisor's do; passive
    // (no listener), so that no stage spends a notification on the observer.
    let motion =
        SampleService::<VehicleMotion>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let pose =
        SampleService::<PlatformPose>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let command =
        SampleService::<ActuatorCommand>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let approved =
        SampleService::<ApprovedSetpoint>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let plc = SampleService::<PlcStatus>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let heartbeats =
        SampleService::<StageHeartbeat>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let mut operator =
        SampleService::<OperatorCommand>::open_or_create(&node, prefix)?.publisher()?;

    let report_path = work_dir.join("plc-sim-report.json");
    let _ = std::fs::remove_file(&report_path);
    let config_arg = config_path.as_os_str();
    let mut children = Children(Vec::new());
    let log = |name: &str| -> PathBuf { work_dir.join(format!("{name}.log")) };
    children.0.push((
        "plc-sim".into(),
        spawn(
            bin_dir,
            "plc-sim",
            &[
                "--config".as_ref(),
                config_arg,
                "--report".as_ref(),
                report_path.as_os_str(),
            ],
            &log("plc-sim"),
        )?,
    ));
    for name in STAGE_BINARIES {
        children.0.push((
            name.into(),
            spawn(
                bin_dir,
                name,
                &["--config".as_ref(), config_arg],
                &log(name),
            )?,
        ));
    }

    if side_processes {
        let recording = work_dir.join("side.mcap");
        children.0.push((
            "recorder".into(),
            spawn(
                bin_dir,
                "recorder",
                &[
                    "--config".as_ref(),
                    config_arg,
                    "--out".as_ref(),
                    recording.as_os_str(),
                ],
                &log("recorder"),
            )?,
        ));
        children.0.push((
            "efds-live".into(),
            spawn(
                bin_dir,
                "efds-live",
                &[
                    "--config".as_ref(),
                    config_arg,
                    "--address".as_ref(),
                    "127.0.0.1:0".as_ref(),
                ],
                &log("efds-live"),
            )?,
        ));
    }

    // Every stage ready, then the start command (the supervisor's auto start).
    let started = Instant::now();
    let mut ready = [false; 6];
    while !ready.iter().all(|r| *r) {
        if started.elapsed() > STARTUP_TIMEOUT {
            let missing: Vec<&str> = (0..6)
                .filter(|i| !ready[*i])
                .filter_map(|i| StageId::from_code(i as u32).map(StageId::as_str))
                .collect();
            bail!(
                "the pipeline did not start: no ready heartbeat from {} within {} s (logs in {})",
                missing.join(", "),
                STARTUP_TIMEOUT.as_secs(),
                work_dir.display()
            );
        }
        for (name, child) in &mut children.0 {
            if let Ok(Some(status)) = child.try_wait() {
                bail!(
                    "{name} exited during start-up ({status}); see {}",
                    log(name).display()
                );
            }
        }
        while let Some(beat) = heartbeats.receive()? {
            if let Some(slot) = ready.get_mut(beat.stage as usize) {
                *slot |= beat.ready == 1;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    operator.publish(OperatorCommand {
        header: SampleHeader::for_sample::<OperatorCommand>(0, monotonic_ns()),
        command: OperatorCommandKind::Start.code(),
        reserved: 0,
    })?;
    std::thread::sleep(WARM_UP);
    // plc-sim's arrival statistics start with the window.
    if let Some((_, plc_sim)) = children.0.first() {
        signal(plc_sim, libc::SIGUSR1);
    }

    let mut result = ModeResult::new(if side_processes {
        "iceoryx2_side"
    } else {
        "iceoryx2"
    })?;
    let period_ns = conditions.period_ns();
    let poll_ns = (period_ns * 2).min(1_000_000);
    let stroke_max_m = config.platform.stroke_max_m;
    let stroke_min_m = config.platform.stroke_min_m;
    let mut gaps = [
        TickGaps::default(),
        TickGaps::default(),
        TickGaps::default(),
        TickGaps::default(),
    ];
    let mut last_plc_hop_receive_ns = 0;
    let mut last_status = None;
    let check = conditions.payload_check;
    // Drop what queued during the warm-up.
    while motion.receive()?.is_some() {}
    while pose.receive()?.is_some() {}
    while command.receive()?.is_some() {}
    while approved.receive()?.is_some() {}
    let end_ns = monotonic_ns() + duration.as_nanos() as u64;
    let mut next_ns = monotonic_ns();
    let never = || false;
    while next_ns < end_ns {
        next_ns += poll_ns;
        sleep_until_ns(next_ns, &never);
        while let Some(sample) = motion.receive()? {
            let header = &sample.header;
            if gaps[0].note(header.tick) {
                result.measures.record(
                    Measure::TimerLateness,
                    header.t_input_receive_ns.saturating_sub(header.t_origin_ns),
                );
                if check && !header_ok::<VehicleMotion>(header) {
                    result.payload_errors += 1;
                }
            }
        }
        while let Some(sample) = pose.receive()? {
            let header = &sample.header;
            if gaps[1].note(header.tick) {
                result.measures.record(
                    Measure::HopVehicleMca,
                    header
                        .t_input_receive_ns
                        .saturating_sub(header.t_input_publish_ns),
                );
                if check && !header_ok::<PlatformPose>(header) {
                    result.payload_errors += 1;
                }
            }
        }
        while let Some(sample) = command.receive()? {
            let header = &sample.header;
            if gaps[2].note(header.tick) {
                result.measures.record(
                    Measure::HopMcaIk,
                    header
                        .t_input_receive_ns
                        .saturating_sub(header.t_input_publish_ns),
                );
                if check && !header_ok::<ActuatorCommand>(header) {
                    result.payload_errors += 1;
                }
            }
        }
        while let Some(sample) = approved.receive()? {
            let header = &sample.header;
            // The watchdog also steps on its own (no input stamps then): not a hop.
            if header.t_input_publish_ns != 0 && gaps[3].note(header.tick) {
                result.measures.record(
                    Measure::HopIkWatchdog,
                    header
                        .t_input_receive_ns
                        .saturating_sub(header.t_input_publish_ns),
                );
                let count = (sample.actuator_count as usize).min(sample.stroke_m.len());
                let strokes_ok = sample.stroke_m[..count]
                    .iter()
                    .all(|s| s.is_finite() && (stroke_min_m..=stroke_max_m).contains(s));
                if check && !(header_ok::<ApprovedSetpoint>(header) && strokes_ok) {
                    result.payload_errors += 1;
                }
            }
        }
        while let Some(status) = plc.receive()? {
            let header = &status.header;
            // Sampled at plc-udp's status rate (every 10 ms), not every tick.
            if header.t_input_receive_ns != 0
                && header.t_input_receive_ns != last_plc_hop_receive_ns
            {
                last_plc_hop_receive_ns = header.t_input_receive_ns;
                result.measures.record(
                    Measure::HopWatchdogPlcUdp,
                    header
                        .t_input_receive_ns
                        .saturating_sub(header.t_input_publish_ns),
                );
            }
            last_status = Some(status);
        }
    }
    // plc-sim first, so that its window ends with the observer's (the stages' own
    // shut-down traffic would count otherwise); then one more status for plc-udp's totals.
    if !children.0.is_empty() {
        let (_, mut plc_sim) = children.0.remove(0);
        terminate(&mut plc_sim);
    }
    std::thread::sleep(Duration::from_millis(30));
    while let Some(status) = plc.receive()? {
        last_status = Some(status);
    }
    drop(children);

    result.ticks = gaps[0].seen + gaps[0].missed;
    result.observer_missed = gaps.iter().map(|g| g.missed).sum();
    let status = last_status.context("plc-udp published no status during the run")?;
    result.overrides.insert(
        Measure::EndToEnd,
        Summary::from_percentiles_ns(
            status.datagrams_sent,
            status.e2e_total_p50_ns,
            status.e2e_total_p99_ns,
            status.e2e_total_p999_ns,
            status.e2e_total_max_ns,
        ),
    );
    result.notes.push(
        "end_to_end (to send returned) is plc-udp's own histogram over its whole run (start-up included): p50, p99, p99.9, max only".into(),
    );
    result.notes.push(format!(
        "watchdog_plc_udp is sampled at plc-udp's status rate (10 ms): {} samples",
        result.summary(Measure::HopWatchdogPlcUdp).count
    ));
    result.notes.push(format!(
        "deadline_misses: datagrams at plc-sim after the next tick's deadline, plus ticks without a datagram, in the window; plc-udp counted {} late sends over its whole run",
        status.send_deadline_misses
    ));
    if status.setpoints_rejected > 0 {
        result.payload_errors += status.setpoints_rejected;
        result.notes.push(format!(
            "plc-udp refused {} approved setpoints",
            status.setpoints_rejected
        ));
    }

    let text = std::fs::read_to_string(&report_path)
        .with_context(|| format!("plc-sim wrote no report {}", report_path.display()))?;
    let report: PlcSimReport = serde_json::from_str(&text)
        .with_context(|| format!("cannot read plc-sim's report {}", report_path.display()))?;
    let timing = &report.arrival_timing;
    result.merge(
        Measure::EndToEndReceived,
        &histogram_from_buckets(&timing.end_to_end.buckets)?,
    );
    result.merge(
        Measure::PeriodJitter,
        &histogram_from_buckets(&timing.period_jitter.buckets)?,
    );
    result.deadline_misses =
        timing.late_datagrams + result.ticks.saturating_sub(timing.datagrams_timed);
    result.notes.push(format!(
        "end_to_end_received and period_jitter: plc-sim's kernel-stamped arrivals in the window ({} of {} datagrams stamped by the kernel)",
        timing.kernel_stamped, timing.datagrams_timed
    ));
    if check {
        let malformed: u64 = report.sim.datagrams_malformed.values().sum();
        result.payload_errors += malformed + report.sim.violations;
        if malformed + report.sim.violations > 0 {
            result.notes.push(format!(
                "plc-sim: {malformed} malformed datagrams, {} violations of {} received",
                report.sim.violations, report.sim.datagrams_received
            ));
        }
    }
    Ok(result)
}
