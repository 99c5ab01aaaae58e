//! The link's decisions, pure and unit-tested: which datagram goes to the PLC and when.
//!
//! [`LinkCore::step`] takes the time, at most one approved setpoint and at most one
//! decoded status datagram, and answers with at most one datagram to send. It owns:
//! - the re-check of every approved setpoint ([`LinkGuard`]);
//! - the **park on silence**: no approved setpoint for `plc.park_after_silence_ms` → mode
//!   park, repeated every 10 ms, and latched: active/hold setpoints are rewritten to park
//!   until the watchdog itself reports parked (the PLC drives to the middle on its own, so
//!   resuming from wherever the watchdog's path is would jump);
//! - the **own-gap rule**: when the link itself did not run for longer than the
//!   freshness limit (the machine stalled), the silence it did not see is not the
//!   watchdog's, and the count restarts;
//! - a PLC that parks by itself (its communication timeout) is only reported (its state
//!   in `PlcStatus`): the watchdog alone decides that the PLC does not follow
//!   (`watchdog.plc_not_following_ms`), faults and sends park itself;
//! - the datagram's origin time, which never goes back;
//! - the link state (no status yet, ok, timeout) and the PLC's last reported state;
//! - the PLC's **status sequence**: a status from the PLC's own address whose sequence
//!   does not advance (a repeat or a step back: a frozen, replayed or spoofed status) is
//!   dropped and counted (`PlcStatus.status_out_of_order`), never believed; after the
//!   status timeout any sequence is accepted again, counted as a restart (a PLC that
//!   powered up again). The watchdog decides what either means.
//!
//! `main.rs` only moves bytes: it waits, receives samples, decodes status datagrams,
//! encodes and sends what the core answers, and publishes `PlcStatus`.

use efds_config::{Config, PlcFormat};
use shared_types::{ApprovedSetpoint, PlcLinkState, PlcState, PlcStatus, SetpointMode};

#[cfg(test)]
use crate::guard::GuardTiming;
use crate::guard::{Cleared, LinkGuard, Rejection};
use crate::protocol::{
    encode_bare, encode_setpoint_v1, EncodeError, SetpointFrame, StatusFrame, BARE_MAX_LEN,
    SETPOINT_V1_LEN,
};

/// Room for a datagram of either format, bytes.
pub const DATAGRAM_MAX_LEN: usize = if SETPOINT_V1_LEN > BARE_MAX_LEN {
    SETPOINT_V1_LEN
} else {
    BARE_MAX_LEN
};

/// Encode `datagram` in `format` with the wire sequence `sequence` into `out`; returns the
/// length. The bare format has no mode: park and e-stop cannot be expressed, so only the
/// strokes of the watchdog's (parking) path go out.
pub fn encode_datagram(
    datagram: &Datagram,
    format: PlcFormat,
    sequence: u32,
    out: &mut [u8; DATAGRAM_MAX_LEN],
) -> Result<usize, EncodeError> {
    let cleared = &datagram.cleared;
    match format {
        PlcFormat::V1 => {
            let frame = SetpointFrame {
                mode: cleared.mode,
                sequence,
                t_origin_ns: datagram.t_origin_ns,
                actuator_count: cleared.actuator_count,
                stroke_m: cleared.stroke_m,
            };
            let mut buffer = [0u8; SETPOINT_V1_LEN];
            encode_setpoint_v1(&frame, &mut buffer)?;
            out[..SETPOINT_V1_LEN].copy_from_slice(&buffer);
            Ok(SETPOINT_V1_LEN)
        }
        PlcFormat::Bare => {
            let mut buffer = [0u8; BARE_MAX_LEN];
            let len = encode_bare(&cleared.stroke_m[..cleared.actuator_count], &mut buffer)?;
            out[..len].copy_from_slice(&buffer[..len]);
            Ok(len)
        }
    }
}

/// How often the park on silence is repeated, ns.
pub const PARK_REPEAT_NS: u64 = 10_000_000;

/// The windows the core works with, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkSettings {
    /// No approved setpoint for this long → park (`plc.park_after_silence_ms`).
    pub park_after_silence_ns: u64,
    /// A status older than this means the link timed out (`plc.status_timeout_ms`).
    pub status_timeout_ns: u64,
    /// A gap in the link's own loop longer than this restarts the silence count
    /// (`watchdog.stale_after_ms`).
    pub own_gap_ns: u64,
    /// False for the bare format, which has no mode: nothing but strokes can be said.
    pub has_modes: bool,
}

impl LinkSettings {
    /// From the configuration.
    pub fn from_config(config: &Config) -> Self {
        Self {
            park_after_silence_ns: u64::from(config.plc.park_after_silence_ms) * 1_000_000,
            status_timeout_ns: u64::from(config.plc.status_timeout_ms) * 1_000_000,
            own_gap_ns: (config.watchdog.stale_after_ms * 1e6) as u64,
            has_modes: config.plc.format == PlcFormat::V1,
        }
    }
}

/// The vehicle tick a datagram answers, for the end-to-end latency.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickOrigin {
    /// The vehicle tick.
    pub tick: u64,
    /// Its origin time, ns.
    pub t_origin_ns: u64,
    /// When the watchdog published the setpoint, ns.
    pub t_publish_ns: u64,
}

/// One datagram to encode and send.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Datagram {
    /// Mode and strokes.
    pub cleared: Cleared,
    /// The origin time to put on the wire (never earlier than the last one), ns.
    pub t_origin_ns: u64,
    /// Set when the datagram answers a new vehicle tick (the watchdog also steps on its
    /// own clock when upstream is silent; those are not latency samples).
    pub answers: Option<TickOrigin>,
}

/// Something the operator's log should say, once, when it happens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Notice {
    /// No approved setpoint for the silence window: the PLC was told to park.
    ParkOnSilence,
    /// The watchdog reports parked: setpoints resume.
    ParkReleased,
    /// The PLC reports a fault or e-stop, or its fault bits changed.
    PlcFault {
        /// Its state.
        state: PlcState,
        /// Its fault bits.
        fault_bits: u32,
    },
}

/// What one step decided.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkOutput {
    /// The datagram to send now, if any.
    pub datagram: Option<Datagram>,
    /// Why the approved setpoint of this step was refused (counted, never sent).
    pub rejection: Option<Rejection>,
    /// What to log (at most one of each source per step).
    pub notices: [Option<Notice>; 2],
}

impl LinkOutput {
    fn notice(&mut self, notice: Notice) {
        if let Some(slot) = self.notices.iter_mut().find(|n| n.is_none()) {
            *slot = Some(notice);
        }
    }
}

/// What the PLC last said.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct PlcView {
    /// When its last valid status arrived, ns (None: none yet).
    t_last_status_ns: Option<u64>,
    state: Option<PlcState>,
    fault_bits: u32,
    last_accepted_sequence: u32,
    actual_stroke_m: [f64; shared_types::MAX_ACTUATORS],
    status_sequence: u32,
    received: u64,
    out_of_order: u64,
    restarts: u64,
}

/// The link's state machine; see the module documentation.
#[derive(Debug, Clone)]
pub struct LinkCore {
    settings: LinkSettings,
    guard: LinkGuard,
    /// When an approved setpoint last went out (or the silence count restarted), ns.
    last_approved_ns: u64,
    last_park_sent_ns: u64,
    last_step_ns: u64,
    /// The own-gap rule restarted the silence count since the last approved setpoint:
    /// it forgives one stall per silence, so that periodic starvation of plc-udp cannot
    /// postpone the park forever.
    gap_forgiven: bool,
    datagram_origin_ns: u64,
    park_latched: bool,
    datagrams: u64,
    last_tick: Option<TickOrigin>,
    plc: PlcView,
}

impl LinkCore {
    /// A core that starts at `now_ns` with nothing sent.
    pub fn new(settings: LinkSettings, guard: LinkGuard, now_ns: u64) -> Self {
        Self {
            settings,
            guard,
            last_approved_ns: now_ns,
            last_park_sent_ns: 0,
            last_step_ns: now_ns,
            gap_forgiven: false,
            datagram_origin_ns: 0,
            park_latched: false,
            datagrams: 0,
            last_tick: None,
            plc: PlcView::default(),
        }
    }

    /// One step at `now_ns` (monotonic, ns) with at most one approved setpoint and at most
    /// one decoded status datagram from the configured PLC.
    pub fn step(
        &mut self,
        now_ns: u64,
        approved: Option<&ApprovedSetpoint>,
        status: Option<&StatusFrame>,
    ) -> LinkOutput {
        let mut out = LinkOutput::default();
        if now_ns.saturating_sub(self.last_step_ns) > self.settings.own_gap_ns && !self.gap_forgiven
        {
            self.last_approved_ns = now_ns;
            self.gap_forgiven = true;
        }
        self.last_step_ns = self.last_step_ns.max(now_ns);
        if let Some(sample) = approved {
            self.on_approved(now_ns, sample, &mut out);
        }
        if let Some(frame) = status {
            self.on_status(now_ns, frame, &mut out);
        }
        if out.datagram.is_none() {
            self.park_on_silence(now_ns, &mut out);
        }
        out
    }

    fn on_approved(&mut self, now_ns: u64, sample: &ApprovedSetpoint, out: &mut LinkOutput) {
        let mut cleared = match self.guard.check(now_ns, sample) {
            Ok(cleared) => cleared,
            Err(rejection) => {
                out.rejection = Some(rejection);
                return;
            }
        };
        if self.park_latched {
            match cleared.mode {
                SetpointMode::Park => {
                    self.park_latched = false;
                    out.notice(Notice::ParkReleased);
                }
                SetpointMode::EStop | SetpointMode::Reset => {}
                SetpointMode::Active | SetpointMode::Hold => cleared.mode = SetpointMode::Park,
            }
        }
        // Setpoints the watchdog made on its own clock while a command was late carry
        // that clock's time: the wire's time never goes back.
        self.datagram_origin_ns = self.datagram_origin_ns.max(sample.header.t_origin_ns);
        let answers = (self.last_tick.is_none_or(|t| sample.header.tick > t.tick)).then(|| {
            let origin = TickOrigin {
                tick: sample.header.tick,
                t_origin_ns: sample.header.t_origin_ns,
                t_publish_ns: sample.header.t_publish_ns,
            };
            self.last_tick = Some(origin);
            origin
        });
        self.last_approved_ns = now_ns;
        self.gap_forgiven = false;
        self.datagrams += 1;
        out.datagram = Some(Datagram {
            cleared,
            t_origin_ns: self.datagram_origin_ns,
            answers,
        });
    }

    fn on_status(&mut self, now_ns: u64, frame: &StatusFrame, out: &mut LinkOutput) {
        let first = self.plc.received == 0;
        let mut restarts = self.plc.restarts;
        if !first {
            let delta = frame.status_sequence.wrapping_sub(self.plc.status_sequence);
            if delta == 0 || delta > u32::MAX / 2 {
                if self.status_fresh(now_ns) {
                    // Not ahead of the last one while the PLC is live: frozen, replayed
                    // or from a second sender on its address. Never believed.
                    self.plc.out_of_order += 1;
                    return;
                }
                restarts += 1;
            }
        }
        let faulted = matches!(frame.state, PlcState::Fault | PlcState::EStop);
        if (faulted && (first || self.plc.state != Some(frame.state)))
            || (!first && frame.fault_bits != self.plc.fault_bits)
        {
            out.notice(Notice::PlcFault {
                state: frame.state,
                fault_bits: frame.fault_bits,
            });
        }
        self.plc = PlcView {
            t_last_status_ns: Some(now_ns),
            state: Some(frame.state),
            fault_bits: frame.fault_bits,
            last_accepted_sequence: frame.last_accepted_sequence,
            actual_stroke_m: frame.actual_stroke_m,
            status_sequence: frame.status_sequence,
            received: self.plc.received + 1,
            out_of_order: self.plc.out_of_order,
            restarts,
        };
    }

    fn park_on_silence(&mut self, now_ns: u64, out: &mut LinkOutput) {
        let silent =
            now_ns.saturating_sub(self.last_approved_ns) > self.settings.park_after_silence_ns;
        let repeat_due = now_ns.saturating_sub(self.last_park_sent_ns) > PARK_REPEAT_NS;
        if self.datagrams == 0 || !self.settings.has_modes || !silent || !repeat_due {
            return;
        }
        self.datagram_origin_ns = self.datagram_origin_ns.max(now_ns);
        if let Some(datagram) = self.park_datagram() {
            out.datagram = Some(datagram);
            self.datagrams += 1;
        }
        if !self.park_latched {
            out.notice(Notice::ParkOnSilence);
        }
        self.park_latched = true;
        self.last_park_sent_ns = now_ns;
    }

    fn status_fresh(&self, now_ns: u64) -> bool {
        self.plc
            .t_last_status_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= self.settings.status_timeout_ns)
    }

    /// Mode park with the last cleared strokes (the PLC ignores them and drives to the
    /// middle); None before anything was cleared.
    fn park_datagram(&self) -> Option<Datagram> {
        let stroke_m = self.guard.last_sent_stroke_m()?;
        Some(Datagram {
            cleared: Cleared {
                mode: SetpointMode::Park,
                stroke_m,
                actuator_count: self.guard.actuator_count(),
            },
            t_origin_ns: self.datagram_origin_ns,
            answers: None,
        })
    }

    /// The park to send when plc-udp leaves (the PLC would park on its communication
    /// timeout too): only after something was sent, and only in a format with modes.
    pub fn final_park(&mut self, now_ns: u64) -> Option<Datagram> {
        if self.datagrams == 0 || !self.settings.has_modes {
            return None;
        }
        self.datagram_origin_ns = self.datagram_origin_ns.max(now_ns);
        self.park_datagram()
    }

    /// True when plc-udp may stop repeating its final park: a status that arrived at or
    /// after `since_ns` (when the final park was first sent) reports the PLC parking,
    /// parked, off, in e-stop or in fault, or `status_timeout_ns` has passed since then (a
    /// PLC that does not answer parks on its own communication timeout, which is shorter).
    pub fn final_park_done(&self, since_ns: u64, now_ns: u64) -> bool {
        let answered = self.plc.t_last_status_ns.is_some_and(|t| t >= since_ns)
            && matches!(
                self.plc.state,
                Some(
                    PlcState::Parking
                        | PlcState::Parked
                        | PlcState::Off
                        | PlcState::EStop
                        | PlcState::Fault
                )
            );
        answered || now_ns.saturating_sub(since_ns) >= self.settings.status_timeout_ns
    }

    /// True while active/hold setpoints are rewritten to park.
    pub fn park_latched(&self) -> bool {
        self.park_latched
    }

    /// The re-check and its counters.
    pub fn guard(&self) -> &LinkGuard {
        &self.guard
    }

    /// The link state at `now_ns`.
    pub fn link_state(&self, now_ns: u64) -> PlcLinkState {
        match self.plc.t_last_status_ns {
            None => PlcLinkState::NoStatusYet,
            Some(_) if !self.status_fresh(now_ns) => PlcLinkState::Timeout,
            Some(_) => PlcLinkState::Ok,
        }
    }

    /// Fill what the core knows into the `PlcStatus` to publish: link state, the PLC's
    /// last reported state, strokes and fault bits, the status count and the refusals.
    pub fn fill_status(&self, now_ns: u64, status: &mut PlcStatus) {
        status.link_state = self.link_state(now_ns).code();
        status.t_last_status_ns = self.plc.t_last_status_ns.unwrap_or(0);
        status.plc_state = self.plc.state.map_or(status.plc_state, PlcState::code);
        status.last_accepted_sequence = self.plc.last_accepted_sequence;
        status.fault_bits = self.plc.fault_bits;
        status.actual_stroke_m = self.plc.actual_stroke_m;
        status.status_received = self.plc.received;
        status.status_sequence = self.plc.status_sequence;
        status.status_out_of_order = self.plc.out_of_order;
        status.status_restarts = self.plc.restarts;
        status.setpoints_rejected = self.guard.total_rejections();
        status.rejected_by_kind = self.guard.rejections_by_kind();
    }

    /// The newest vehicle tick a datagram answered.
    pub fn last_tick(&self) -> Option<TickOrigin> {
        self.last_tick
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use efds_config::{PlatformParams, WatchdogParams};

    const MS: u64 = 1_000_000;

    fn settings() -> LinkSettings {
        LinkSettings::from_config(&Config::default())
    }

    fn core() -> LinkCore {
        let guard = LinkGuard::new(
            &WatchdogParams::default(),
            &PlatformParams::default(),
            GuardTiming::default(),
        )
        .unwrap();
        LinkCore::new(settings(), guard, 0)
    }

    /// Approved setpoint `k` of a stream at 1 kHz, published at k ms, tick k.
    fn approved(k: u64, mode: SetpointMode) -> ApprovedSetpoint {
        let mut sample = ApprovedSetpoint {
            mode: mode.code(),
            actuator_count: 3,
            ..ApprovedSetpoint::default()
        };
        sample.header.sequence = k as u32;
        sample.header.tick = k;
        sample.header.t_origin_ns = k * MS;
        sample.header.t_publish_ns = k * MS;
        sample.stroke_m[..3].copy_from_slice(&[0.175; 3]);
        sample
    }

    fn status(state: PlcState) -> StatusFrame {
        StatusFrame {
            state,
            last_accepted_sequence: 0,
            fault_bits: 0,
            actual_stroke_m: [0.175, 0.175, 0.175, 0.0, 0.0, 0.0],
            // Each status of a test a new one from the PLC (its sequence advances).
            status_sequence: NEXT_STATUS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    static NEXT_STATUS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(1);

    fn mode_of(out: &LinkOutput) -> Option<SetpointMode> {
        out.datagram.map(|d| d.cleared.mode)
    }

    /// Drive `k` from `from` to `to` ms with one approved setpoint and one step per ms.
    fn drive(core: &mut LinkCore, from: u64, to: u64, mode: SetpointMode) -> Vec<LinkOutput> {
        (from..to)
            .map(|k| core.step(k * MS + MS / 10, Some(&approved(k, mode)), None))
            .collect()
    }

    #[test]
    fn the_final_park_is_repeated_until_the_plc_answers_parking_or_the_status_timeout() {
        let mut c = core();
        drive(&mut c, 1, 50, SetpointMode::Active);
        c.step(50 * MS, None, Some(&status(PlcState::Active)));
        let since = 60 * MS;
        assert!(c.final_park(since).is_some());
        // An old status (before the final park) that says active: not done.
        assert!(!c.final_park_done(since, 70 * MS));
        // Still active after the park: not done either.
        c.step(75 * MS, None, Some(&status(PlcState::Active)));
        assert!(!c.final_park_done(since, 76 * MS));
        // The PLC answers parking: done.
        c.step(80 * MS, None, Some(&status(PlcState::Parking)));
        assert!(c.final_park_done(since, 81 * MS));
        // Nobody answers: done once the status timeout (200 ms) has passed.
        let mut silent = core();
        drive(&mut silent, 1, 50, SetpointMode::Active);
        assert!(silent.final_park(since).is_some());
        assert!(!silent.final_park_done(since, since + 199 * MS));
        assert!(silent.final_park_done(since, since + 200 * MS));
    }

    #[test]
    fn the_defaults_are_the_configured_windows() {
        let s = settings();
        assert_eq!(s.park_after_silence_ns, 50 * MS);
        assert_eq!(s.status_timeout_ns, 200 * MS);
        assert_eq!(s.own_gap_ns, 10 * MS);
        assert!(s.has_modes);
    }

    /// Table: silence after an active stream. Up to 50 ms nothing goes out; then park,
    /// repeated every 10 ms (not every step), with one notice.
    #[test]
    fn silence_parks_after_the_window_and_repeats_every_ten_ms() {
        let mut c = core();
        for out in drive(&mut c, 1, 20, SetpointMode::Active) {
            assert_eq!(mode_of(&out), Some(SetpointMode::Active));
        }
        let last_ns = 19 * MS + MS / 10;
        let mut parks = Vec::new();
        let mut notices = 0;
        // Steps every 0.5 ms (the shell's own 1 ms clock, woken early): no gap > 10 ms.
        for i in 1..=200u64 {
            let now = last_ns + i * MS / 2;
            let out = c.step(now, None, None);
            notices += out.notices.iter().flatten().count();
            if let Some(d) = out.datagram {
                assert_eq!(d.cleared.mode, SetpointMode::Park);
                assert_eq!(
                    &d.cleared.stroke_m[..3],
                    &[0.175; 3],
                    "the last cleared strokes"
                );
                assert!(d.answers.is_none());
                parks.push(now - last_ns);
            }
        }
        assert_eq!(notices, 1, "one notice for the latch");
        assert!(c.park_latched());
        // First park just past 50 ms; then every 10 ms (+ the half-ms step).
        assert_eq!(parks[0], 50 * MS + MS / 2);
        for pair in parks.windows(2) {
            assert_eq!(pair[1] - pair[0], 10 * MS + MS / 2, "{parks:?}");
        }
    }

    /// While latched, active and hold setpoints go out as park; the watchdog's own park
    /// releases the latch; e-stop passes through unchanged.
    #[test]
    fn the_latch_rewrites_active_to_park_until_the_watchdog_parks() {
        let mut c = core();
        drive(&mut c, 1, 10, SetpointMode::Active);
        for i in 1..=60u64 {
            c.step(9 * MS + i * MS, None, None);
        }
        assert!(c.park_latched());
        // The stream resumes (fresh setpoints, next sequence numbers).
        let table = [
            (SetpointMode::Active, SetpointMode::Park, true),
            (SetpointMode::Hold, SetpointMode::Park, true),
            (SetpointMode::EStop, SetpointMode::EStop, true),
            (SetpointMode::Park, SetpointMode::Park, false),
            (SetpointMode::Active, SetpointMode::Active, false),
        ];
        for (i, (sent_by_watchdog, on_wire, latched_after)) in table.into_iter().enumerate() {
            let k = 70 + i as u64;
            let out = c.step(k * MS + MS / 10, Some(&approved(k, sent_by_watchdog)), None);
            assert_eq!(mode_of(&out), Some(on_wire), "row {i}");
            assert_eq!(c.park_latched(), latched_after, "row {i}");
            if sent_by_watchdog == SetpointMode::Park {
                assert_eq!(out.notices[0], Some(Notice::ParkReleased));
            }
        }
    }

    /// A stall of the link itself (longer than the freshness limit) is not the watchdog's
    /// silence: the count restarts, no park goes out for the stall.
    #[test]
    fn an_own_stall_restarts_the_silence_count() {
        let mut c = core();
        drive(&mut c, 1, 10, SetpointMode::Active);
        // 120 ms without running, then one step: no park (the count restarts now).
        let woke = 9 * MS + 120 * MS;
        assert_eq!(c.step(woke, None, None).datagram, None);
        // Silence from here on parks 50 ms later, as usual.
        let mut first_park = None;
        for i in 1..=60u64 {
            if c.step(woke + i * MS, None, None).datagram.is_some() && first_park.is_none() {
                first_park = Some(i);
            }
        }
        assert_eq!(first_park, Some(51));
    }

    /// The wire's origin time never goes back, also when the watchdog's own-clock
    /// setpoints (later origin) are followed by a late real command (earlier origin).
    #[test]
    fn the_origin_time_never_goes_back() {
        let mut c = core();
        let mut a = approved(1, SetpointMode::Active);
        a.header.t_origin_ns = 5 * MS;
        let d1 = c.step(MS, Some(&a), None).datagram.unwrap();
        let mut b = approved(2, SetpointMode::Active);
        b.header.t_origin_ns = 3 * MS;
        let d2 = c.step(2 * MS, Some(&b), None).datagram.unwrap();
        assert_eq!(d1.t_origin_ns, 5 * MS);
        assert_eq!(d2.t_origin_ns, 5 * MS);
        // A park on silence carries the later of the last origin and now.
        let mut park = None;
        for i in 1..=80u64 {
            park = park.or(c.step(2 * MS + i * MS, None, None).datagram);
        }
        let park = park.unwrap();
        assert!(park.t_origin_ns >= 52 * MS, "{}", park.t_origin_ns);
    }

    /// The own-gap rule forgives one stall per silence: plc-udp starved periodically for
    /// 11–49 ms (run 5 ms) with the watchdog silent still parks within the silence
    /// window plus one stall, not never.
    #[test]
    fn periodic_own_stalls_cannot_postpone_the_park() {
        for stall_ms in [11u64, 30, 49] {
            let mut c = core();
            drive(&mut c, 1, 10, SetpointMode::Active);
            let last_ns = 9 * MS + MS / 10;
            let mut now = last_ns;
            let mut parked_at = None;
            while parked_at.is_none() && now < last_ns + 1_000 * MS {
                now += stall_ms * MS; // stopped
                for _ in 0..5 {
                    if mode_of(&c.step(now, None, None)) == Some(SetpointMode::Park) {
                        parked_at.get_or_insert(now - last_ns);
                    }
                    now += MS;
                }
            }
            let parked_at = parked_at.expect("parks");
            assert!(
                parked_at <= 50 * MS + 2 * (stall_ms + 5) * MS,
                "{stall_ms}: parked {} ms after the last setpoint",
                parked_at / MS
            );
        }
    }

    /// Latency samples only for datagrams that answer a new vehicle tick.
    #[test]
    fn only_a_new_tick_is_a_latency_sample() {
        let mut c = core();
        let out = c.step(MS, Some(&approved(1, SetpointMode::Active)), None);
        assert_eq!(out.datagram.unwrap().answers.unwrap().tick, 1);
        // The watchdog stepped on its own clock: same tick, next sequence.
        let mut own = approved(2, SetpointMode::Active);
        own.header.tick = 1;
        let out = c.step(2 * MS, Some(&own), None);
        assert!(out.datagram.unwrap().answers.is_none());
        assert_eq!(c.last_tick().unwrap().tick, 1);
    }

    /// A refused setpoint is counted, answered with its kind, and never sent; refusals do
    /// not count as approved setpoints for the silence window.
    #[test]
    fn a_refused_setpoint_is_not_sent_and_does_not_feed_the_silence_window() {
        let mut c = core();
        drive(&mut c, 1, 5, SetpointMode::Active);
        let mut bad = approved(5, SetpointMode::Active);
        bad.stroke_m[0] = f64::NAN;
        let out = c.step(5 * MS, Some(&bad), None);
        assert_eq!(out.rejection, Some(Rejection::NotFinite));
        assert_eq!(out.datagram, None);
        let mut parked_at = None;
        for k in 6..=70u64 {
            let mut bad = approved(k, SetpointMode::Active);
            bad.stroke_m[0] = f64::NAN;
            let out = c.step(k * MS, Some(&bad), None);
            if mode_of(&out) == Some(SetpointMode::Park) && parked_at.is_none() {
                parked_at = Some(k);
            }
        }
        // Last good one at 4.1 ms: park once more than 50 ms have passed.
        assert_eq!(parked_at, Some(55));
        assert_eq!(c.guard().total_rejections(), 66);
    }

    /// A PLC that parks by itself while active setpoints go out is only reported: the link
    /// forwards the watchdog's modes unchanged (the watchdog alone decides that the PLC
    /// does not follow, faults and sends park) and publishes the PLC's state.
    #[test]
    fn a_plc_that_parks_by_itself_is_reported_and_the_watchdogs_modes_go_out_unchanged() {
        let mut c = core();
        drive(&mut c, 1, 10, SetpointMode::Active);
        for k in 10..200u64 {
            // The watchdog turns to park at 150 ms (its plc-fault after 100 ms).
            let mode = if k < 150 {
                SetpointMode::Active
            } else {
                SetpointMode::Park
            };
            let out = c.step(
                k * MS,
                Some(&approved(k, mode)),
                Some(&status(PlcState::Parking)),
            );
            assert_eq!(mode_of(&out), Some(mode), "{k}");
            assert!(
                out.notices.iter().all(Option::is_none),
                "{k}: {:?}",
                out.notices
            );
            assert!(!c.park_latched(), "{k}");
        }
        let mut s = PlcStatus::default();
        c.fill_status(200 * MS, &mut s);
        assert_eq!(s.plc_state, PlcState::Parking.code());
    }

    /// The link state follows the status age.
    #[test]
    fn the_link_state_follows_the_status_age() {
        let mut c = core();
        assert_eq!(c.link_state(0), PlcLinkState::NoStatusYet);
        c.step(MS, None, Some(&status(PlcState::Parked)));
        assert_eq!(c.link_state(MS + 200 * MS), PlcLinkState::Ok);
        assert_eq!(c.link_state(MS + 201 * MS), PlcLinkState::Timeout);
        let mut s = PlcStatus::default();
        c.fill_status(2 * MS, &mut s);
        assert_eq!(s.status_received, 1);
        assert_eq!(s.plc_state, PlcState::Parked.code());
        assert_eq!(s.link_state, PlcLinkState::Ok.code());
        assert_eq!(s.t_last_status_ns, MS);
        // Active setpoints while the only status is 300 ms old: no latch.
        for k in 300..400u64 {
            let out = c.step(k * MS, Some(&approved(k, SetpointMode::Active)), None);
            assert_eq!(mode_of(&out), Some(SetpointMode::Active), "{k}");
        }
    }

    /// Fault notices: first fault, a change of state into fault or e-stop, a change of
    /// fault bits; not a repeated identical status.
    #[test]
    fn plc_faults_are_noticed_once_per_change() {
        let mut c = core();
        let count = |c: &mut LinkCore, frame: StatusFrame| {
            let frame = StatusFrame {
                status_sequence: status(frame.state).status_sequence,
                ..frame
            };
            c.step(MS, None, Some(&frame))
                .notices
                .iter()
                .flatten()
                .count()
        };
        assert_eq!(count(&mut c, status(PlcState::Parked)), 0);
        assert_eq!(count(&mut c, status(PlcState::Fault)), 1);
        assert_eq!(count(&mut c, status(PlcState::Fault)), 0);
        let mut bits = status(PlcState::Fault);
        bits.fault_bits = 4;
        assert_eq!(count(&mut c, bits), 1);
        assert_eq!(count(&mut c, bits), 0);
        let mut estop = bits;
        estop.state = PlcState::EStop;
        assert_eq!(count(&mut c, estop), 1);
    }

    /// Table: the PLC's status sequence. A status that does not advance (a repeat: frozen;
    /// a step back: replayed, or a second sender) is dropped and counted while the link
    /// is live, and never believed; after the status timeout a restart (a power cycle)
    /// is accepted and counted.
    #[test]
    fn a_status_that_does_not_advance_is_dropped_and_a_restart_after_the_timeout_accepted() {
        let mut c = core();
        let frame = |sequence: u32, state: PlcState| StatusFrame {
            status_sequence: sequence,
            ..status(state)
        };
        // (time ms, status sequence, state, believed state after, out of order, restarts)
        let table = [
            (10, 100, PlcState::Active, PlcState::Active, 0, 0),
            (20, 101, PlcState::Active, PlcState::Active, 0, 0),
            (21, 101, PlcState::Parked, PlcState::Active, 1, 0), // frozen / repeated
            (22, 70, PlcState::Parked, PlcState::Active, 2, 0),  // replayed
            (30, 102, PlcState::Active, PlcState::Active, 2, 0),
            (31, 103, PlcState::Parked, PlcState::Parked, 2, 0), // a spoofer ahead ...
            (40, 103, PlcState::Active, PlcState::Parked, 3, 0), // ... makes the real one a repeat
            (50, 104, PlcState::Active, PlcState::Active, 3, 0),
            (240, 1, PlcState::Off, PlcState::Active, 4, 0), // power cycle, link still live
            (255, 2, PlcState::Off, PlcState::Off, 4, 1),    // after 200 ms: a restart
            (265, 3, PlcState::Off, PlcState::Off, 4, 1),
        ];
        for (row, (t_ms, sequence, state, believed, out_of_order, restarts)) in
            table.into_iter().enumerate()
        {
            c.step(t_ms * MS, None, Some(&frame(sequence, state)));
            let mut s = PlcStatus::default();
            c.fill_status(t_ms * MS, &mut s);
            assert_eq!(s.plc_state, believed.code(), "row {row}");
            assert_eq!(s.status_out_of_order, out_of_order, "row {row}");
            assert_eq!(s.status_restarts, restarts, "row {row}");
        }
    }

    /// Nothing goes out before the first cleared setpoint, nor in the bare format (no
    /// mode to say park in); the final park needs something sent first.
    #[test]
    fn no_park_before_anything_was_sent_or_in_the_bare_format() {
        let mut c = core();
        for i in 1..200u64 {
            assert_eq!(c.step(i * MS, None, None).datagram, None);
        }
        assert_eq!(c.final_park(200 * MS), None);
        let guard = LinkGuard::new(
            &WatchdogParams::default(),
            &PlatformParams::default(),
            GuardTiming::default(),
        )
        .unwrap();
        let mut bare = LinkCore::new(
            LinkSettings {
                has_modes: false,
                ..settings()
            },
            guard,
            0,
        );
        drive(&mut bare, 1, 5, SetpointMode::Active);
        for i in 5..200u64 {
            assert_eq!(bare.step(i * MS, None, None).datagram, None);
        }
        assert_eq!(bare.final_park(200 * MS), None);
        drive(&mut c, 1, 5, SetpointMode::Active);
        assert_eq!(
            c.final_park(6 * MS).map(|d| d.cleared.mode),
            Some(SetpointMode::Park)
        );
    }

    /// Both formats encode what the core decided: v1 with mode, sequence and origin time,
    /// bare with the strokes only.
    #[test]
    fn a_datagram_encodes_in_either_format() {
        let mut c = core();
        let mut sample = approved(1, SetpointMode::Active);
        sample.stroke_m[..3].copy_from_slice(&[0.1, 0.2, 0.3]);
        let datagram = c.step(MS, Some(&sample), None).datagram.unwrap();
        let mut out = [0u8; DATAGRAM_MAX_LEN];
        let len = encode_datagram(&datagram, PlcFormat::V1, 7, &mut out).unwrap();
        assert_eq!(len, SETPOINT_V1_LEN);
        assert_eq!(&out[0..4], b"EFDS");
        assert_eq!(u32::from_le_bytes(out[8..12].try_into().unwrap()), 7);
        assert_eq!(u64::from_le_bytes(out[12..20].try_into().unwrap()), MS);
        assert_eq!(i32::from_le_bytes(out[24..28].try_into().unwrap()), 10_000);
        let len = encode_datagram(&datagram, PlcFormat::Bare, 7, &mut out).unwrap();
        assert_eq!(len, 12);
        assert_eq!(i32::from_le_bytes(out[8..12].try_into().unwrap()), 30_000);
    }
}
