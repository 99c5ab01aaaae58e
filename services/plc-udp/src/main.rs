//! `plc-udp`: sends the watchdog's approved setpoints to the PLC over UDP, after checking
//! each one again, and publishes the PLC's status datagrams as `PlcStatus`.

use std::net::{SocketAddr, UdpSocket};
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use core::time::Duration;
use efds_config::PlcFormat;
use efds_plc_udp::guard::{GuardTiming, LinkGuard};
use efds_plc_udp::link::{
    encode_datagram, Datagram, LinkCore, LinkOutput, LinkSettings, Notice, DATAGRAM_MAX_LEN,
};
use efds_plc_udp::protocol::{decode_status_v1, StatusFrame};
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{fallback_wait, monotonic_ns};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::{LatencyHistogram, LoopStats};
use shared_types::{ApprovedSetpoint, PlcStatus, SampleHeader, StageId};

/// The EFDS link to the PLC (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "plc-udp", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

const STATUS_PUBLISH_PERIOD_NS: u64 = 10_000_000;
const LATENCY_WINDOW_NS: u64 = 1_000_000_000;

/// The socket side of the link: encodes what the core decided and sends it.
struct Link {
    socket: UdpSocket,
    plc: SocketAddr,
    format: PlcFormat,
    sequence: u32,
    datagrams_sent: u64,
    send_errors: u64,
}

impl Link {
    fn send(&mut self, datagram: &Datagram) -> anyhow::Result<()> {
        let mut buffer = [0u8; DATAGRAM_MAX_LEN];
        let len = encode_datagram(
            datagram,
            self.format,
            self.sequence.wrapping_add(1),
            &mut buffer,
        )
        .context("cannot encode a setpoint")?;
        let sent = self.socket.send_to(&buffer[..len], self.plc);
        self.count_send(sent);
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

    /// The next status datagram from the configured PLC, if one is pending (non-blocking);
    /// datagrams from elsewhere and undecodable ones are counted and dropped.
    fn receive_status(
        &self,
        buffer: &mut [u8; 1500],
        status: &mut PlcStatus,
    ) -> Option<StatusFrame> {
        loop {
            match self.socket.recv_from(buffer) {
                Ok((len, from)) => {
                    if from != self.plc {
                        status.status_foreign += 1;
                        continue;
                    }
                    match decode_status_v1(&buffer[..len]) {
                        Ok(frame) => return Some(frame),
                        Err(_) => status.status_malformed += 1,
                    }
                }
                // WouldBlock: nothing more; other errors (e.g. ICMP port unreachable
                // reported as ConnectionRefused while the PLC is not up yet) are not
                // datagrams.
                Err(_) => return None,
            }
        }
    }
}

/// What the log says when the core notices something (once, when it happens).
fn log_notices(out: &LinkOutput, park_after_silence_ms: u32) {
    for notice in out.notices.iter().flatten() {
        match notice {
            Notice::ParkOnSilence => eprintln!(
                "plc-udp: no approved setpoint for {park_after_silence_ms} ms: told the PLC to park"
            ),
            Notice::ParkReleased => {
                eprintln!("plc-udp: the watchdog reports parked: setpoints resume")
            }
            Notice::PlcFault { state, fault_bits } => {
                eprintln!("plc-udp: the PLC reports state {state}, fault bits {fault_bits:#010x}")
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
    let guard = LinkGuard::new(
        &config.watchdog,
        &config.platform,
        GuardTiming::from_config(config),
    )?;
    let mut core = LinkCore::new(LinkSettings::from_config(config), guard, monotonic_ns());
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let silence_ms = config.plc.park_after_silence_ms;

    let mut stats = LoopStats::new()?;
    let mut window = LatencyHistogram::new()?;
    let mut total = LatencyHistogram::new()?;
    let mut status = PlcStatus::default();
    // When plc-udp took the newest setpoint that answered a vehicle tick: the watchdog →
    // plc-udp hop, carried (sampled at the status rate) in the PlcStatus header.
    let mut last_input_receive_ns = 0u64;
    let mut last_own_step_ns = 0u64;
    let mut last_setpoint_ns = 0u64;
    let mut next_status_ns = 0u64;
    let mut next_window_ns = monotonic_ns() + LATENCY_WINDOW_NS;
    let mut receive_buffer = [0u8; 1500];
    let mut rejections_logged = 0u64;
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;

    while !context.shutdown.requested() {
        // Woken by the watchdog; the fallback clock (status, silence, the core's own
        // steps) runs once per period when it is silent (efds_runtime::clock::fallback_wait).
        approved.wait(fallback_wait(
            monotonic_ns(),
            last_setpoint_ns,
            last_own_step_ns,
            period_ns,
        ))?;
        // Only the newest waiting setpoint goes to the core: after a stall of plc-udp
        // itself the older ones are superseded (counted), never sent as a burst; the
        // core's re-check then sends the newest only if it is within reach of the last
        // one sent over the time that really passed.
        let mut newest = None;
        while let Some(sample) = approved.receive()? {
            if newest.replace(sample).is_some() {
                status.setpoints_superseded += 1;
            }
        }
        if let Some(sample) = newest {
            let started_ns = monotonic_ns();
            last_setpoint_ns = started_ns;
            let out = core.step(started_ns, Some(&sample), None);
            log_notices(&out, silence_ms);
            if let Some(datagram) = out.datagram {
                link.send(&datagram)?;
                let sent_ns = monotonic_ns();
                if let Some(origin) = datagram.answers {
                    let latency_ns = sent_ns.saturating_sub(origin.t_origin_ns);
                    window.record_ns(latency_ns);
                    total.record_ns(latency_ns);
                    if sent_ns > origin.t_origin_ns + period_ns {
                        stats.deadline_misses += 1;
                    }
                    last_input_receive_ns = started_ns;
                }
                stats.record_loop(sent_ns.saturating_sub(started_ns));
            }
            if let Some(rejection) = out.rejection {
                let refused = core.guard().total_rejections();
                if refused.is_power_of_two() && refused != rejections_logged {
                    rejections_logged = refused;
                    eprintln!(
                        "plc-udp: refused approved setpoint (sequence {}): {rejection}; {refused} refused so far",
                        sample.header.sequence
                    );
                }
            }
        }
        while let Some(frame) = link.receive_status(&mut receive_buffer, &mut status) {
            let out = core.step(monotonic_ns(), None, Some(&frame));
            log_notices(&out, silence_ms);
            if let Some(datagram) = out.datagram {
                link.send(&datagram)?;
            }
        }
        let now_ns = monotonic_ns();
        last_own_step_ns = now_ns;
        let out = core.step(now_ns, None, None);
        log_notices(&out, silence_ms);
        if let Some(datagram) = out.datagram {
            link.send(&datagram)?;
        }
        if now_ns >= next_status_ns {
            next_status_ns = now_ns + STATUS_PUBLISH_PERIOD_NS;
            core.fill_status(now_ns, &mut status);
            let origin = core.last_tick();
            status.header = SampleHeader::for_sample::<PlcStatus>(
                origin.map_or(0, |o| o.tick),
                origin.map_or(0, |o| o.t_origin_ns),
            );
            status.header.t_input_publish_ns = origin.map_or(0, |o| o.t_publish_ns);
            status.header.t_input_receive_ns = last_input_receive_ns;
            status.datagrams_sent = link.datagrams_sent;
            status.last_sent_sequence = link.sequence;
            status.send_errors = link.send_errors;
            status.send_deadline_misses = stats.deadline_misses;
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
        let tick = core.last_tick().map_or(0, |o| o.tick);
        heartbeat.maybe_send(now_ns, tick, &stats, false)?;
        // The supervisor died: the watchdog parks its path and leaves; when its setpoints
        // have stopped and the PLC was told to park on that silence, plc-udp leaves too.
        if context.orphaned.requested() && core.park_latched() {
            eprintln!("plc-udp: the supervisor and the watchdog are gone: the PLC was told to park; leaving");
            break;
        }
    }
    // Leaving: tell the PLC to park by itself, repeated every 10 ms (a send can fail, a
    // datagram can be lost) until the PLC answers parking (or parked, off, e-stop, fault)
    // or the status timeout has passed (the PLC then parks on its own comm timeout).
    let since_ns = monotonic_ns();
    let mut next_park_ns = since_ns;
    let mut final_parks = 0u32;
    loop {
        let now_ns = monotonic_ns();
        if now_ns >= next_park_ns {
            match core.final_park(now_ns) {
                Some(datagram) => link.send(&datagram)?,
                None => break,
            }
            final_parks += 1;
            next_park_ns = now_ns + efds_plc_udp::link::PARK_REPEAT_NS;
        }
        while let Some(frame) = link.receive_status(&mut receive_buffer, &mut status) {
            core.step(monotonic_ns(), None, Some(&frame));
        }
        if core.final_park_done(since_ns, monotonic_ns()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    if final_parks > 1 {
        eprintln!("plc-udp: sent the final park {final_parks} times");
    }
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("plc-udp", run())
}
