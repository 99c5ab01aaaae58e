//! The re-check of every approved setpoint before it is encoded.

use efds_config::{PlatformParams, WatchdogParams};
use shared_types::{ApprovedSetpoint, SetpointMode, MAX_ACTUATORS};

/// How far a publish time may lie ahead of this guard's clock, ns.
const FUTURE_TOLERANCE_NS: u64 = 1_000_000;
/// Tolerance of the speed check for rounding, m (one wire unit is 0.01 mm).
const SPEED_TOLERANCE_M: f64 = 2e-5;
/// Relative tolerance of the speed check: the watchdog times its path by when it woke,
/// this guard by when the watchdog published; the two intervals differ by scheduling
/// jitter.
const SPEED_TOLERANCE_RATIO: f64 = 1.1;

/// Why an approved setpoint was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Rejection {
    /// The actuator count does not match the rig.
    #[error("actuator count does not match the rig")]
    ActuatorCount,
    /// A stroke is NaN or infinite.
    #[error("a stroke is not finite")]
    NotFinite,
    /// A stroke is outside [min + margin, max − margin].
    #[error("a stroke is outside the allowed range")]
    Range,
    /// The step from the last sent setpoint is faster than the speed limit.
    #[error("the step from the last setpoint exceeds the speed limit")]
    Speed,
    /// The watchdog's sequence repeated or went backwards.
    #[error("sequence repeated or went backwards")]
    Sequence,
    /// The setpoint is older than the freshness limit.
    #[error("the setpoint is stale")]
    Stale,
    /// The mode code is unknown.
    #[error("unknown mode")]
    Mode,
    /// The publish time lies in the future (beyond 1 ms): it would make a stale
    /// setpoint look fresh and buy a larger step.
    #[error("the setpoint's publish time is in the future")]
    FutureTime,
}

impl Rejection {
    /// Every kind, for counters.
    pub const ALL: [Rejection; 8] = [
        Rejection::ActuatorCount,
        Rejection::NotFinite,
        Rejection::Range,
        Rejection::Speed,
        Rejection::Sequence,
        Rejection::Stale,
        Rejection::Mode,
        Rejection::FutureTime,
    ];
}

/// A setpoint that passed: what to encode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cleared {
    /// The mode to send.
    pub mode: SetpointMode,
    /// The strokes to send, m.
    pub stroke_m: [f64; MAX_ACTUATORS],
    /// Actuators in use.
    pub actuator_count: usize,
}

/// Re-checks approved setpoints with the same limits the watchdog enforces.
#[derive(Debug, Clone)]
pub struct LinkGuard {
    actuator_count: usize,
    stroke_low_m: f64,
    stroke_high_m: f64,
    speed_m_s: f64,
    tick_period_s: f64,
    stale_ns: u64,
    last_sequence: Option<u32>,
    /// The last cleared strokes, their publish time and when this guard cleared them.
    last_sent: Option<([f64; MAX_ACTUATORS], u64, u64)>,
    rejections: [u64; Rejection::ALL.len()],
}

impl LinkGuard {
    /// A guard for the configured rig and limits.
    pub fn new(watchdog: &WatchdogParams, platform: &PlatformParams, tick_period_s: f64) -> Self {
        Self {
            actuator_count: platform.actuator_count().min(MAX_ACTUATORS),
            stroke_low_m: platform.stroke_min_m + watchdog.stroke_margin_m,
            stroke_high_m: platform.stroke_max_m - watchdog.stroke_margin_m,
            speed_m_s: watchdog.max_stroke_speed_m_s,
            tick_period_s,
            stale_ns: (watchdog.stale_after_ms * 1e6) as u64,
            last_sequence: None,
            last_sent: None,
            rejections: [0; Rejection::ALL.len()],
        }
    }

    /// Refusals so far by kind (in the order of [`Rejection::ALL`]).
    pub fn rejections(&self, kind: Rejection) -> u64 {
        Rejection::ALL
            .iter()
            .position(|k| *k == kind)
            .map_or(0, |i| self.rejections[i])
    }

    /// Refusals so far, all kinds.
    pub fn total_rejections(&self) -> u64 {
        self.rejections.iter().sum()
    }

    /// Actuators of the rig.
    pub fn actuator_count(&self) -> usize {
        self.actuator_count
    }

    /// The last strokes that were cleared for sending, if any.
    pub fn last_sent_stroke_m(&self) -> Option<[f64; MAX_ACTUATORS]> {
        self.last_sent.map(|(strokes, _, _)| strokes)
    }

    /// Check one approved setpoint at time `now_ns`. On success the setpoint becomes the
    /// reference for the next speed check.
    pub fn check(&mut self, now_ns: u64, sample: &ApprovedSetpoint) -> Result<Cleared, Rejection> {
        let result = self.judge(now_ns, sample);
        match result {
            Ok(cleared) => {
                self.last_sent = Some((cleared.stroke_m, sample.header.t_publish_ns, now_ns));
            }
            Err(kind) => {
                if let Some(i) = Rejection::ALL.iter().position(|k| *k == kind) {
                    self.rejections[i] += 1;
                }
            }
        }
        result
    }

    fn judge(&mut self, now_ns: u64, sample: &ApprovedSetpoint) -> Result<Cleared, Rejection> {
        let n = self.actuator_count;
        let sequence = sample.header.sequence;
        if let Some(last) = self.last_sequence {
            // Wrapping comparison: newer means ahead by less than half the range.
            if sequence.wrapping_sub(last) == 0 || sequence.wrapping_sub(last) > u32::MAX / 2 {
                return Err(Rejection::Sequence);
            }
        }
        self.last_sequence = Some(sequence);
        let mode = SetpointMode::from_code(sample.mode).ok_or(Rejection::Mode)?;
        if sample.actuator_count as usize != n {
            return Err(Rejection::ActuatorCount);
        }
        let strokes = &sample.stroke_m[..n];
        let usable = strokes.iter().all(|s| s.is_finite())
            && strokes
                .iter()
                .all(|s| *s >= self.stroke_low_m && *s <= self.stroke_high_m);
        if matches!(mode, SetpointMode::EStop | SetpointMode::Reset) {
            // An e-stop (and the operator's reset of one) always goes out; its strokes
            // are informative only, so never send strokes that failed a check: fall back
            // to the last cleared ones.
            let stroke_m = if usable {
                sample.stroke_m
            } else {
                self.last_sent_stroke_m().unwrap_or([0.0; MAX_ACTUATORS])
            };
            return Ok(Cleared {
                mode,
                stroke_m,
                actuator_count: n,
            });
        }
        if now_ns.saturating_sub(sample.header.t_publish_ns) > self.stale_ns {
            return Err(Rejection::Stale);
        }
        if sample.header.t_publish_ns > now_ns.saturating_add(FUTURE_TOLERANCE_NS) {
            return Err(Rejection::FutureTime);
        }
        if !strokes.iter().all(|s| s.is_finite()) {
            return Err(Rejection::NotFinite);
        }
        if !usable {
            return Err(Rejection::Range);
        }
        if let Some((last, last_ns, cleared_ns)) = self.last_sent {
            // By the publish times, but never more than this guard's clock saw pass.
            let elapsed_ns = sample
                .header
                .t_publish_ns
                .saturating_sub(last_ns)
                .min(now_ns.saturating_sub(cleared_ns));
            let elapsed_s = (elapsed_ns as f64 * 1e-9).max(self.tick_period_s);
            let allowed_m = self.speed_m_s * elapsed_s * SPEED_TOLERANCE_RATIO + SPEED_TOLERANCE_M;
            if strokes
                .iter()
                .zip(&last[..n])
                .any(|(s, l)| (s - l).abs() > allowed_m)
            {
                return Err(Rejection::Speed);
            }
        }
        let mut stroke_m = [0.0; MAX_ACTUATORS];
        stroke_m[..n].copy_from_slice(strokes);
        Ok(Cleared {
            mode,
            stroke_m,
            actuator_count: n,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn guard() -> LinkGuard {
        LinkGuard::new(&WatchdogParams::default(), &PlatformParams::default(), 1e-3)
    }

    fn setpoint(
        sequence: u32,
        t_ns: u64,
        strokes: [f64; 3],
        mode: SetpointMode,
    ) -> ApprovedSetpoint {
        let mut sample = ApprovedSetpoint {
            mode: mode.code(),
            actuator_count: 3,
            ..ApprovedSetpoint::default()
        };
        sample.header.sequence = sequence;
        sample.header.t_publish_ns = t_ns;
        sample.stroke_m[..3].copy_from_slice(&strokes);
        sample
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn a_good_stream_passes() {
        let mut g = guard();
        for k in 1..100u32 {
            let s = 0.175 + f64::from(k) * 0.0005; // 0.5 m/s
            let sample = setpoint(
                k,
                u64::from(k) * MS,
                [s, 0.175, 0.175],
                SetpointMode::Active,
            );
            assert!(g.check(u64::from(k) * MS + 100_000, &sample).is_ok(), "{k}");
        }
        assert_eq!(g.total_rejections(), 0);
    }

    #[test]
    fn each_bad_setpoint_is_refused_by_kind() {
        let mut g = guard();
        let ok = setpoint(1, MS, [0.175; 3], SetpointMode::Active);
        assert!(g.check(MS, &ok).is_ok());
        // Range: 0.346 m is beyond max − margin = 0.345 m.
        let s = setpoint(2, 2 * MS, [0.175, 0.175, 0.346], SetpointMode::Active);
        assert_eq!(g.check(2 * MS, &s), Err(Rejection::Range));
        // Speed: 2 mm in 1 ms is 2 m/s.
        let s = setpoint(3, 3 * MS, [0.175, 0.177 + 0.0, 0.175], SetpointMode::Active);
        let elapsed_ok = g.check(3 * MS, &s);
        // 2 ms since the last cleared setpoint allow 2 mm + tolerance: passes.
        assert!(elapsed_ok.is_ok());
        let s = setpoint(4, 4 * MS, [0.175, 0.180, 0.175], SetpointMode::Active);
        assert_eq!(g.check(4 * MS, &s), Err(Rejection::Speed));
        // NaN.
        let s = setpoint(5, 5 * MS, [f64::NAN, 0.177, 0.175], SetpointMode::Active);
        assert_eq!(g.check(5 * MS, &s), Err(Rejection::NotFinite));
        // Sequence repeated.
        let s = setpoint(5, 6 * MS, [0.175, 0.177, 0.175], SetpointMode::Active);
        assert_eq!(g.check(6 * MS, &s), Err(Rejection::Sequence));
        // Stale: published 20 ms ago, limit 10 ms.
        let s = setpoint(6, 7 * MS, [0.175, 0.177, 0.175], SetpointMode::Active);
        assert_eq!(g.check(27 * MS, &s), Err(Rejection::Stale));
        // Unknown mode.
        let mut s = setpoint(7, 8 * MS, [0.175, 0.177, 0.175], SetpointMode::Active);
        s.mode = 9;
        assert_eq!(g.check(8 * MS, &s), Err(Rejection::Mode));
        // Actuator count.
        let mut s = setpoint(8, 9 * MS, [0.175, 0.177, 0.175], SetpointMode::Active);
        s.actuator_count = 6;
        assert_eq!(g.check(9 * MS, &s), Err(Rejection::ActuatorCount));
        assert_eq!(g.total_rejections(), 7);
        assert_eq!(g.rejections(Rejection::Speed), 1);
    }

    #[test]
    fn an_e_stop_always_goes_out_but_never_with_bad_strokes() {
        let mut g = guard();
        let ok = setpoint(1, MS, [0.2, 0.175, 0.175], SetpointMode::Active);
        g.check(MS, &ok).unwrap();
        let s = setpoint(2, 2 * MS, [f64::NAN, 9.0, 0.175], SetpointMode::EStop);
        let cleared = g.check(2 * MS, &s).unwrap();
        assert_eq!(cleared.mode, SetpointMode::EStop);
        assert_eq!(&cleared.stroke_m[..3], &[0.2, 0.175, 0.175]);
    }

    /// A publish time 100 ms ahead is refused (it would look fresh for 100 ms and allow
    /// 100 mm of step); a step is judged on the time this guard saw pass, so a publish
    /// time within the tolerance buys nothing either.
    #[test]
    fn a_future_publish_time_is_refused_and_buys_no_step() {
        let mut g = guard();
        let ok = setpoint(1, MS, [0.175; 3], SetpointMode::Active);
        g.check(MS, &ok).unwrap();
        let future = setpoint(2, 102 * MS, [0.275; 3], SetpointMode::Active);
        assert_eq!(g.check(2 * MS, &future), Err(Rejection::FutureTime));
        assert_eq!(g.rejections(Rejection::FutureTime), 1);
        // 1.8 mm "published" 1.9 ms after the last (0.9 ms ahead of this clock), checked
        // 1 ms after it: too fast for the 1 ms that passed.
        let early = setpoint(
            3,
            MS + MS + 9 * MS / 10,
            [0.1768, 0.175, 0.175],
            SetpointMode::Active,
        );
        assert_eq!(g.check(2 * MS, &early), Err(Rejection::Speed));
    }

    #[test]
    fn sequence_wraps() {
        let mut g = guard();
        let a = setpoint(u32::MAX, MS, [0.175; 3], SetpointMode::Active);
        let b = setpoint(0, 2 * MS, [0.175; 3], SetpointMode::Active);
        assert!(g.check(MS, &a).is_ok());
        assert!(g.check(2 * MS, &b).is_ok());
    }
}
