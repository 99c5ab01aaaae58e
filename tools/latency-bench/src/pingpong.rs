//! The bare iceoryx2 hop: a ping-pong between two processes through the pipeline's own
//! ports (`efds_runtime::ports`, the futex event), with nothing else in the loop. What one
//! pipeline hop could cost at best on this machine; each pipeline hop is compared with it.
//!
//! The pinger is a thread of this process placed like the vehicle stage; the echo is this
//! executable's hidden `pingpong-echo` subcommand placed like the MCA. Every tick the
//! pinger publishes a `VehicleMotion` and waits for the echo's `PlatformPose`, which
//! carries the ping's publish time and the echo's receive time in its header (as every
//! pipeline stage relays them). The ping is the measured hop: a publish that wakes a
//! process of higher priority on the same CPU, like every hop of the chain. The pong (a
//! wake-up of a lower-priority process, which runs only when the echo blocks again) is
//! shown beside it.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use efds_config::Config;
use efds_runtime::apply_placement;
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use efds_runtime::signals::ShutdownFlag;
use shared_types::{PlatformPose, Sample, SampleHeader, VehicleMotion};

use crate::mode::ModeResult;
use crate::record::Measure;
use crate::setup::{chain_placement, Conditions};

/// The tick that tells the echo to leave.
const END_TICK: u64 = u64::MAX;

/// How long the echo blocks before it checks whether to stop.
const ECHO_IDLE_WAIT: Duration = Duration::from_millis(200);

/// Ticks before the measurement starts (the echo's ports connect, caches warm).
const WARM_UP_TICKS: u64 = 500;

fn prefix_of(config: &Config) -> String {
    format!("{}-pingpong", config.pipeline.service_prefix)
}

/// The echo process: answer every ping with a pong until the end tick or a signal.
pub fn run_echo(config_path: &Path) -> anyhow::Result<()> {
    let stop = ShutdownFlag::install().context("cannot handle SIGINT/SIGTERM")?;
    let config = Config::load(config_path).map_err(|err| anyhow::anyhow!("{err}"))?;
    if config.pipeline.lock_memory {
        efds_runtime::lock_memory("pingpong/echo");
    }
    apply_placement("pingpong/echo", &chain_placement(&config, "mca")?);
    quiet_iceoryx2_logging();
    let node = create_node("latency-bench-pingpong-echo")?;
    let prefix = prefix_of(&config);
    let ping =
        SampleService::<VehicleMotion>::open_or_create(&node, prefix.as_str())?.subscriber()?;
    let mut pong =
        SampleService::<PlatformPose>::open_or_create(&node, prefix.as_str())?.publisher()?;
    while !stop.requested() {
        ping.wait(ECHO_IDLE_WAIT)?;
        while let Some(sample) = ping.receive()? {
            let received_ns = monotonic_ns();
            if sample.header.tick == END_TICK {
                return Ok(());
            }
            let answer = PlatformPose {
                header: SampleHeader::relayed::<PlatformPose>(&sample.header, received_ns),
                ..PlatformPose::default()
            };
            pong.publish(answer)?;
        }
    }
    Ok(())
}

/// Kills the echo if the pinger leaves early.
struct EchoGuard(Option<Child>);

impl Drop for EchoGuard {
    fn drop(&mut self) {
        if let Some(child) = self.0.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The mode: `duration` of one ping per tick.
pub fn run_iceoryx2_pingpong(
    config: &Config,
    config_path: &Path,
    out_dir: &Path,
    conditions: &Conditions,
    duration: Duration,
) -> anyhow::Result<ModeResult> {
    let mut result = ModeResult::new("iceoryx2_pingpong")?;
    let period_ns = conditions.period_ns();
    let prefix = prefix_of(config);
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let log = std::fs::File::create(out_dir.join("pingpong-echo.log"))
        .context("cannot create the echo's log")?;
    let config_path = config_path.to_path_buf();
    let placement = conditions.placement(&chain_placement(config, "vehicle")?);
    let measured_ticks = (duration.as_secs_f64() * 1e9 / period_ns as f64).round() as u64;
    // The pinger runs in a thread of its own (iceoryx2's ports stay in the thread that
    // made them), placed like the vehicle stage, so that this process's main thread keeps
    // its normal priority.
    let pinger = std::thread::Builder::new()
        .name("pingpong/ping".into())
        .spawn(move || -> anyhow::Result<ModeResult> {
            quiet_iceoryx2_logging();
            let node = create_node("latency-bench-pingpong")?;
            // Created here, before the echo starts.
            let mut ping = SampleService::<VehicleMotion>::open_or_create(&node, prefix.as_str())?
                .publisher()?;
            let pong = SampleService::<PlatformPose>::open_or_create(&node, prefix.as_str())?
                .subscriber()?;
            let child = Command::new(exe)
                .arg("pingpong-echo")
                .arg("--config")
                .arg(&config_path)
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .context("cannot start the echo process")?;
            let mut echo = EchoGuard(Some(child));
            apply_placement("pingpong/ping", &placement);
            // Wait (at most 10 s) for the echo's first answer.
            let connected_by = Instant::now() + Duration::from_secs(10);
            let mut tick = 0_u64;
            loop {
                tick += 1;
                let now = monotonic_ns();
                ping.publish(VehicleMotion {
                    header: SampleHeader::for_sample::<VehicleMotion>(tick, now),
                    ..VehicleMotion::default()
                })?;
                pong.wait(Duration::from_millis(20))?;
                if pong.receive_latest()?.is_some() {
                    break;
                }
                if Instant::now() > connected_by {
                    bail!("the echo process never answered (see pingpong-echo.log)");
                }
            }
            let mut timer = PeriodicTimer::new(period_ns, monotonic_ns() + period_ns);
            let never = || false;
            let mut recorded = 0_u64;
            let mut warm_up = WARM_UP_TICKS;
            while recorded < measured_ticks {
                let woke = timer.wait(&never);
                tick += 1;
                ping.publish(VehicleMotion {
                    header: SampleHeader::for_sample::<VehicleMotion>(tick, woke.deadline_ns),
                    ..VehicleMotion::default()
                })?;
                // The answer is due within the period; a late or missing one is a miss.
                let due_ns = woke.deadline_ns + period_ns;
                let mut answered = None;
                while answered.is_none() {
                    let now = monotonic_ns();
                    if now >= due_ns {
                        break;
                    }
                    pong.wait(Duration::from_nanos(due_ns - now))?;
                    while let Some(sample) = pong.receive()? {
                        if sample.header().tick == tick {
                            answered = Some((sample, monotonic_ns()));
                        }
                    }
                }
                if warm_up > 0 {
                    warm_up -= 1;
                    continue;
                }
                recorded += 1;
                result.ticks += 1;
                match answered {
                    Some((sample, received_ns)) => {
                        let header = sample.header();
                        result.measures.record(
                            Measure::PingHop,
                            header
                                .t_input_receive_ns
                                .saturating_sub(header.t_input_publish_ns),
                        );
                        result.measures.record(
                            Measure::PongHop,
                            received_ns.saturating_sub(header.t_publish_ns),
                        );
                    }
                    None => result.deadline_misses += 1,
                }
            }
            ping.publish(VehicleMotion {
                header: SampleHeader::for_sample::<VehicleMotion>(END_TICK, monotonic_ns()),
                ..VehicleMotion::default()
            })?;
            if let Some(child) = echo.0.take() {
                leave(child, &mut result)?;
            }
            Ok(result)
        })
        .context("cannot start the pinger thread")?;
    let mut result = pinger
        .join()
        .map_err(|_| anyhow::anyhow!("the pinger thread panicked"))??;
    result.notes.push(format!(
        "ping_hop: pinger (placed like the vehicle) publish -> echo (placed like the MCA) receive, one per tick, {WARM_UP_TICKS} warm-up ticks left out; pong_hop: the answer's publish -> the pinger's receive (a lower-priority wake-up); deadline_misses: answers not back within the period"
    ));
    Ok(result)
}

/// Let the echo leave on the end tick (at most 5 s), else kill it and say so.
fn leave(mut child: Child, result: &mut ModeResult) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        if child.try_wait()?.is_some() {
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            result
                .notes
                .push("the echo did not leave on the end tick and was killed".into());
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}
