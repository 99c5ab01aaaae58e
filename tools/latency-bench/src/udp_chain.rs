//! The UDP-loopback baseline: the same cores as separate processes (this executable's
//! hidden `chain-stage` subcommand), each placed like its pipeline process, chained by UDP
//! datagrams on loopback: what one would build without shared memory.

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use efds_config::Config;
use efds_plc_udp::protocol::SETPOINT_V1_LEN;
use efds_runtime::apply_placement;
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use serde::{Deserialize, Serialize};
use shared_types::{ActuatorCommand, ApprovedSetpoint, PlatformPose, Sample, VehicleMotion};

use crate::chain::{
    sample_bytes, sample_from_bytes, EncoderStage, IkStage, McaStage, Stamper, Trace, VehicleStage,
    WatchdogStage, TRACE_LEN,
};
use crate::mode::{buckets, histogram_from_buckets, ModeResult, TraceSink, END_MARKER};
use crate::record::{new_histogram, record_ns, Measure};
use crate::setup::{chain_placement, free_udp_port, Conditions};

/// The stages of the chain, in order, as `chain-stage --stage` names them.
pub const STAGE_NAMES: [&str; 5] = ["vehicle", "mca", "ik", "watchdog", "encoder"];

/// How long a stage waits on its socket before it checks whether to stop.
const RECEIVE_TIMEOUT: Duration = Duration::from_millis(200);

/// What a stage process counted, written to its result file at the end.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StageResult {
    /// Vehicle: ticks.
    pub ticks: u64,
    /// Vehicle: timer wake-ups later than one period.
    pub late_wakeups: u64,
    /// Vehicle: timer lateness buckets `[ns, count]`.
    pub lateness: Vec<[u64; 2]>,
    /// Encoder: datagrams sent.
    pub sent: u64,
    /// Encoder: datagrams sent after the next tick's deadline.
    pub late: u64,
    /// Encoder: setpoints the guard refused.
    pub rejected: u64,
    /// Encoder: deadline → `send` returned buckets `[ns, count]`.
    pub end_to_end: Vec<[u64; 2]>,
    /// Datagrams that did not parse.
    pub malformed: u64,
}

/// Arguments of one stage process.
#[derive(Debug, Clone)]
pub struct StageArgs {
    /// One of [`STAGE_NAMES`].
    pub stage: String,
    /// The private config.
    pub config: PathBuf,
    /// Where this stage listens (all but the vehicle).
    pub listen: Option<SocketAddr>,
    /// Where its output goes.
    pub next: SocketAddr,
    /// The result file.
    pub result: PathBuf,
    /// Vehicle: how long to tick, s.
    pub duration_s: f64,
}

/// Run one stage process until the end marker (or, for the vehicle, the duration).
pub fn run_stage(args: &StageArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .with_context(|| format!("cannot handle signal {signal}"))?;
    }
    let config = Config::load(&args.config).map_err(|err| anyhow::anyhow!("{err}"))?;
    let process = match args.stage.as_str() {
        "encoder" => "plc_udp",
        other => other,
    };
    if !STAGE_NAMES.contains(&args.stage.as_str()) {
        bail!(
            "--stage {} is not allowed: expected one of {}",
            args.stage,
            STAGE_NAMES.join(", ")
        );
    }
    if config.pipeline.lock_memory {
        efds_runtime::lock_memory(&format!("udp/{}", args.stage));
    }
    apply_placement(
        &format!("udp/{}", args.stage),
        &chain_placement(&config, process)?,
    );
    let send = UdpSocket::bind("127.0.0.1:0").context("cannot bind a send socket")?;
    let result = if args.stage == "vehicle" {
        run_vehicle(&config, &send, args.next, args.duration_s, &stop)?
    } else {
        let listen = args
            .listen
            .with_context(|| format!("--listen is required for --stage {}", args.stage))?;
        let socket = UdpSocket::bind(listen).with_context(|| format!("cannot bind {listen}"))?;
        socket.set_read_timeout(Some(RECEIVE_TIMEOUT))?;
        let link = Link {
            socket,
            send,
            next: args.next,
            stop: &stop,
        };
        match args.stage.as_str() {
            "mca" => {
                let mut mca = McaStage::new(&config)?;
                link.relay::<VehicleMotion, PlatformPose>(1, |_, m| mca.step(m))?
            }
            "ik" => {
                let mut ik = IkStage::new(&config)?;
                link.relay::<PlatformPose, ActuatorCommand>(2, |_, p| ik.step(p))?
            }
            "watchdog" => {
                let mut watchdog = WatchdogStage::new(&config)?;
                link.relay::<ActuatorCommand, ApprovedSetpoint>(3, |now, c| watchdog.step(now, c))?
            }
            _ => link.encode(&config)?,
        }
    };
    let text = serde_json::to_string(&result)?;
    std::fs::write(&args.result, text)
        .with_context(|| format!("cannot write {}", args.result.display()))
}

fn run_vehicle(
    config: &Config,
    send: &UdpSocket,
    next: SocketAddr,
    duration_s: f64,
    stop: &AtomicBool,
) -> anyhow::Result<StageResult> {
    let mut vehicle = VehicleStage::new(config)?;
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let mut lateness = new_histogram()?;
    let mut result = StageResult::default();
    let mut stamper = Stamper::default();
    let mut buffer = [0_u8; 1024];
    let size = core::mem::size_of::<VehicleMotion>();
    let start_ns = monotonic_ns();
    let end_ns = start_ns + (duration_s * 1e9) as u64;
    let mut timer = PeriodicTimer::new(period_ns, start_ns);
    let stopping = || stop.load(Ordering::Relaxed);
    while timer.next_deadline_ns() <= end_ns && !stopping() {
        let tick = timer.wait(&stopping);
        record_ns(&mut lateness, tick.lateness_ns());
        result.ticks += 1 + tick.skipped;
        let mut motion = vehicle.step(tick.tick, tick.deadline_ns, tick.woke_ns);
        let mut trace = Trace {
            tick: tick.tick,
            t_origin_ns: tick.deadline_ns,
            ..Trace::default()
        };
        trace.receive_ns[0] = tick.woke_ns;
        let published_ns = monotonic_ns();
        stamper.stamp(&mut motion, published_ns);
        trace.publish_ns[0] = published_ns;
        buffer[..size].copy_from_slice(sample_bytes(&motion));
        buffer[size..size + TRACE_LEN].copy_from_slice(&trace.to_bytes());
        // A refused send (the next stage not up yet) is a tick lost, seen downstream.
        let _ = send.send_to(&buffer[..size + TRACE_LEN], next);
    }
    result.late_wakeups = timer.deadline_misses();
    result.lateness = buckets(&lateness);
    let _ = send.send_to(&END_MARKER, next);
    Ok(result)
}

struct Link<'a> {
    socket: UdpSocket,
    send: UdpSocket,
    next: SocketAddr,
    stop: &'a AtomicBool,
}

enum Received {
    Data(usize),
    End,
    Nothing,
}

impl Link<'_> {
    fn receive(&self, buffer: &mut [u8]) -> anyhow::Result<Received> {
        match self.socket.recv_from(buffer) {
            Ok((len, _)) if buffer.get(..len) == Some(&END_MARKER[..]) => Ok(Received::End),
            Ok((len, _)) => Ok(Received::Data(len)),
            Err(err)
                if matches!(
                    err.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                        | std::io::ErrorKind::ConnectionRefused
                ) =>
            {
                Ok(Received::Nothing)
            }
            Err(err) => Err(err).context("cannot receive"),
        }
    }

    fn relay<I: Sample, O: Sample>(
        &self,
        stage_index: usize,
        mut step: impl FnMut(u64, &I) -> O,
    ) -> anyhow::Result<StageResult> {
        let mut result = StageResult::default();
        let mut stamper = Stamper::default();
        let mut input = [0_u8; 1024];
        let mut output = [0_u8; 1024];
        let in_size = core::mem::size_of::<I>();
        let out_size = core::mem::size_of::<O>();
        while !self.stop.load(Ordering::Relaxed) {
            let len = match self.receive(&mut input)? {
                Received::Data(len) => len,
                Received::End => break,
                Received::Nothing => continue,
            };
            let started_ns = monotonic_ns();
            let datagram = input.get(..len).unwrap_or(&input);
            let (Some(sample), Some(mut trace)) = (
                sample_from_bytes::<I>(datagram),
                datagram.get(in_size..).and_then(Trace::from_bytes),
            ) else {
                result.malformed += 1;
                continue;
            };
            let mut out = step(started_ns, &sample);
            trace.receive_ns[stage_index] = started_ns;
            let published_ns = monotonic_ns();
            stamper.stamp(&mut out, published_ns);
            trace.publish_ns[stage_index] = published_ns;
            output[..out_size].copy_from_slice(sample_bytes(&out));
            output[out_size..out_size + TRACE_LEN].copy_from_slice(&trace.to_bytes());
            let _ = self
                .send
                .send_to(&output[..out_size + TRACE_LEN], self.next);
        }
        let _ = self.send.send_to(&END_MARKER, self.next);
        Ok(result)
    }

    fn encode(&self, config: &Config) -> anyhow::Result<StageResult> {
        let mut encoder = EncoderStage::new(config)?;
        let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
        let mut end_to_end = new_histogram()?;
        let mut result = StageResult::default();
        let mut input = [0_u8; 1024];
        let mut output = [0_u8; SETPOINT_V1_LEN + TRACE_LEN];
        let in_size = core::mem::size_of::<ApprovedSetpoint>();
        while !self.stop.load(Ordering::Relaxed) {
            let len = match self.receive(&mut input)? {
                Received::Data(len) => len,
                Received::End => break,
                Received::Nothing => continue,
            };
            let started_ns = monotonic_ns();
            let datagram = input.get(..len).unwrap_or(&input);
            let (Some(setpoint), Some(mut trace)) = (
                sample_from_bytes::<ApprovedSetpoint>(datagram),
                datagram.get(in_size..).and_then(Trace::from_bytes),
            ) else {
                result.malformed += 1;
                continue;
            };
            trace.receive_ns[4] = started_ns;
            let Some(encoded) = encoder.encode(started_ns, &setpoint) else {
                continue;
            };
            trace.publish_ns[4] = monotonic_ns();
            output[..SETPOINT_V1_LEN].copy_from_slice(&encoded);
            output[SETPOINT_V1_LEN..].copy_from_slice(&trace.to_bytes());
            if self.send.send_to(&output, self.next).is_err() {
                continue;
            }
            let sent_ns = monotonic_ns();
            record_ns(&mut end_to_end, sent_ns.saturating_sub(trace.t_origin_ns));
            if sent_ns > trace.t_origin_ns + period_ns {
                result.late += 1;
            }
            result.sent += 1;
        }
        result.rejected = encoder.rejected;
        result.end_to_end = buckets(&end_to_end);
        let _ = self.send.send_to(&END_MARKER, self.next);
        Ok(result)
    }
}

fn spawn_stage(
    exe: &Path,
    stage: &str,
    config: &Path,
    listen: Option<SocketAddr>,
    next: SocketAddr,
    result: &Path,
    duration_s: f64,
) -> anyhow::Result<Child> {
    let mut command = Command::new(exe);
    command
        .arg("chain-stage")
        .arg("--stage")
        .arg(stage)
        .arg("--config")
        .arg(config)
        .arg("--next")
        .arg(next.to_string())
        .arg("--result")
        .arg(result)
        .arg("--duration")
        .arg(duration_s.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    if let Some(listen) = listen {
        command.arg("--listen").arg(listen.to_string());
    }
    command
        .spawn()
        .with_context(|| format!("cannot start {} chain-stage {stage}", exe.display()))
}

/// Run the UDP chain for `duration`, with the private config at `config_path`.
pub fn run_udp_loopback(
    config: &Config,
    config_path: &Path,
    work_dir: &Path,
    conditions: &Conditions,
    duration: Duration,
) -> anyhow::Result<ModeResult> {
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let sink_socket = UdpSocket::bind("127.0.0.1:0").context("cannot bind the sink socket")?;
    efds_plc_sim::timing::enable_kernel_timestamps(&sink_socket);
    sink_socket.set_nonblocking(true)?;
    let sink_addr = sink_socket.local_addr()?;
    let mut listen: Vec<SocketAddr> = Vec::new();
    for _ in 1..STAGE_NAMES.len() {
        listen.push(SocketAddr::from(([127, 0, 0, 1], free_udp_port()?)));
    }
    let result_path = |stage: &str| work_dir.join(format!("udp-{stage}.json"));
    // Downstream first, so that every socket exists before anything is sent to it.
    let mut children = Vec::new();
    for index in (1..STAGE_NAMES.len()).rev() {
        let next = listen.get(index).copied().unwrap_or(sink_addr);
        let stage = STAGE_NAMES[index];
        children.push(spawn_stage(
            &exe,
            stage,
            config_path,
            Some(listen[index - 1]),
            next,
            &result_path(stage),
            0.0,
        )?);
    }
    // Give them time to bind before the vehicle starts ticking.
    std::thread::sleep(Duration::from_millis(300));
    children.push(spawn_stage(
        &exe,
        "vehicle",
        config_path,
        None,
        listen[0],
        &result_path("vehicle"),
        duration.as_secs_f64(),
    )?);

    let mut result = ModeResult::new("udp_loopback")?;
    let mut sink = TraceSink::new(
        conditions.period_ns(),
        config.platform.stroke_max_m,
        conditions.payload_check,
    );
    let deadline = Instant::now() + duration + Duration::from_secs(20);
    let stop = AtomicBool::new(false);
    sink.run(
        &sink_socket,
        &mut result.measures,
        &stop,
        Duration::from_millis(1),
        Some(deadline),
    );
    result.payload_errors = sink.payload_errors;
    for child in &mut children {
        wait_or_kill(child, Duration::from_secs(5));
    }
    let read = |stage: &str| -> anyhow::Result<StageResult> {
        let path = result_path(stage);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!("the udp chain's {stage} wrote no result {}", path.display())
        })?;
        Ok(serde_json::from_str(&text)?)
    };
    let vehicle = read("vehicle")?;
    let encoder = read("encoder")?;
    result.merge(
        Measure::TimerLateness,
        &histogram_from_buckets(&vehicle.lateness)?,
    );
    result.merge(
        Measure::EndToEnd,
        &histogram_from_buckets(&encoder.end_to_end)?,
    );
    result.ticks = vehicle.ticks;
    result.timer_late_wakeups = vehicle.late_wakeups;
    result.deadline_misses = encoder.late + vehicle.ticks.saturating_sub(encoder.sent);
    let mut malformed = 0;
    for stage in &STAGE_NAMES[1..] {
        malformed += read(stage).map(|r| r.malformed).unwrap_or(0);
    }
    result.payload_errors += malformed;
    if encoder.rejected > 0 {
        result.notes.push(format!(
            "{} setpoints refused by the guard",
            encoder.rejected
        ));
    }
    Ok(result)
}

/// Wait for a child; SIGKILL it if it has not ended within `grace`.
pub fn wait_or_kill(child: &mut Child, grace: Duration) {
    let until = Instant::now() + grace;
    loop {
        match child.try_wait() {
            Ok(Some(_)) => return,
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return;
            }
        }
    }
}
