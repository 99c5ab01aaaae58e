//! The operator console's state, without a terminal or a pipeline: what the latest samples
//! say, what a key means, where a gauge stands, when the pipeline counts as gone. The
//! terminal side ([`super`]) feeds samples in and draws what this holds; everything here
//! is unit-tested with hand-computed numbers.
//!
//! Nothing here trusts a sample: an unknown code reads "?", a non-finite value has no
//! gauge position, an out-of-range count or index is clamped or skipped.

use std::collections::VecDeque;

use ratatui::crossterm::event::{KeyCode, KeyModifiers};
use shared_types::{
    LimitKind, OperatorCommandKind, PlcLinkState, PlcState, PlcStatus, StageHeartbeat, StageId,
    StartRefusal, TransitionReason, WatchdogState, WatchdogStatus, MAX_ACTUATORS,
};

/// How long without a watchdog status until the pipeline counts as gone, ns.
pub const PIPELINE_STALE_NS: u64 = 1_000_000_000;
/// How long without a heartbeat until a stage's row counts as stale, ns (stages beat
/// about every 100 ms).
pub const HEARTBEAT_STALE_NS: u64 = 1_000_000_000;
/// Points kept per sparkline.
pub const HISTORY_LEN: usize = 240;
/// How often a sparkline takes a point, ns.
pub const HISTORY_PERIOD_NS: u64 = 100_000_000;

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Send this command (an e-stop on its own service).
    Send(OperatorCommandKind),
    /// Leave the console (`q`, Ctrl-C).
    Quit,
}

/// The key's action: `s` start, `p` park, `r` reset, space and Esc e-stop, `q` and
/// Ctrl-C quit; every other key nothing.
pub fn action_for(code: KeyCode, modifiers: KeyModifiers) -> Option<Action> {
    if modifiers.contains(KeyModifiers::CONTROL) {
        return match code {
            KeyCode::Char('c' | 'C') => Some(Action::Quit),
            _ => None,
        };
    }
    match code {
        KeyCode::Char(' ') | KeyCode::Esc => Some(Action::Send(OperatorCommandKind::EStop)),
        KeyCode::Char('s' | 'S') => Some(Action::Send(OperatorCommandKind::Start)),
        KeyCode::Char('p' | 'P') => Some(Action::Send(OperatorCommandKind::Park)),
        KeyCode::Char('r' | 'R') => Some(Action::Send(OperatorCommandKind::Reset)),
        KeyCode::Char('q' | 'Q') => Some(Action::Quit),
        _ => None,
    }
}

/// The one-line key help.
pub const KEY_HELP: &str = "s start   p park   r reset   SPACE/Esc E-STOP   q quit";

/// Whether something last seen at `last_ns` (or, never seen, watched since `since_ns`)
/// is older than `limit_ns` at `now_ns`. A time in the future counts as fresh.
pub fn is_stale(last_ns: Option<u64>, since_ns: u64, now_ns: u64, limit_ns: u64) -> bool {
    let seen = last_ns.unwrap_or(since_ns);
    now_ns.saturating_sub(seen) > limit_ns
}

/// Where `value` stands in [min, max], 0..=1, clamped; `None` for a non-finite value
/// or an empty range.
pub fn fraction(value: f64, min: f64, max: f64) -> Option<f64> {
    // Written so that NaN fails the test.
    if !(value.is_finite() && max > min) {
        return None;
    }
    Some(((value - min) / (max - min)).clamp(0.0, 1.0))
}

/// How a gauge's value relates to its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zone {
    /// Within the allowed range.
    Ok,
    /// In the margin band (strokes: within `stroke_margin_m` of an end, which the
    /// watchdog counts as a stroke limit hit).
    Margin,
    /// Beyond the range (or not finite).
    Outside,
}

/// A gauge: the value's position and its origin (where the fill starts) as fractions of
/// the bar, the allowed band inside it, and the zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gauge {
    /// The value's position, 0..=1; `None`: not finite.
    pub value: Option<f64>,
    /// Where the fill starts, 0..=1.
    pub origin: f64,
    /// The allowed band, 0..=1 (outside it: the margin).
    pub band: (f64, f64),
    /// The zone of the value.
    pub zone: Zone,
}

/// The rig's limits the gauges are drawn against (from the config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Retracted end, m.
    pub stroke_min_m: f64,
    /// Extended end, m.
    pub stroke_max_m: f64,
    /// The watchdog's stroke margin at each end, m.
    pub stroke_margin_m: f64,
    /// The watchdog's roll and pitch limit, rad.
    pub max_tilt_rad: f64,
    /// Actuators of the rig (1..=MAX_ACTUATORS).
    pub actuators: usize,
}

impl Limits {
    /// The limits of a config.
    pub fn of(config: &efds_config::Config) -> Self {
        Self {
            stroke_min_m: config.platform.stroke_min_m,
            stroke_max_m: config.platform.stroke_max_m,
            stroke_margin_m: config.watchdog.stroke_margin_m,
            max_tilt_rad: config.watchdog.max_tilt_rad(),
            actuators: config.platform.actuator_count().clamp(1, MAX_ACTUATORS),
        }
    }

    /// A stroke's gauge: filled from the retracted end, the band [min + margin,
    /// max − margin].
    pub fn stroke_gauge(&self, stroke_m: f64) -> Gauge {
        let (min, max, margin) = (self.stroke_min_m, self.stroke_max_m, self.stroke_margin_m);
        let band = (
            fraction(min + margin, min, max).unwrap_or(0.0),
            fraction(max - margin, min, max).unwrap_or(1.0),
        );
        let zone = if !(stroke_m.is_finite() && (min..=max).contains(&stroke_m)) {
            Zone::Outside
        } else if stroke_m < min + margin || stroke_m > max - margin {
            Zone::Margin
        } else {
            Zone::Ok
        };
        Gauge {
            value: fraction(stroke_m, min, max),
            origin: 0.0,
            band,
            zone,
        }
    }

    /// A roll or pitch angle's gauge over [−max_tilt, +max_tilt], filled from the middle
    /// (level); all of it is allowed.
    pub fn tilt_gauge(&self, angle_rad: f64) -> Gauge {
        let max = self.max_tilt_rad;
        let zone = if angle_rad.is_finite() && angle_rad.abs() <= max {
            Zone::Ok
        } else {
            Zone::Outside
        };
        Gauge {
            value: fraction(angle_rad, -max, max),
            origin: 0.5,
            band: (0.0, 1.0),
            zone,
        }
    }
}

/// One cell of a drawn gauge bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// Allowed, not filled.
    Empty,
    /// Allowed, filled (between origin and value).
    Fill,
    /// In the margin band, not filled.
    Band,
    /// In the margin band and filled.
    BandFill,
    /// The value's own cell.
    Marker,
}

/// The cells of a bar `width` cells wide: a cell belongs to the band or the fill by its
/// centre; the value's cell is the marker (none for a non-finite value).
pub fn bar_cells(width: usize, gauge: &Gauge) -> Vec<Cell> {
    let marker = gauge
        .value
        .map(|v| ((v * width as f64) as usize).min(width.saturating_sub(1)));
    (0..width)
        .map(|i| {
            if marker == Some(i) {
                return Cell::Marker;
            }
            let centre = (i as f64 + 0.5) / width as f64;
            let in_band = centre < gauge.band.0 || centre > gauge.band.1;
            let filled = gauge.value.is_some_and(|v| {
                let (lo, hi) = if v < gauge.origin {
                    (v, gauge.origin)
                } else {
                    (gauge.origin, v)
                };
                (lo..=hi).contains(&centre)
            });
            match (in_band, filled) {
                (false, false) => Cell::Empty,
                (false, true) => Cell::Fill,
                (true, false) => Cell::Band,
                (true, true) => Cell::BandFill,
            }
        })
        .collect()
}

/// A time of day, hh:mm:ss, of `unix_s` seconds since the epoch (UTC).
pub fn hms_utc(unix_s: u64) -> String {
    let day_s = unix_s % 86_400;
    format!(
        "{:02}:{:02}:{:02}",
        day_s / 3600,
        (day_s / 60) % 60,
        day_s % 60
    )
}

/// Nanoseconds as microseconds with one decimal and the unit.
pub fn us(ns: u64) -> String {
    format!("{} µs", us_value(ns))
}

/// Nanoseconds as microseconds with one decimal.
pub fn us_value(ns: u64) -> String {
    format!("{:.1}", ns as f64 * 1e-3)
}

/// The name of a watchdog state code ("?" for an unknown one).
pub fn watchdog_state_name(code: u32) -> &'static str {
    WatchdogState::from_code(code).map_or("?", WatchdogState::as_str)
}

/// The name of a transition reason code.
pub fn reason_name(code: u32) -> &'static str {
    TransitionReason::from_code(code).map_or("?", TransitionReason::as_str)
}

/// The name of a PLC state code.
pub fn plc_state_name(code: u32) -> &'static str {
    PlcState::from_code(code).map_or("?", PlcState::as_str)
}

/// The name of a PLC link state code.
pub fn link_state_name(code: u32) -> &'static str {
    PlcLinkState::from_code(code).map_or("?", PlcLinkState::as_str)
}

/// The fault limit of a status, `None` for "no limit" (u32::MAX), "?" for an unknown one.
pub fn fault_limit_name(code: u32) -> Option<&'static str> {
    match code {
        u32::MAX => None,
        code => Some(LimitKind::from_code(code).map_or("?", LimitKind::as_str)),
    }
}

/// The start refusal of a status, `None` for "none".
pub fn start_refusal_name(code: u32) -> Option<&'static str> {
    match StartRefusal::from_code(code) {
        Some(StartRefusal::None) => None,
        Some(refusal) => Some(refusal.as_str()),
        None => Some("?"),
    }
}

/// What a command key said last, shown in the banner line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Banner {
    /// The text.
    pub text: String,
    /// An e-stop (drawn loud).
    pub estop: bool,
    /// The command did not go out.
    pub failed: bool,
}

/// The banner after a command key: sent at `hms`, or not sent and why.
pub fn banner_for(kind: OperatorCommandKind, sent: Result<(), &str>, hms: &str) -> Banner {
    let estop = kind == OperatorCommandKind::EStop;
    let name = if estop {
        "E-STOP".to_string()
    } else {
        kind.as_str().to_uppercase()
    };
    match sent {
        Ok(()) => Banner {
            text: format!("{name} SENT {hms} UTC"),
            estop,
            failed: false,
        },
        Err(why) => Banner {
            text: format!("{name} NOT SENT {hms} UTC: {why}"),
            estop,
            failed: true,
        },
    }
}

/// The latest heartbeat of one stage and when it came.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageSeen {
    /// The heartbeat.
    pub beat: StageHeartbeat,
    /// When this console took it, ns.
    pub seen_ns: u64,
}

/// Everything the console shows of one pipeline.
#[derive(Debug, Clone)]
pub struct Model {
    /// The rig's limits.
    pub limits: Limits,
    /// When the current pipeline connection was made (or the console started), ns.
    pub since_ns: u64,
    /// The latest watchdog status and when it came.
    pub watchdog: Option<(WatchdogStatus, u64)>,
    /// The latest PLC status.
    pub plc: Option<PlcStatus>,
    /// The latest heartbeat of each [`StageId`], by code.
    pub stages: [Option<StageSeen>; StageId::ALL.len()],
    /// Heartbeats with a stage code no EFDS version writes.
    pub unknown_stage_beats: u64,
    /// The latest commanded roll and pitch (the IK's pose), rad.
    pub tilt_rad: Option<(f64, f64)>,
    /// The latest approved strokes (the watchdog's output), m.
    pub approved_stroke_m: Option<[f64; MAX_ACTUATORS]>,
    /// End-to-end latency p99 of each report interval, µs, oldest first.
    pub e2e_p99_us: VecDeque<u64>,
    /// The larger of |roll| and |pitch|, 0.01°, oldest first.
    pub tilt_cdeg: VecDeque<u64>,
    /// When the sparklines last took a point, ns.
    pub history_ns: u64,
    /// The last command key's banner.
    pub banner: Option<Banner>,
}

impl Model {
    /// An empty model at `now_ns`.
    pub fn new(limits: Limits, now_ns: u64) -> Self {
        Self {
            limits,
            since_ns: now_ns,
            watchdog: None,
            plc: None,
            stages: [None; StageId::ALL.len()],
            unknown_stage_beats: 0,
            tilt_rad: None,
            approved_stroke_m: None,
            e2e_p99_us: VecDeque::with_capacity(HISTORY_LEN),
            tilt_cdeg: VecDeque::with_capacity(HISTORY_LEN),
            history_ns: now_ns,
            banner: None,
        }
    }

    /// Forget the pipeline's samples (it went away); the banner and history stay.
    pub fn forget_pipeline(&mut self, now_ns: u64) {
        self.since_ns = now_ns;
        self.watchdog = None;
        self.plc = None;
        self.stages = [None; StageId::ALL.len()];
        self.tilt_rad = None;
        self.approved_stroke_m = None;
    }

    /// A watchdog status arrived.
    pub fn on_watchdog(&mut self, status: WatchdogStatus, now_ns: u64) {
        self.watchdog = Some((status, now_ns));
    }

    /// A heartbeat arrived.
    pub fn on_heartbeat(&mut self, beat: StageHeartbeat, now_ns: u64) {
        match self.stages.get_mut(beat.stage as usize) {
            Some(slot) if StageId::from_code(beat.stage).is_some() => {
                *slot = Some(StageSeen {
                    beat,
                    seen_ns: now_ns,
                })
            }
            _ => self.unknown_stage_beats += 1,
        }
    }

    /// Whether the pipeline counts as gone: no watchdog status for
    /// [`PIPELINE_STALE_NS`] (since the connection, if none came yet).
    pub fn pipeline_stale(&self, now_ns: u64) -> bool {
        is_stale(
            self.watchdog.map(|(_, t)| t),
            self.since_ns,
            now_ns,
            PIPELINE_STALE_NS,
        )
    }

    /// Whether a stage's heartbeat is stale (or never came).
    pub fn stage_stale(&self, stage: usize, now_ns: u64) -> bool {
        let seen = self.stages.get(stage).copied().flatten().map(|s| s.seen_ns);
        is_stale(seen, self.since_ns, now_ns, HEARTBEAT_STALE_NS)
    }

    /// Take a sparkline point when [`HISTORY_PERIOD_NS`] has passed.
    pub fn sample_history(&mut self, now_ns: u64) {
        if now_ns.saturating_sub(self.history_ns) < HISTORY_PERIOD_NS {
            return;
        }
        self.history_ns = now_ns;
        let e2e = self.plc.map_or(0, |p| p.e2e_latency_p99_ns / 1000);
        let tilt = self
            .tilt_rad
            .map(|(r, p)| r.abs().max(p.abs()).to_degrees() * 100.0)
            .filter(|t| t.is_finite())
            .map_or(0, |t| t.clamp(0.0, 1e9) as u64);
        for (history, point) in [(&mut self.e2e_p99_us, e2e), (&mut self.tilt_cdeg, tilt)] {
            if history.len() == HISTORY_LEN {
                history.pop_front();
            }
            history.push_back(point);
        }
    }

    /// The limit hits by kind, every kind (name, hits).
    pub fn limit_hits(&self) -> Vec<(&'static str, u64)> {
        LimitKind::ALL
            .iter()
            .map(|k| {
                let hits = self
                    .watchdog
                    .and_then(|(w, _)| w.limit_hits.get(k.code() as usize).copied())
                    .unwrap_or(0);
                (k.as_str(), hits)
            })
            .collect()
    }

    /// plc-udp's refusals by kind, named by `names` (the guard's order); a count in a slot
    /// without a name is summed under "?".
    pub fn plc_rejections(&self, names: &[&'static str]) -> Vec<(&'static str, u64)> {
        let Some(plc) = self.plc else {
            return names.iter().map(|n| (*n, 0)).collect();
        };
        let mut rows: Vec<_> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (*n, plc.rejected_by_kind.get(i).map_or(0, |c| u64::from(*c))))
            .collect();
        let unnamed: u64 = plc
            .rejected_by_kind
            .iter()
            .skip(names.len())
            .map(|c| u64::from(*c))
            .sum();
        if unnamed > 0 {
            rows.push(("?", unnamed));
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        // The default rig: strokes 0 … 0.35 m, margin 5 mm, ±7°, three actuators.
        Limits::of(&efds_config::Config::default())
    }

    #[test]
    fn keys_map_to_commands() {
        let none = KeyModifiers::NONE;
        let send = |k| Some(Action::Send(k));
        assert_eq!(
            action_for(KeyCode::Char('s'), none),
            send(OperatorCommandKind::Start)
        );
        assert_eq!(
            action_for(KeyCode::Char('p'), none),
            send(OperatorCommandKind::Park)
        );
        assert_eq!(
            action_for(KeyCode::Char('r'), none),
            send(OperatorCommandKind::Reset)
        );
        assert_eq!(
            action_for(KeyCode::Char(' '), none),
            send(OperatorCommandKind::EStop)
        );
        assert_eq!(
            action_for(KeyCode::Esc, none),
            send(OperatorCommandKind::EStop)
        );
        // Caps lock or shift does not change a command.
        assert_eq!(
            action_for(KeyCode::Char('P'), KeyModifiers::SHIFT),
            send(OperatorCommandKind::Park)
        );
        assert_eq!(action_for(KeyCode::Char('q'), none), Some(Action::Quit));
        assert_eq!(
            action_for(KeyCode::Char('c'), KeyModifiers::CONTROL),
            Some(Action::Quit)
        );
        // Ctrl with a command letter is not that command; other keys are nothing.
        assert_eq!(action_for(KeyCode::Char('s'), KeyModifiers::CONTROL), None);
        assert_eq!(action_for(KeyCode::Char('x'), none), None);
        assert_eq!(action_for(KeyCode::Enter, none), None);
        assert_eq!(action_for(KeyCode::Char('c'), none), None);
    }

    #[test]
    fn stroke_gauges_stand_where_the_stroke_is_with_the_margin_band() {
        let l = limits();
        assert_eq!(
            (l.stroke_min_m, l.stroke_max_m, l.stroke_margin_m),
            (0.0, 0.35, 0.005)
        );
        // The middle, 0.175 m: half way, in the band 0.005/0.35 … 0.345/0.35.
        let g = l.stroke_gauge(0.175);
        assert!((g.value.unwrap() - 0.5).abs() < 1e-12);
        assert!((g.band.0 - 0.005 / 0.35).abs() < 1e-12);
        assert!((g.band.1 - 0.345 / 0.35).abs() < 1e-12);
        assert_eq!((g.origin, g.zone), (0.0, Zone::Ok));
        // 0.07 m: 0.2 of the way.
        assert!((l.stroke_gauge(0.07).value.unwrap() - 0.2).abs() < 1e-12);
        // 3 mm from the retracted end, 2 mm from the extended one: the margin.
        assert_eq!(l.stroke_gauge(0.003).zone, Zone::Margin);
        assert_eq!(l.stroke_gauge(0.348).zone, Zone::Margin);
        assert_eq!(l.stroke_gauge(0.005).zone, Zone::Ok);
        // Beyond the ends: clamped to the end, outside.
        let beyond = l.stroke_gauge(0.40);
        assert_eq!((beyond.value, beyond.zone), (Some(1.0), Zone::Outside));
        assert_eq!(l.stroke_gauge(-0.01).value, Some(0.0));
        // Not finite: no position.
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let g = l.stroke_gauge(bad);
            assert_eq!((g.value, g.zone), (None, Zone::Outside));
        }
    }

    #[test]
    fn tilt_gauges_are_centred_on_level() {
        let l = limits();
        let seven = 7.0_f64.to_radians();
        assert!((l.max_tilt_rad - seven).abs() < 1e-15);
        let level = l.tilt_gauge(0.0);
        assert_eq!(
            (level.value, level.origin, level.zone),
            (Some(0.5), 0.5, Zone::Ok)
        );
        // +3.5° is three quarters, −7° the left end, +8° beyond the right end.
        assert!((l.tilt_gauge(3.5_f64.to_radians()).value.unwrap() - 0.75).abs() < 1e-12);
        assert!(l.tilt_gauge(-seven).value.unwrap().abs() < 1e-12);
        let over = l.tilt_gauge(8.0_f64.to_radians());
        assert_eq!((over.value, over.zone), (Some(1.0), Zone::Outside));
        assert_eq!(l.tilt_gauge(f64::NAN).value, None);
    }

    #[test]
    fn fractions_reject_empty_ranges() {
        assert_eq!(fraction(1.0, 0.0, 4.0), Some(0.25));
        assert_eq!(fraction(1.0, 2.0, 2.0), None);
        assert_eq!(fraction(1.0, 3.0, 2.0), None);
    }

    #[test]
    fn bar_cells_mark_band_fill_and_value() {
        use Cell::*;
        // 10 cells, band 0.1 … 0.9 (cell 0 and cell 9 are margin), value 0.45 (cell 4).
        let g = Gauge {
            value: Some(0.45),
            origin: 0.0,
            band: (0.1, 0.9),
            zone: Zone::Ok,
        };
        assert_eq!(
            bar_cells(10, &g),
            vec![BandFill, Fill, Fill, Fill, Marker, Empty, Empty, Empty, Empty, Band]
        );
        // Centred: value 0.25 from origin 0.5 on 8 cells fills cells 2 and 3 (centres
        // 0.3125, 0.4375), marker in cell 2.
        let g = Gauge {
            value: Some(0.25),
            origin: 0.5,
            band: (0.0, 1.0),
            zone: Zone::Ok,
        };
        assert_eq!(
            bar_cells(8, &g),
            vec![Empty, Empty, Marker, Fill, Empty, Empty, Empty, Empty]
        );
        // The right end is the last cell, not past it; no value, no marker.
        let end = Gauge {
            value: Some(1.0),
            ..g
        };
        assert_eq!(bar_cells(4, &end)[3], Marker);
        let none = Gauge { value: None, ..g };
        assert!(bar_cells(4, &none).iter().all(|c| *c == Empty));
        assert!(bar_cells(0, &end).is_empty());
    }

    #[test]
    fn the_pipeline_is_stale_after_a_second_without_status() {
        // Watched since t = 10 s, nothing seen: stale after 11 s, not at 11 s.
        let s = 10_000_000_000;
        assert!(!is_stale(None, s, s + 1_000_000_000, PIPELINE_STALE_NS));
        assert!(is_stale(None, s, s + 1_000_000_001, PIPELINE_STALE_NS));
        // Seen at 10.5 s: fresh at 11.4 s, stale at 11.6 s.
        let seen = Some(s + 500_000_000);
        assert!(!is_stale(seen, s, s + 1_400_000_000, PIPELINE_STALE_NS));
        assert!(is_stale(seen, s, s + 1_600_000_000, PIPELINE_STALE_NS));
        // A time from the future is fresh.
        assert!(!is_stale(Some(s + 5_000_000_000), s, s, PIPELINE_STALE_NS));

        let mut model = Model::new(limits(), s);
        assert!(!model.pipeline_stale(s + 900_000_000));
        assert!(model.pipeline_stale(s + 1_100_000_000));
        model.on_watchdog(WatchdogStatus::default(), s + 1_050_000_000);
        assert!(!model.pipeline_stale(s + 1_100_000_000));
        assert!(model.pipeline_stale(s + 2_100_000_000));
        model.forget_pipeline(s + 3_000_000_000);
        assert!(model.watchdog.is_none());
        assert!(!model.pipeline_stale(s + 3_500_000_000));
    }

    #[test]
    fn heartbeats_are_kept_by_stage_and_unknown_stages_counted() {
        let mut model = Model::new(limits(), 0);
        let beat = |stage| StageHeartbeat {
            stage,
            loop_time_p99_ns: 12_345,
            ..StageHeartbeat::default()
        };
        model.on_heartbeat(beat(StageId::Watchdog.code()), 100);
        model.on_heartbeat(beat(100), 100);
        model.on_heartbeat(beat(u32::MAX), 100);
        let seen = model.stages[StageId::Watchdog.code() as usize].unwrap();
        assert_eq!((seen.beat.loop_time_p99_ns, seen.seen_ns), (12_345, 100));
        assert_eq!(model.unknown_stage_beats, 2);
        assert!(!model.stage_stale(StageId::Watchdog.code() as usize, 1_000_000_100));
        assert!(model.stage_stale(StageId::Watchdog.code() as usize, 1_000_000_101));
        assert!(model.stage_stale(StageId::Ik.code() as usize, 1_000_000_101));
        // A slot no stage has: never seen.
        assert!(model.stage_stale(99, 2_000_000_000));
    }

    #[test]
    fn unknown_codes_read_as_question_marks() {
        assert_eq!(watchdog_state_name(2), "active");
        assert_eq!(watchdog_state_name(77), "?");
        assert_eq!(reason_name(u32::MAX), "?");
        assert_eq!(plc_state_name(9), "?");
        assert_eq!(link_state_name(1), "ok");
        assert_eq!(fault_limit_name(u32::MAX), None);
        assert_eq!(fault_limit_name(3), Some("tilt"));
        assert_eq!(fault_limit_name(40), Some("?"));
        assert_eq!(start_refusal_name(0), None);
        assert_eq!(start_refusal_name(2), Some("plc-not-parked"));
        assert_eq!(start_refusal_name(1000), Some("?"));
    }

    #[test]
    fn counts_by_kind() {
        let mut model = Model::new(limits(), 0);
        assert!(model.limit_hits().iter().all(|(_, n)| *n == 0));
        let mut w = WatchdogStatus::default();
        w.limit_hits[LimitKind::Tilt.code() as usize] = 7;
        model.on_watchdog(w, 1);
        assert!(model.limit_hits().contains(&("tilt", 7)));
        assert_eq!(model.limit_hits().len(), LimitKind::ALL.len());
        let mut p = PlcStatus::default();
        p.rejected_by_kind[1] = 4;
        p.rejected_by_kind[14] = 2;
        p.rejected_by_kind[15] = 3;
        model.plc = Some(p);
        assert_eq!(
            model.plc_rejections(&["a", "b"]),
            vec![("a", 0), ("b", 4), ("?", 5)]
        );
    }

    #[test]
    fn history_takes_a_point_every_100_ms_and_keeps_the_last_240() {
        let mut model = Model::new(limits(), 0);
        model.plc = Some(PlcStatus {
            e2e_latency_p99_ns: 508_900,
            ..PlcStatus::default()
        });
        model.tilt_rad = Some((-2.5_f64.to_radians(), 1.0_f64.to_radians()));
        model.sample_history(50_000_000);
        assert!(model.e2e_p99_us.is_empty(), "not 100 ms yet");
        model.sample_history(100_000_000);
        assert_eq!(model.e2e_p99_us.back(), Some(&508));
        assert_eq!(model.tilt_cdeg.back(), Some(&250));
        for k in 2..400 {
            model.sample_history(k * 100_000_000);
        }
        assert_eq!(model.e2e_p99_us.len(), HISTORY_LEN);
        model.tilt_rad = Some((f64::NAN, 0.0));
        model.sample_history(500 * 100_000_000);
        assert_eq!(model.tilt_cdeg.back(), Some(&0));
    }

    #[test]
    fn banners_say_what_was_sent_and_when() {
        assert_eq!(hms_utc(0), "00:00:00");
        assert_eq!(hms_utc(3661), "01:01:01");
        assert_eq!(hms_utc(86_400 + 23 * 3600 + 59 * 60 + 58), "23:59:58");
        let b = banner_for(OperatorCommandKind::EStop, Ok(()), "12:00:01");
        assert_eq!(b.text, "E-STOP SENT 12:00:01 UTC");
        assert!(b.estop && !b.failed);
        let b = banner_for(OperatorCommandKind::Park, Err("no pipeline"), "12:00:02");
        assert_eq!(b.text, "PARK NOT SENT 12:00:02 UTC: no pipeline");
        assert!(!b.estop && b.failed);
        assert_eq!(us(137_149), "137.1 µs");
        assert_eq!(us_value(17_498_149), "17498.1");
    }
}
