//! The real-time shell around [`PlcSim`]: a UDP socket and the 1 ms simulation clock.
//!
//! The loop never spins: it sleeps until the next step's absolute deadline
//! (`start + k × 1 ms`, `Instant`), then takes every datagram that arrived meanwhile from
//! the non-blocking socket, then runs the step. A socket read timeout would be the
//! obvious way to wait, but Linux keeps `SO_RCVTIMEO` in scheduler ticks: a 0.5 ms
//! timeout measured 5 to 12 ms on this machine, where `nanosleep` (a high-resolution
//! timer) wakes within 0.1 ms. The core stamps a datagram with the step it is handed to,
//! and the shell hands each datagram to the step it arrived in by the kernel's arrival
//! stamp (`SO_TIMESTAMPNS`), so nothing is lost by reading at step boundaries. A late
//! wake-up is caught up by running the missed steps at once, each with the datagrams
//! that arrived in it: simulated time never drifts from real time, and a stall of the
//! simulator's own process (a busy or descheduled VM) is not taken for the host falling
//! silent. Without kernel stamps a datagram is taken as arrived when it is read.

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::impair::{Impairer, ImpairmentCounts};
use crate::interval_log::{IntervalLog, IntervalLogReport};
use crate::sim::{PlcSim, STEP_NS};
use crate::timing::{self, ArrivalReport, ArrivalTiming};
use crate::wire::STATUS_LEN;
use efds_runtime::clock::monotonic_ns;

/// Largest datagram read; anything longer is truncated to this and counted as a size
/// error like any other datagram of the wrong size.
const RECEIVE_BUFFER_LEN: usize = 2048;
/// Most datagrams taken from the socket before a step (the host sends one per tick).
const MAX_DATAGRAMS_PER_STEP: usize = 64;
/// The socket's receive queue asked of the kernel, bytes (Linux doubles it for its own
/// bookkeeping and caps it at `net.core.rmem_max`): on loopback a setpoint takes about
/// 1 KiB of it, so the simulator can stall about a second without losing one.
const RECEIVE_QUEUE_BYTES: usize = 1 << 20;
/// An interval of the interval log ends when a datagram stamped after its end is read,
/// or, with the socket drained, this long after its end on the loop's clock (an idle
/// link): a datagram that arrived before the end is read within it unless the loop
/// stalled this long.
const INTERVAL_CLOSE_SLACK_NS: u64 = 5_000_000;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ExitReason {
    /// The requested duration passed.
    Duration,
    /// SIGINT or SIGTERM (the stop flag).
    Signal,
    /// A socket error; the text says which.
    Error(String),
}

impl ExitReason {
    /// The text written to the report.
    pub fn describe(&self) -> String {
        match self {
            ExitReason::Duration => "duration".into(),
            ExitReason::Signal => "signal".into(),
            ExitReason::Error(message) => format!("error: {message}"),
        }
    }
}

/// What the shell itself counted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShellCounters {
    /// Real time from the start of the loop to its end, s.
    pub wall_time_s: f64,
    /// Status datagrams sent.
    pub status_sent: u64,
    /// Status datagrams the socket refused to send.
    pub status_send_errors: u64,
    /// Receive errors that were survived (ICMP port unreachable reported back).
    pub receive_errors: u64,
    /// Simulation steps run more than one step after their deadline (caught up).
    pub late_steps: u64,
}

/// The end of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeOutcome {
    /// Why it ended.
    pub exit: ExitReason,
    /// The shell's counters.
    pub counters: ShellCounters,
    /// What the link impairments did (all zero without `[plc_sim.impairments]`).
    pub impairments: ImpairmentCounts,
    /// When the datagrams arrived: latency from their tick, period jitter.
    pub arrivals: ArrivalReport,
    /// The interval log of the end-to-end latency, if one was written.
    pub interval_log: Option<IntervalLogReport>,
}

/// Run `sim` on `socket` until `stop` is set, `duration` has passed, or the socket
/// fails; status datagrams go to `reply_to`.
pub fn serve(
    socket: &UdpSocket,
    sim: &mut PlcSim,
    reply_to: SocketAddr,
    duration: Option<Duration>,
    stop: &AtomicBool,
) -> ServeOutcome {
    serve_with_log(socket, sim, reply_to, duration, stop, None)
}

/// [`serve`], also writing every timed datagram's end-to-end latency to `interval_log`.
pub fn serve_with_log(
    socket: &UdpSocket,
    sim: &mut PlcSim,
    reply_to: SocketAddr,
    duration: Option<Duration>,
    stop: &AtomicBool,
    mut interval_log: Option<IntervalLog>,
) -> ServeOutcome {
    let step = Duration::from_nanos(STEP_NS);
    let start = Instant::now();
    let mut next_step = start + step;
    let mut counters = ShellCounters {
        wall_time_s: 0.0,
        status_sent: 0,
        status_send_errors: 0,
        receive_errors: 0,
        late_steps: 0,
    };
    let mut receive_buffer = [0_u8; RECEIVE_BUFFER_LEN];
    let mut status_buffer = [0_u8; STATUS_LEN];
    let mut status_datagrams = [[0_u8; STATUS_LEN]; 2];
    // The link between host and PLC, perfect unless `[plc_sim.impairments]` says otherwise.
    let mut impairer = Impairer::new(&sim.settings().params.impairments);
    let mut garbage_buffer = [0_u8; STATUS_LEN];
    let mut steps = 0_u64;
    if let Err(err) = socket.set_nonblocking(true) {
        return ServeOutcome {
            exit: ExitReason::Error(format!("cannot make the socket non-blocking: {err}")),
            counters,
            impairments: impairer.counts(),
            arrivals: ArrivalReport::default(),
            interval_log: interval_log.map(|log| log.finish(monotonic_ns())),
        };
    }
    // Arrival times from the kernel's stamps (the loop reads only at step boundaries).
    let mut arrivals = match ArrivalTiming::new(sim.settings().nominal_period_ns) {
        Ok(arrivals) => arrivals,
        Err(err) => {
            return ServeOutcome {
                exit: ExitReason::Error(format!("cannot allocate the arrival histograms: {err}")),
                counters,
                impairments: impairer.counts(),
                arrivals: ArrivalReport::default(),
                interval_log: interval_log.map(|log| log.finish(monotonic_ns())),
            }
        }
    };
    if !timing::enable_kernel_timestamps(socket) {
        eprintln!("plc-sim: the kernel refused SO_TIMESTAMPNS: arrival times are read times (up to 1 ms late)");
    }
    if !timing::enlarge_receive_buffer(socket, RECEIVE_QUEUE_BYTES) {
        eprintln!(
            "plc-sim: the kernel refused a {RECEIVE_QUEUE_BYTES}-byte receive buffer: a stall of the simulator may drop datagrams"
        );
    }
    // The step deadlines on the clock of the kernel's stamps: step k ends at
    // `start_ns + k × STEP_NS`, as `next_step` is `start + k × step`.
    let start_ns = monotonic_ns();
    // A datagram read from the socket that arrived after the deadline of the step being
    // run; it stays in `receive_buffer` and is handed to the step it arrived in.
    let mut pending: Option<timing::Arrival> = None;
    let exit = 'run: loop {
        if stop.load(Ordering::Relaxed) {
            break ExitReason::Signal;
        }
        let now = Instant::now();
        if duration.is_some_and(|limit| now.duration_since(start) >= limit) {
            break ExitReason::Duration;
        }
        if next_step > now {
            std::thread::sleep(next_step - now);
            continue;
        }
        let mut drained = false;
        while next_step <= now {
            drained = false;
            // Every datagram that arrived by this step's deadline goes to this step, by
            // the kernel's stamp: after a stall of the simulator itself the queued
            // datagrams are spread over the steps they arrived in, so the PLC's own
            // stall is never taken for silence of the host (a comm timeout). Bounded,
            // so that a flood cannot starve the clock; the rest waits a step.
            let deadline_ns =
                start_ns.saturating_add(steps.saturating_add(1).saturating_mul(STEP_NS));
            for _ in 0..MAX_DATAGRAMS_PER_STEP {
                let arrival = match pending.take() {
                    Some(arrival) => arrival,
                    None => match timing::receive(socket, &mut receive_buffer) {
                        Ok(arrival) => arrival,
                        Err(err) => match err.kind() {
                            ErrorKind::WouldBlock | ErrorKind::TimedOut => {
                                drained = true;
                                break;
                            }
                            ErrorKind::Interrupted => continue,
                            ErrorKind::ConnectionRefused | ErrorKind::ConnectionReset => {
                                counters.receive_errors += 1;
                                continue;
                            }
                            _ => break 'run ExitReason::Error(format!("receive failed: {err}")),
                        },
                    },
                };
                if arrival.arrival_ns > deadline_ns {
                    pending = Some(arrival);
                    break;
                }
                let datagram = receive_buffer.get(..arrival.len).unwrap_or(&receive_buffer);
                let latency_ns = arrivals.record(datagram, &arrival);
                if let (Some(log), Some(latency_ns)) = (interval_log.as_mut(), latency_ns) {
                    log.rotate_if_due(arrival.arrival_ns);
                    log.record(latency_ns);
                }
                impairer.on_receive(steps, datagram, |d| {
                    sim.on_datagram(d);
                });
            }
            if now.duration_since(next_step) >= step {
                counters.late_steps += 1;
            }
            impairer.release(steps, |d| {
                sim.on_datagram(d);
            });
            steps += 1;
            if sim.step() {
                // The real status (or the frozen one), then a replayed or spoofed one
                // while those test events last; a lost status loses only the real one.
                let count = sim.next_status_datagrams(&mut status_datagrams);
                for (index, datagram) in status_datagrams.iter().take(count).enumerate() {
                    if index == 0 && !impairer.pass_status(steps) {
                        continue;
                    }
                    match socket.send_to(datagram, reply_to) {
                        Ok(_) => counters.status_sent += 1,
                        Err(_) => counters.status_send_errors += 1,
                    }
                }
            }
            if impairer.garbage_due(steps) {
                sim.encode_status(&mut status_buffer);
                if let Some(len) =
                    impairer.garbage_status(steps, &status_buffer, &mut garbage_buffer)
                {
                    let garbage = garbage_buffer.get(..len).unwrap_or(&garbage_buffer);
                    // Counted by the impairer; a refused send is the shell's usual error.
                    if socket.send_to(garbage, reply_to).is_err() {
                        counters.status_send_errors += 1;
                    }
                }
            }
            next_step += step;
        }
        // On the loop's clock only with the socket drained: datagrams still queued after
        // a long stall close the intervals by their own stamps.
        if let (Some(log), true) = (interval_log.as_mut(), drained && pending.is_none()) {
            log.rotate_if_due(monotonic_ns().saturating_sub(INTERVAL_CLOSE_SLACK_NS));
        }
    };
    counters.wall_time_s = start.elapsed().as_secs_f64();
    ServeOutcome {
        exit,
        counters,
        impairments: impairer.counts(),
        arrivals: arrivals.report(),
        interval_log: interval_log.map(|log| log.finish(monotonic_ns())),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::sim::{SimSettings, WireFormat};
    use crate::test_support::{setpoint_v1, status_fields};
    use crate::wire::{Mode, SETPOINT_LEN};

    #[test]
    fn loopback_round_trip_with_hand_encoded_datagrams() {
        let settings = SimSettings {
            format: WireFormat::V1,
            actuator_count: 3,
            stroke_min_m: 0.0,
            stroke_max_m: 0.35,
            nominal_period_ns: 1_000_000,
            params: efds_config::PlcSimParams::default(),
            platform: efds_config::PlatformParams::default(),
        };
        let mut sim = PlcSim::new(settings).unwrap();
        let plc_socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let plc_address = plc_socket.local_addr().unwrap();
        let host_socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let host_address = host_socket.local_addr().unwrap();
        host_socket
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_in_thread = Arc::clone(&stop);
        let runner = std::thread::spawn(move || {
            let outcome = serve(&plc_socket, &mut sim, host_address, None, &stop_in_thread);
            (outcome, sim.report())
        });

        // 20 active setpoints at the middle (17500), then one with a broken CRC.
        let sent = 20_u32;
        for sequence in 1..=sent {
            let datagram = setpoint_v1(
                Mode::Active,
                sequence,
                u64::from(sequence) * 1_000_000,
                3,
                [17_500, 17_500, 17_500, 0, 0, 0],
            );
            host_socket.send_to(&datagram, plc_address).unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        let mut broken: [u8; SETPOINT_LEN] = setpoint_v1(Mode::Active, sent + 1, 0, 3, [17_500; 6]);
        broken[30] ^= 0xFF;
        host_socket.send_to(&broken, plc_address).unwrap();

        // Read status datagrams until one reports the last accepted sequence.
        let mut buffer = [0_u8; 64];
        let mut fields = None;
        for _ in 0..500 {
            let (len, from) = host_socket.recv_from(&mut buffer).unwrap();
            assert_eq!(from, plc_address);
            assert_eq!(len, STATUS_LEN);
            let decoded = status_fields(&buffer[..len]);
            if decoded.last_accepted_sequence == sent {
                fields = Some(decoded);
                break;
            }
        }
        let fields = fields.expect("a status with the last sequence");
        assert_eq!(&buffer[..4], b"EFDT");
        assert_eq!(fields.version, 1);
        assert!(fields.crc_ok);
        // Active, or parking by itself if this shared machine stalled the sender for
        // 100 ms: either way strokes at the middle within 0.01 mm.
        assert!(fields.state == 3 || fields.state == 1 || fields.state == 2);
        assert_eq!(&fields.stroke_units[..3], &[17_500, 17_500, 17_500]);
        assert_eq!(&fields.stroke_units[3..], &[0, 0, 0]);

        // Give the broken datagram time to arrive before stopping: wait for the next
        // status after it was sent.
        host_socket.recv_from(&mut buffer).unwrap();
        host_socket.recv_from(&mut buffer).unwrap();
        stop.store(true, Ordering::Relaxed);
        let (outcome, report) = runner.join().unwrap();
        assert_eq!(outcome.exit, ExitReason::Signal);
        assert!(outcome.counters.status_sent >= 1);
        assert_eq!(report.datagrams_received, u64::from(sent) + 1);
        assert_eq!(report.datagrams_accepted, u64::from(sent));
        assert_eq!(report.datagrams_malformed.get("crc"), Some(&1));
        assert_eq!(report.sequence_errors, 0);
        assert_eq!(report.violations, 0, "{:?}", report.first_violations);
    }
}
