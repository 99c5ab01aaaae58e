//! `plc-udp`: sends the watchdog's approved setpoints to the PLC over UDP, after checking
//! each one again, and publishes the PLC's status datagrams as `PlcStatus`.

use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use core::time::Duration;
use efds_config::PlcFormat;
use efds_plc_udp::guard::{Cleared, LinkGuard};
use efds_plc_udp::protocol::{
    decode_status_v1, encode_bare, encode_setpoint_v1, SetpointFrame, BARE_MAX_LEN, SETPOINT_V1_LEN,
};
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::monotonic_ns;
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::{LatencyHistogram, LoopStats};
use shared_types::{
    ApprovedSetpoint, PlcLinkState, PlcState, PlcStatus, SampleHeader, SetpointMode, StageId,
};

/// The EFDS link to the PLC (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "plc-udp", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

const STATUS_PUBLISH_PERIOD_NS: u64 = 10_000_000;
const LATENCY_WINDOW_NS: u64 = 1_000_000_000;
const PARK_REPEAT_NS: u64 = 10_000_000;
/// How long the PLC may report parking/parked while active setpoints go out (its first
/// status after a soft start takes up to one status period and a tick), ns.
const PLC_NOT_FOLLOWING_NS: u64 = 50_000_000;

struct Link {
    socket: UdpSocket,
    plc: SocketAddr,
    format: PlcFormat,
    sequence: u32,
    datagrams_sent: u64,
    send_errors: u64,
}

impl Link {
    fn send(&mut self, cleared: &Cleared, t_origin_ns: u64) -> anyhow::Result<()> {
        match self.format {
            PlcFormat::V1 => {
                let frame = SetpointFrame {
                    mode: cleared.mode,
                    sequence: self.sequence.wrapping_add(1),
                    t_origin_ns,
                    actuator_count: cleared.actuator_count,
                    stroke_m: cleared.stroke_m,
                };
                let mut buffer = [0u8; SETPOINT_V1_LEN];
                encode_setpoint_v1(&frame, &mut buffer).context("cannot encode a setpoint")?;
                let sent = self.socket.send_to(&buffer, self.plc);
                self.count_send(sent);
            }
            PlcFormat::Bare => {
                // The bare format has no mode: park and e-stop cannot be expressed, so only
                // the strokes of the watchdog's (parking) path go out.
                let mut buffer = [0u8; BARE_MAX_LEN];
                let len = encode_bare(&cleared.stroke_m[..cleared.actuator_count], &mut buffer)
                    .context("cannot encode a setpoint")?;
                let sent = self.socket.send_to(&buffer[..len], self.plc);
                self.count_send(sent);
            }
        }
        self.sequence = self.sequence.wrapping_add(1);
        self.datagrams_sent += 1;
        Ok(())
    }

    /// A failed send (EAGAIN on a full socket buffer, ENETUNREACH, ...) is counted and
    /// reported, never the end of plc-udp: the next setpoint is sent again 1 ms later, the
    /// park is repeated, and the PLC parks on its own timeout if nothing gets through.
    fn count_send(&mut self, sent: std::io::Result<usize>) {
        if let Err(err) = sent {
            self.send_errors += 1;
            if self.send_errors.is_power_of_two() {
                eprintln!(
                    "plc-udp: cannot send to the PLC at {}: {err}; {} send errors so far",
                    self.plc, self.send_errors
                );
            }
        }
    }
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::PlcUdp, &args.stage)?;
    let config = &context.config;
    let plc_addr = config.plc.plc_socket_addr()?;
    let host_addr = config.plc.host_socket_addr()?;
    let socket = UdpSocket::bind(host_addr).with_context(|| {
        format!("cannot bind the status port plc.host_address = {host_addr} (in use by another process?)")
    })?;
    socket
        .set_nonblocking(true)
        .context("cannot make the UDP socket non-blocking")?;
    let mut link = Link {
        socket,
        plc: plc_addr,
        format: config.plc.format,
        sequence: 0,
        datagrams_sent: 0,
        send_errors: 0,
    };

    let prefix = context.prefix();
    let approved =
        SampleService::<ApprovedSetpoint>::open_or_create(&context.node, prefix)?.subscriber()?;
    let mut status_publisher =
        SampleService::<PlcStatus>::open_or_create(&context.node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;
    let mut guard = LinkGuard::new(&config.watchdog, &config.platform, config.tick_period_s());
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let park_after_ns = u64::from(config.plc.park_after_silence_ms) * 1_000_000;
    let status_timeout_ns = u64::from(config.plc.status_timeout_ms) * 1_000_000;
    let own_gap_ns = (config.watchdog.stale_after_ms * 1e6) as u64;

    let mut stats = LoopStats::new()?;
    let mut window = LatencyHistogram::new()?;
    let mut total = LatencyHistogram::new()?;
    let mut status = PlcStatus::default();
    let mut last_approved_ns = monotonic_ns();
    let mut last_park_sent_ns = 0u64;
    let mut last_origin_tick = 0u64;
    let mut last_origin_ns = 0u64;
    // Publish time of that setpoint and when plc-udp took it: the watchdog → plc-udp hop,
    // carried (sampled at the status rate) in the PlcStatus header.
    let mut last_input_publish_ns = 0u64;
    let mut last_input_receive_ns = 0u64;
    let mut datagram_origin_ns = 0u64;
    let mut park_latched = false;
    let mut last_sent_mode = SetpointMode::Park;
    let mut plc_parking_since_ns: Option<u64> = None;
    let mut last_loop_ns = monotonic_ns();
    let mut next_status_ns = 0u64;
    let mut next_window_ns = monotonic_ns() + LATENCY_WINDOW_NS;
    let mut receive_buffer = [0u8; 1500];
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;

    while !context.shutdown.requested() {
        approved.wait(Duration::from_millis(1))?;
        // If plc-udp itself did not run for longer than the freshness limit (the machine
        // stalled), the setpoints queued meanwhile are stale and the silence it did not see
        // is not the watchdog's: restart the count from now.
        let woke_ns = monotonic_ns();
        if woke_ns.saturating_sub(last_loop_ns) > own_gap_ns {
            last_approved_ns = woke_ns;
        }
        last_loop_ns = woke_ns;
        while let Some(sample) = approved.receive()? {
            let started_ns = monotonic_ns();
            match guard.check(started_ns, &sample) {
                Ok(mut cleared) => {
                    // After plc-udp told the PLC to park (approved setpoints stopped), the PLC
                    // drives to the middle on its own: resuming active setpoints from
                    // wherever the watchdog's path is would jump. Keep sending park until
                    // the watchdog itself reaches parked (mode park).
                    if park_latched {
                        match cleared.mode {
                            SetpointMode::Park => {
                                park_latched = false;
                                eprintln!("plc-udp: the watchdog reports parked: setpoints resume");
                            }
                            SetpointMode::EStop | SetpointMode::Reset => {}
                            SetpointMode::Active | SetpointMode::Hold => {
                                cleared.mode = SetpointMode::Park
                            }
                        }
                    }
                    // The datagram's time never goes back: setpoints the watchdog made on
                    // its own clock while a command was late carry that clock's time.
                    datagram_origin_ns = datagram_origin_ns.max(sample.header.t_origin_ns);
                    link.send(&cleared, datagram_origin_ns)?;
                    last_sent_mode = cleared.mode;
                    let sent_ns = monotonic_ns();
                    last_approved_ns = sent_ns;
                    // Latency only for setpoints answering a new vehicle tick (the watchdog
                    // also steps on its own when the chain upstream is silent).
                    if sample.header.tick > last_origin_tick {
                        let latency_ns = sent_ns.saturating_sub(sample.header.t_origin_ns);
                        window.record_ns(latency_ns);
                        total.record_ns(latency_ns);
                        if sent_ns > sample.header.t_origin_ns + period_ns {
                            stats.deadline_misses += 1;
                        }
                        last_origin_tick = sample.header.tick;
                        last_origin_ns = sample.header.t_origin_ns;
                        last_input_publish_ns = sample.header.t_publish_ns;
                        last_input_receive_ns = started_ns;
                    }
                    stats.record_loop(sent_ns.saturating_sub(started_ns));
                }
                Err(rejection) => {
                    status.setpoints_rejected = guard.total_rejections();
                    if status.setpoints_rejected.is_power_of_two() {
                        eprintln!(
                            "plc-udp: refused approved setpoint (sequence {}): {rejection}; {} refused so far",
                            sample.header.sequence, status.setpoints_rejected
                        );
                    }
                }
            }
        }
        let now_ns = monotonic_ns();
        if link.datagrams_sent > 0
            && link.format == PlcFormat::V1
            && now_ns.saturating_sub(last_approved_ns) > park_after_ns
            && now_ns.saturating_sub(last_park_sent_ns) > PARK_REPEAT_NS
        {
            datagram_origin_ns = datagram_origin_ns.max(now_ns);
            send_park(&mut link, &guard, datagram_origin_ns)?;
            if !park_latched {
                eprintln!(
                    "plc-udp: no approved setpoint for {} ms: told the PLC to park",
                    config.plc.park_after_silence_ms
                );
            }
            park_latched = true;
            last_park_sent_ns = now_ns;
        }
        drain_status(&link, &mut receive_buffer, &mut status, now_ns);
        // A PLC that parks by itself (its communication timeout) while active setpoints go
        // out has latched that timeout: acknowledge with park until the watchdog has
        // parked too (it faults when the PLC does not follow).
        let plc_parking = status.t_last_status_ns != 0
            && now_ns.saturating_sub(status.t_last_status_ns) <= status_timeout_ns
            && matches!(
                PlcState::from_code(status.plc_state),
                Some(PlcState::Parking | PlcState::Parked | PlcState::Off)
            );
        if plc_parking && last_sent_mode == SetpointMode::Active && !park_latched {
            let since_ns = *plc_parking_since_ns.get_or_insert(now_ns);
            if now_ns.saturating_sub(since_ns) > PLC_NOT_FOLLOWING_NS {
                park_latched = true;
                eprintln!(
                    "plc-udp: the PLC parks by itself while setpoints are active: sending park until the watchdog parks"
                );
            }
        } else {
            plc_parking_since_ns = None;
        }
        if now_ns >= next_status_ns {
            next_status_ns = now_ns + STATUS_PUBLISH_PERIOD_NS;
            status.link_state = if status.t_last_status_ns == 0 {
                PlcLinkState::NoStatusYet
            } else if now_ns.saturating_sub(status.t_last_status_ns) > status_timeout_ns {
                PlcLinkState::Timeout
            } else {
                PlcLinkState::Ok
            }
            .code();
            status.header = SampleHeader::for_sample::<PlcStatus>(last_origin_tick, last_origin_ns);
            status.header.t_input_publish_ns = last_input_publish_ns;
            status.header.t_input_receive_ns = last_input_receive_ns;
            status.datagrams_sent = link.datagrams_sent;
            status.send_errors = link.send_errors;
            status.send_deadline_misses = stats.deadline_misses;
            status.setpoints_rejected = guard.total_rejections();
            status.e2e_latency_p50_ns = window.quantile_ns(0.5);
            status.e2e_latency_p99_ns = window.quantile_ns(0.99);
            status.e2e_latency_max_ns = window.max_ns();
            status.e2e_total_p50_ns = total.quantile_ns(0.5);
            status.e2e_total_p99_ns = total.quantile_ns(0.99);
            status.e2e_total_p999_ns = total.quantile_ns(0.999);
            status.e2e_total_max_ns = total.max_ns();
            status_publisher.publish(status)?;
        }
        if now_ns >= next_window_ns {
            next_window_ns = now_ns + LATENCY_WINDOW_NS;
            window.reset();
        }
        heartbeat.maybe_send(now_ns, last_origin_tick, &stats, false)?;
    }
    // Leaving: tell the PLC to park by itself (it would on its communication timeout too).
    if link.datagrams_sent > 0 && link.format == PlcFormat::V1 {
        send_park(&mut link, &guard, monotonic_ns())?;
    }
    Ok(())
}

/// Mode park with the last cleared strokes (the PLC ignores them and drives to the middle).
fn send_park(link: &mut Link, guard: &LinkGuard, t_origin_ns: u64) -> anyhow::Result<()> {
    let Some(stroke_m) = guard.last_sent_stroke_m() else {
        return Ok(());
    };
    let cleared = Cleared {
        mode: SetpointMode::Park,
        stroke_m,
        actuator_count: guard.actuator_count(),
    };
    link.send(&cleared, t_origin_ns)
}

/// Read every pending status datagram (non-blocking); only the configured PLC is heard.
fn drain_status(link: &Link, buffer: &mut [u8; 1500], status: &mut PlcStatus, now_ns: u64) {
    loop {
        match link.socket.recv_from(buffer) {
            Ok((len, from)) => {
                if from != link.plc {
                    status.status_foreign += 1;
                    continue;
                }
                match decode_status_v1(&buffer[..len]) {
                    Ok(frame) => {
                        report_plc_fault(status, frame.state, frame.fault_bits);
                        status.status_received += 1;
                        status.t_last_status_ns = now_ns;
                        status.plc_state = frame.state.code();
                        status.last_accepted_sequence = frame.last_accepted_sequence;
                        status.fault_bits = frame.fault_bits;
                        status.actual_stroke_m = frame.actual_stroke_m;
                    }
                    Err(_) => status.status_malformed += 1,
                }
            }
            // WouldBlock: nothing more; other errors (e.g. ICMP port unreachable reported
            // as ConnectionRefused while the PLC is not up yet) are not datagrams.
            Err(_) => return,
        }
    }
}

/// Say once when the PLC starts reporting a fault or e-stop, or its fault bits change (the
/// watchdog acts on the state it reads from `PlcStatus`; this is for the operator's log).
fn report_plc_fault(status: &PlcStatus, state: PlcState, fault_bits: u32) {
    let was = PlcState::from_code(status.plc_state);
    let faulted = matches!(state, PlcState::Fault | PlcState::EStop);
    let first = status.status_received == 0;
    if (faulted && (first || was != Some(state))) || (!first && fault_bits != status.fault_bits) {
        eprintln!("plc-udp: the PLC reports state {state}, fault bits {fault_bits:#010x}");
    }
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("plc-udp", run())
}
