//! Two baselines in this process: the bare timer floor, and the stage cores as threads
//! connected by crossbeam channels.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use crossbeam::channel::{bounded, Receiver, Sender};
use efds_config::Config;
use efds_plc_udp::protocol::SETPOINT_V1_LEN;
use efds_runtime::apply_placement;
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use hdrhistogram::Histogram;

use crate::chain::{
    EncoderStage, IkStage, McaStage, Stamper, Trace, VehicleStage, WatchdogStage, TRACE_LEN,
};
use crate::mode::{ModeResult, TraceSink};
use crate::record::{new_histogram, record_ns, Measure};
use crate::setup::{chain_placement, Conditions};

/// Samples a channel holds, as an iceoryx2 subscriber buffer does.
const CHANNEL_CAPACITY: usize = 4;

/// The machine's own limit: a loop that only sleeps to absolute deadlines, placed and
/// prioritised like the vehicle stage.
pub fn run_timer_floor(
    config: &Config,
    conditions: &Conditions,
    duration: Duration,
) -> anyhow::Result<ModeResult> {
    let placement = conditions.placement(&chain_placement(config, "vehicle")?);
    let period_ns = conditions.period_ns();
    let thread = std::thread::Builder::new()
        .name("timer-floor".into())
        .spawn(move || -> anyhow::Result<(Histogram<u64>, u64, u64)> {
            apply_placement("latency-bench timer floor", &placement);
            let mut lateness = new_histogram()?;
            let start_ns = monotonic_ns();
            let end_ns = start_ns + duration.as_nanos() as u64;
            let mut timer = PeriodicTimer::new(period_ns, start_ns);
            let never = || false;
            let mut ticks = 0;
            while timer.next_deadline_ns() <= end_ns {
                let tick = timer.wait(&never);
                record_ns(&mut lateness, tick.lateness_ns());
                ticks += 1 + tick.skipped;
            }
            Ok((lateness, ticks, timer.deadline_misses()))
        })
        .context("cannot start the timer-floor thread")?;
    let (lateness, ticks, misses) = thread
        .join()
        .map_err(|_| anyhow::anyhow!("the timer-floor thread panicked"))??;
    let mut result = ModeResult::new("timer_floor")?;
    result.merge(Measure::TimerLateness, &lateness);
    // Nothing happens after the wake-up: the floor's end-to-end is its lateness.
    result.merge(Measure::EndToEnd, &lateness);
    result.ticks = ticks;
    result.deadline_misses = misses;
    result.timer_late_wakeups = misses;
    Ok(result)
}

/// What the vehicle thread of a chain counted.
struct VehicleOutcome {
    lateness: Histogram<u64>,
    ticks: u64,
    late_wakeups: u64,
    dropped: u64,
}

/// What the encoder thread of a chain counted.
struct EncoderOutcome {
    end_to_end: Histogram<u64>,
    sent: u64,
    late: u64,
    rejected: u64,
}

fn spawn<T: Send + 'static>(
    name: &str,
    body: impl FnOnce() -> anyhow::Result<T> + Send + 'static,
) -> anyhow::Result<std::thread::JoinHandle<anyhow::Result<T>>> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(body)
        .with_context(|| format!("cannot start the {name} thread"))
}

fn join<T>(handle: std::thread::JoinHandle<anyhow::Result<T>>, name: &str) -> anyhow::Result<T> {
    handle
        .join()
        .map_err(|_| anyhow::anyhow!("the {name} thread panicked"))?
}

/// One relay thread: receive, step, stamp, hand on; ends when its input closes.
fn relay<I: Send + 'static, O: shared_types::Sample + Send>(
    name: &'static str,
    stage_index: usize,
    placement: efds_config::ProcessPlacement,
    input: Receiver<(I, Trace)>,
    output: Sender<(O, Trace)>,
    mut step: impl FnMut(u64, &I) -> O + Send + 'static,
) -> anyhow::Result<std::thread::JoinHandle<anyhow::Result<u64>>> {
    spawn(name, move || {
        apply_placement(name, &placement);
        let mut stamper = Stamper::default();
        let mut dropped = 0;
        for (sample, mut trace) in input.iter() {
            let started_ns = monotonic_ns();
            let mut result = step(started_ns, &sample);
            trace.receive_ns[stage_index] = started_ns;
            let published_ns = monotonic_ns();
            stamper.stamp(&mut result, published_ns);
            trace.publish_ns[stage_index] = published_ns;
            // Full (the next stage stalled): dropped like an overflowing subscriber.
            if output.try_send((result, trace)).is_err() {
                dropped += 1;
            }
        }
        Ok(dropped)
    })
}

/// The same cores as threads in this process, connected by bounded crossbeam channels,
/// placed like the pipeline's processes; the encoder sends each datagram (v1 setpoint and
/// trace) over loopback UDP to a sink that stamps arrivals like plc-sim.
pub fn run_threads_crossbeam(
    config: &Config,
    conditions: &Conditions,
    duration: Duration,
) -> anyhow::Result<ModeResult> {
    let period_ns = conditions.period_ns();
    let place = |name: &str| -> anyhow::Result<efds_config::ProcessPlacement> {
        Ok(conditions.placement(&chain_placement(config, name)?))
    };
    let sink_socket = UdpSocket::bind("127.0.0.1:0").context("cannot bind the sink socket")?;
    efds_plc_sim::timing::enable_kernel_timestamps(&sink_socket);
    sink_socket.set_nonblocking(true)?;
    let sink_addr = sink_socket.local_addr()?;
    let send_socket = UdpSocket::bind("127.0.0.1:0").context("cannot bind the send socket")?;

    let (to_mca, mca_in) = bounded(CHANNEL_CAPACITY);
    let (to_ik, ik_in) = bounded(CHANNEL_CAPACITY);
    let (to_watchdog, watchdog_in) = bounded(CHANNEL_CAPACITY);
    let (to_encoder, encoder_in) =
        bounded::<(shared_types::ApprovedSetpoint, Trace)>(CHANNEL_CAPACITY);

    let mut mca = McaStage::new(config)?;
    let mut ik = IkStage::new(config)?;
    let mut watchdog = WatchdogStage::new(config)?;
    let mut encoder = EncoderStage::new(config)?;
    let mut vehicle = VehicleStage::new(config)?;

    let encoder_placement = place("plc_udp")?;
    let encoder_thread = spawn("threads/encoder", move || {
        apply_placement("threads/encoder", &encoder_placement);
        let mut outcome = EncoderOutcome {
            end_to_end: new_histogram()?,
            sent: 0,
            late: 0,
            rejected: 0,
        };
        let mut datagram = [0_u8; SETPOINT_V1_LEN + TRACE_LEN];
        for (setpoint, mut trace) in encoder_in.iter() {
            let started_ns = monotonic_ns();
            trace.receive_ns[4] = started_ns;
            let Some(encoded) = encoder.encode(started_ns, &setpoint) else {
                continue;
            };
            trace.publish_ns[4] = monotonic_ns();
            datagram[..SETPOINT_V1_LEN].copy_from_slice(&encoded);
            datagram[SETPOINT_V1_LEN..].copy_from_slice(&trace.to_bytes());
            if send_socket.send_to(&datagram, sink_addr).is_err() {
                continue;
            }
            let sent_ns = monotonic_ns();
            record_ns(
                &mut outcome.end_to_end,
                sent_ns.saturating_sub(trace.t_origin_ns),
            );
            if sent_ns > trace.t_origin_ns + period_ns {
                outcome.late += 1;
            }
            outcome.sent += 1;
        }
        outcome.rejected = encoder.rejected;
        Ok(outcome)
    })?;
    let watchdog_thread = relay(
        "threads/watchdog",
        3,
        place("watchdog")?,
        watchdog_in,
        to_encoder,
        move |now_ns, command| watchdog.step(now_ns, command),
    )?;
    let ik_thread = relay(
        "threads/ik",
        2,
        place("ik")?,
        ik_in,
        to_watchdog,
        move |_, pose| ik.step(pose),
    )?;
    let mca_thread = relay(
        "threads/mca",
        1,
        place("mca")?,
        mca_in,
        to_ik,
        move |_, motion| mca.step(motion),
    )?;

    let stop_sink = Arc::new(AtomicBool::new(false));
    let stop_in_sink = Arc::clone(&stop_sink);
    let stroke_max_m = config.platform.stroke_max_m;
    let payload_check = conditions.payload_check;
    let sink_thread = spawn("threads/sink", move || {
        let mut result = ModeResult::new("threads_crossbeam")?;
        let mut sink = TraceSink::new(period_ns, stroke_max_m, payload_check);
        sink.run(
            &sink_socket,
            &mut result.measures,
            &stop_in_sink,
            Duration::from_millis(1),
            None,
        );
        result.payload_errors = sink.payload_errors;
        Ok(result)
    })?;

    let vehicle_placement = place("vehicle")?;
    let vehicle_thread = spawn("threads/vehicle", move || {
        apply_placement("threads/vehicle", &vehicle_placement);
        let mut outcome = VehicleOutcome {
            lateness: new_histogram()?,
            ticks: 0,
            late_wakeups: 0,
            dropped: 0,
        };
        let mut stamper = Stamper::default();
        let start_ns = monotonic_ns();
        let end_ns = start_ns + duration.as_nanos() as u64;
        let mut timer = PeriodicTimer::new(period_ns, start_ns);
        let never = || false;
        while timer.next_deadline_ns() <= end_ns {
            let tick = timer.wait(&never);
            record_ns(&mut outcome.lateness, tick.lateness_ns());
            outcome.ticks += 1 + tick.skipped;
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
            if to_mca.try_send((motion, trace)).is_err() {
                outcome.dropped += 1;
            }
        }
        outcome.late_wakeups = timer.deadline_misses();
        Ok(outcome)
    })?;

    let vehicle = join(vehicle_thread, "vehicle")?;
    let mut dropped = vehicle.dropped;
    dropped += join(mca_thread, "mca")?;
    dropped += join(ik_thread, "ik")?;
    dropped += join(watchdog_thread, "watchdog")?;
    let encoder = join(encoder_thread, "encoder")?;
    // Let the last datagrams arrive, then stop the sink.
    std::thread::sleep(Duration::from_millis(20));
    stop_sink.store(true, Ordering::Relaxed);
    let mut result = join(sink_thread, "sink")?;
    result.merge(Measure::TimerLateness, &vehicle.lateness);
    result.merge(Measure::EndToEnd, &encoder.end_to_end);
    result.ticks = vehicle.ticks;
    result.timer_late_wakeups = vehicle.late_wakeups;
    result.deadline_misses = encoder.late + vehicle.ticks.saturating_sub(encoder.sent);
    if dropped > 0 || encoder.rejected > 0 {
        result.notes.push(format!(
            "{dropped} samples dropped on full channels, {} setpoints refused by the guard",
            encoder.rejected
        ));
    }
    Ok(result)
}
