//! The re-check of every approved setpoint before it is encoded.
//!
//! The same limits the watchdog enforces, on what actually goes out:
//! - count, finiteness, stroke range with margin, sequence, freshness, mode;
//! - on the **stream's origin stamps** (what goes on the wire and what the PLC, or
//!   plc-sim, judges by): speed step by step; acceleration and tilt rate as second and
//!   first differences over windows of `plc.acceleration_window_datagrams` intervals,
//!   judged over a run of active setpoints (a mode change begins a new run);
//! - tilt of every setpoint by forward kinematics of the configured mechanism (the
//!   watchdog's own [`efds_watchdog::attitude::Attitude`], warm-started, fixed-size);
//! - on **this guard's own clock** (the times it clears setpoints for sending): every
//!   step must be within reach of each of the last [`REACH_HISTORY`] cleared setpoints at
//!   the speed and tilt-rate limits over the time that really passed, plus
//!   `plc.send_jitter_ms`. A burst of setpoints sent together after a stall of plc-udp
//!   cannot pass (the step from a few sends back is too long for the time that passed),
//!   and after a stall only a setpoint within reach of the last one sent at the elapsed
//!   own time goes out; anything else is refused and counted, and the next one is judged
//!   against the same last sent setpoint with more time passed.

use efds_config::{PlatformParams, WatchdogParams};
use efds_watchdog::attitude::Attitude;
use shared_types::{ApprovedSetpoint, SetpointMode, MAX_ACTUATORS, PLC_REJECTION_SLOTS};

/// How far a publish time may lie ahead of this guard's clock, ns.
const FUTURE_TOLERANCE_NS: u64 = 1_000_000;
/// Tolerance of the speed checks for rounding, m (one wire unit is 0.01 mm).
const SPEED_TOLERANCE_M: f64 = 2e-5;
/// Relative tolerance of the kinematic checks: the watchdog's path holds the limits
/// themselves; this covers its own rounding and the tolerance plc-sim allows (1 %).
const LIMIT_TOLERANCE_RATIO: f64 = 1.1;
/// Tolerance of the tilt checks for the FK's convergence and rounding, rad.
const TILT_TOLERANCE_RAD: f64 = 1e-4;
/// Cleared setpoints kept: the reach check on the own clock looks at all of them; the
/// acceleration and tilt-rate windows need 2 × window + 1 of them.
pub const REACH_HISTORY: usize = 16;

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
    /// The step from the last sent setpoint is faster than the speed limit over the
    /// origin stamps.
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
    /// The second difference over the origin stamps exceeds the acceleration limit.
    #[error("the stroke acceleration exceeds its limit")]
    Acceleration,
    /// Roll or pitch of the strokes beyond the tilt limit (and not coming back), or the
    /// strokes have no pose.
    #[error("the strokes tilt the platform beyond the limit")]
    Tilt,
    /// Roll or pitch rate over the origin stamps beyond its limit.
    #[error("the tilt rate exceeds its limit")]
    TiltRate,
    /// Not within reach, at the speed limit, of a recently sent setpoint over the time
    /// that really passed since it was sent (a burst, or a jump after a stall).
    #[error("the step exceeds the speed limit over the time since it was sent")]
    SendSpeed,
    /// As [`Rejection::SendSpeed`], for roll and pitch at the tilt-rate limits.
    #[error("the tilt step exceeds the tilt-rate limit over the time since it was sent")]
    SendTiltRate,
}

impl Rejection {
    /// Every kind, for counters (`PlcStatus.rejected_by_kind` in this order).
    pub const ALL: [Rejection; 13] = [
        Rejection::ActuatorCount,
        Rejection::NotFinite,
        Rejection::Range,
        Rejection::Speed,
        Rejection::Sequence,
        Rejection::Stale,
        Rejection::Mode,
        Rejection::FutureTime,
        Rejection::Acceleration,
        Rejection::Tilt,
        Rejection::TiltRate,
        Rejection::SendSpeed,
        Rejection::SendTiltRate,
    ];

    /// The kind's name (kebab-case), for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::ActuatorCount => "actuator-count",
            Rejection::NotFinite => "not-finite",
            Rejection::Range => "range",
            Rejection::Speed => "speed",
            Rejection::Sequence => "sequence",
            Rejection::Stale => "stale",
            Rejection::Mode => "mode",
            Rejection::FutureTime => "future-time",
            Rejection::Acceleration => "acceleration",
            Rejection::Tilt => "tilt",
            Rejection::TiltRate => "tilt-rate",
            Rejection::SendSpeed => "send-speed",
            Rejection::SendTiltRate => "send-tilt-rate",
        }
    }
}

const _: () = assert!(Rejection::ALL.len() <= PLC_REJECTION_SLOTS);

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

/// What the guard needs besides the watchdog's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardTiming {
    /// The nominal tick period, s (the interval of two setpoints with equal stamps).
    pub tick_period_s: f64,
    /// Scheduling allowance of the own-clock checks, s (`plc.send_jitter_ms`).
    pub send_jitter_s: f64,
    /// Intervals per half-window of the acceleration and tilt-rate checks.
    pub window: usize,
}

impl GuardTiming {
    /// From the configuration.
    pub fn from_config(config: &efds_config::Config) -> Self {
        Self {
            tick_period_s: config.tick_period_s(),
            send_jitter_s: config.plc.send_jitter_ms * 1e-3,
            window: config.plc.acceleration_window_datagrams as usize,
        }
    }
}

impl Default for GuardTiming {
    fn default() -> Self {
        Self {
            tick_period_s: 1e-3,
            send_jitter_s: 1e-3,
            window: 5,
        }
    }
}

/// One cleared setpoint.
#[derive(Debug, Clone, Copy, Default)]
struct Sent {
    /// This guard's clock when it was cleared, ns.
    cleared_ns: u64,
    /// Its origin stamp as it goes on the wire (never earlier than the last), ns.
    origin_ns: u64,
    stroke_m: [f64; MAX_ACTUATORS],
    roll_rad: f64,
    pitch_rad: f64,
    /// Part of the current run of active setpoints.
    active: bool,
}

/// Re-checks approved setpoints with the same limits the watchdog enforces.
#[derive(Debug, Clone)]
pub struct LinkGuard {
    actuator_count: usize,
    stroke_low_m: f64,
    stroke_high_m: f64,
    speed_m_s: f64,
    acceleration_m_s2: f64,
    tilt_rad: f64,
    roll_rate_rad_s: f64,
    pitch_rate_rad_s: f64,
    timing: GuardTiming,
    stale_ns: u64,
    last_sequence: Option<u32>,
    attitude: Attitude,
    /// The last cleared setpoints, newest at `history[(next + N - 1) % N]`.
    history: [Sent; REACH_HISTORY],
    next: usize,
    len: usize,
    /// The strokes of the last cleared setpoint (also e-stop and reset), if any.
    last_stroke_m: Option<[f64; MAX_ACTUATORS]>,
    rejections: [u64; Rejection::ALL.len()],
}

impl LinkGuard {
    /// A guard for the configured rig and limits; fails when the rig's geometry has no
    /// forward kinematics (the config check refuses such a rig before anything starts).
    pub fn new(
        watchdog: &WatchdogParams,
        platform: &PlatformParams,
        timing: GuardTiming,
    ) -> Result<Self, efds_ik::IkError> {
        let window = timing.window.clamp(1, (REACH_HISTORY - 1) / 2);
        Ok(Self {
            actuator_count: platform.actuator_count().min(MAX_ACTUATORS),
            stroke_low_m: platform.stroke_min_m + watchdog.stroke_margin_m,
            stroke_high_m: platform.stroke_max_m - watchdog.stroke_margin_m,
            speed_m_s: watchdog.max_stroke_speed_m_s,
            acceleration_m_s2: watchdog.max_stroke_acceleration_m_s2,
            tilt_rad: watchdog.max_tilt_rad(),
            roll_rate_rad_s: watchdog.max_roll_rate_deg_s.to_radians(),
            pitch_rate_rad_s: watchdog.max_pitch_rate_deg_s.to_radians(),
            timing: GuardTiming { window, ..timing },
            stale_ns: (watchdog.stale_after_ms * 1e6) as u64,
            last_sequence: None,
            attitude: Attitude::new(platform)?,
            history: [Sent::default(); REACH_HISTORY],
            next: 0,
            len: 0,
            last_stroke_m: None,
            rejections: [0; Rejection::ALL.len()],
        })
    }

    /// Refusals so far by kind.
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

    /// Refusals by kind in the order of [`Rejection::ALL`], for `PlcStatus`.
    pub fn rejections_by_kind(&self) -> [u32; PLC_REJECTION_SLOTS] {
        let mut out = [0; PLC_REJECTION_SLOTS];
        for (slot, count) in out.iter_mut().zip(self.rejections) {
            *slot = u32::try_from(count).unwrap_or(u32::MAX);
        }
        out
    }

    /// Actuators of the rig.
    pub fn actuator_count(&self) -> usize {
        self.actuator_count
    }

    /// The last strokes that were cleared for sending, if any.
    pub fn last_sent_stroke_m(&self) -> Option<[f64; MAX_ACTUATORS]> {
        self.last_stroke_m
    }

    /// The `back`-th newest cleared setpoint (0: the newest).
    fn back(&self, back: usize) -> Option<&Sent> {
        (back < self.len)
            .then(|| &self.history[(self.next + REACH_HISTORY - 1 - back) % REACH_HISTORY])
    }

    fn push(&mut self, sent: Sent) {
        self.history[self.next] = sent;
        self.next = (self.next + 1) % REACH_HISTORY;
        self.len = (self.len + 1).min(REACH_HISTORY);
        self.last_stroke_m = Some(sent.stroke_m);
    }

    /// Check one approved setpoint at time `now_ns` (this guard's clock: when it is
    /// cleared for sending). On success it becomes part of the history the next checks
    /// are judged against.
    pub fn check(&mut self, now_ns: u64, sample: &ApprovedSetpoint) -> Result<Cleared, Rejection> {
        let result = self.judge(now_ns, sample);
        if let Err(kind) = result {
            if let Some(i) = Rejection::ALL.iter().position(|k| *k == kind) {
                self.rejections[i] += 1;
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
        let origin_ns = self.back(0).map_or(sample.header.t_origin_ns, |last| {
            last.origin_ns.max(sample.header.t_origin_ns)
        });
        if matches!(mode, SetpointMode::EStop | SetpointMode::Reset) {
            // An e-stop (and the operator's reset of one) always goes out; its strokes
            // are informative only, so never send strokes that failed a check: fall back
            // to the last cleared ones. The PLC stops: the kinematic history starts again.
            let stroke_m = if usable {
                sample.stroke_m
            } else {
                self.last_stroke_m.unwrap_or([0.0; MAX_ACTUATORS])
            };
            if usable {
                if let Some(state) = self.attitude.solve(&stroke_m[..n]) {
                    self.len = 0;
                    self.push(Sent {
                        cleared_ns: now_ns,
                        origin_ns,
                        stroke_m,
                        roll_rad: state.pose.roll_rad,
                        pitch_rad: state.pose.pitch_rad,
                        active: false,
                    });
                }
            }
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
        let mut stroke_m = [0.0; MAX_ACTUATORS];
        stroke_m[..n].copy_from_slice(strokes);
        let state = self.attitude.solve(&stroke_m[..n]).ok_or(Rejection::Tilt)?;
        let active = mode == SetpointMode::Active;
        let candidate = Sent {
            cleared_ns: now_ns,
            origin_ns,
            stroke_m,
            roll_rad: state.pose.roll_rad,
            pitch_rad: state.pose.pitch_rad,
            active,
        };
        self.check_stamps(&candidate)?;
        self.check_own_clock(&candidate)?;
        self.push(candidate);
        Ok(Cleared {
            mode,
            stroke_m,
            actuator_count: n,
        })
    }

    /// The interval between two stamps, s (the nominal period where they are equal).
    fn interval_s(&self, later: &Sent, earlier: &Sent, intervals: usize) -> f64 {
        if later.origin_ns > earlier.origin_ns {
            (later.origin_ns - earlier.origin_ns) as f64 * 1e-9
        } else {
            self.timing.tick_period_s * intervals as f64
        }
    }

    /// Speed, tilt, and over a run of active setpoints acceleration and tilt rate, on the
    /// origin stamps.
    fn check_stamps(&self, new: &Sent) -> Result<(), Rejection> {
        let n = self.actuator_count;
        let tilt = new.roll_rad.abs().max(new.pitch_rad.abs());
        let last = self.back(0);
        if tilt > self.tilt_rad + TILT_TOLERANCE_RAD {
            // Beyond the limit only while coming back.
            let coming_back = last.is_some_and(|l| tilt < l.roll_rad.abs().max(l.pitch_rad.abs()));
            if !coming_back {
                return Err(Rejection::Tilt);
            }
        }
        let Some(last) = last else {
            return Ok(());
        };
        let dt_s = self.interval_s(new, last, 1);
        let allowed_m = self.speed_m_s * dt_s * LIMIT_TOLERANCE_RATIO + SPEED_TOLERANCE_M;
        if (0..n).any(|i| (new.stroke_m[i] - last.stroke_m[i]).abs() > allowed_m) {
            return Err(Rejection::Speed);
        }
        if !new.active {
            return Ok(());
        }
        let w = self.timing.window;
        // The run of active setpoints must reach back 2w intervals (w - 1 and 2w - 1
        // back in the history, the new one being the newest).
        let (Some(middle), Some(oldest)) = (self.back(w - 1), self.back(2 * w - 1)) else {
            return Ok(());
        };
        if !(0..2 * w).all(|k| self.back(k).is_some_and(|s| s.active)) {
            return Ok(());
        }
        let late_s = self.interval_s(new, middle, w);
        let early_s = self.interval_s(middle, oldest, w);
        let centre_s = 0.5 * (late_s + early_s);
        let allowed_m_s2 = self.acceleration_m_s2 * LIMIT_TOLERANCE_RATIO
            + SPEED_TOLERANCE_M * (1.0 / late_s + 1.0 / early_s) / centre_s;
        let too_fast = (0..n).any(|i| {
            let late = (new.stroke_m[i] - middle.stroke_m[i]) / late_s;
            let early = (middle.stroke_m[i] - oldest.stroke_m[i]) / early_s;
            ((late - early) / centre_s).abs() > allowed_m_s2
        });
        if too_fast {
            return Err(Rejection::Acceleration);
        }
        let slack = TILT_TOLERANCE_RAD / late_s;
        let roll_rate = (new.roll_rad - middle.roll_rad) / late_s;
        let pitch_rate = (new.pitch_rad - middle.pitch_rad) / late_s;
        if roll_rate.abs() > self.roll_rate_rad_s * LIMIT_TOLERANCE_RATIO + slack
            || pitch_rate.abs() > self.pitch_rate_rad_s * LIMIT_TOLERANCE_RATIO + slack
        {
            return Err(Rejection::TiltRate);
        }
        Ok(())
    }

    /// Within reach of each recently cleared setpoint over the time that really passed
    /// on this guard's clock (plus the jitter allowance), at the speed and tilt-rate
    /// limits.
    fn check_own_clock(&self, new: &Sent) -> Result<(), Rejection> {
        let n = self.actuator_count;
        for k in 0..self.len {
            let Some(old) = self.back(k) else { break };
            let elapsed_s = new.cleared_ns.saturating_sub(old.cleared_ns) as f64 * 1e-9
                + self.timing.send_jitter_s;
            let allowed_m = self.speed_m_s * elapsed_s * LIMIT_TOLERANCE_RATIO + SPEED_TOLERANCE_M;
            if (0..n).any(|i| (new.stroke_m[i] - old.stroke_m[i]).abs() > allowed_m) {
                return Err(Rejection::SendSpeed);
            }
            let roll_allowed =
                self.roll_rate_rad_s * elapsed_s * LIMIT_TOLERANCE_RATIO + TILT_TOLERANCE_RAD;
            let pitch_allowed =
                self.pitch_rate_rad_s * elapsed_s * LIMIT_TOLERANCE_RATIO + TILT_TOLERANCE_RAD;
            if (new.roll_rad - old.roll_rad).abs() > roll_allowed
                || (new.pitch_rad - old.pitch_rad).abs() > pitch_allowed
            {
                return Err(Rejection::SendTiltRate);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn guard() -> LinkGuard {
        LinkGuard::new(
            &WatchdogParams::default(),
            &PlatformParams::default(),
            GuardTiming::default(),
        )
        .unwrap()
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
        sample.header.t_origin_ns = t_ns;
        sample.stroke_m[..3].copy_from_slice(&strokes);
        sample
    }

    const MS: u64 = 1_000_000;
    const MID: f64 = 0.175;

    /// Feed `strokes(k)` for k in `ks`, stamped and cleared at k ms; returns the first
    /// refusal (k, kind).
    fn feed(
        g: &mut LinkGuard,
        ks: std::ops::Range<u32>,
        strokes: impl Fn(u32) -> [f64; 3],
    ) -> Option<(u32, Rejection)> {
        for k in ks {
            let t = u64::from(k) * MS;
            if let Err(kind) = g.check(t, &setpoint(k, t, strokes(k), SetpointMode::Active)) {
                return Some((k, kind));
            }
        }
        None
    }

    /// Smooth streams within every limit pass: heave at 0.5 m/s, and roll at 20 °/s
    /// (actuators 2 and 3 apart at 0.1 m/s each), each after a 1 s ramp-free start from rest
    /// within the acceleration limit (19.6 m/s² is 0.5 m/s in 26 ms: here 50 ms).
    #[test]
    fn smooth_streams_within_the_limits_pass() {
        let ramp = |k: u32, v: f64| {
            // Accelerate at 10 m/s² to v, then cruise: position at k ms.
            let t = f64::from(k) * 1e-3;
            let t_ramp = v / 10.0;
            if t < t_ramp {
                0.5 * 10.0 * t * t
            } else {
                0.5 * 10.0 * t_ramp * t_ramp + v * (t - t_ramp)
            }
        };
        let mut g = guard();
        assert_eq!(feed(&mut g, 1..150, |k| [MID + ramp(k, 0.5); 3]), None);
        let mut g = guard();
        assert_eq!(
            feed(&mut g, 1..150, |k| {
                let d = ramp(k, 0.1);
                [MID, MID + d, MID - d]
            }),
            None
        );
        assert_eq!(g.total_rejections(), 0);
    }

    /// Table: each bad setpoint after a good one at the middle, refused by its kind and
    /// never becoming the reference (the next good one passes again).
    #[test]
    fn each_bad_setpoint_is_refused_by_kind() {
        let mut g = guard();
        assert!(g
            .check(
                100 * MS,
                &setpoint(1, 100 * MS, [MID; 3], SetpointMode::Active)
            )
            .is_ok());
        let mut unknown_mode = setpoint(0, 0, [MID; 3], SetpointMode::Active);
        unknown_mode.mode = 9;
        let mut six = setpoint(0, 0, [MID; 3], SetpointMode::Active);
        six.actuator_count = 6;
        // (strokes or a prepared sample, publish time offset from now (ms, negative:
        // older), expected)
        let table: [(ApprovedSetpoint, i64, Rejection); 9] = [
            // 0.346 m is beyond max − margin = 0.345 m.
            (
                setpoint(0, 0, [MID, MID, 0.346], SetpointMode::Active),
                0,
                Rejection::Range,
            ),
            // 3 mm in 2 ms of stamps (heave: no tilt) is 1.5 m/s.
            (
                setpoint(0, 0, [MID + 0.003; 3], SetpointMode::Active),
                0,
                Rejection::Speed,
            ),
            (
                setpoint(0, 0, [f64::NAN, MID, MID], SetpointMode::Active),
                0,
                Rejection::NotFinite,
            ),
            // Published 20 ms ago, limit 10 ms.
            (
                setpoint(0, 0, [MID; 3], SetpointMode::Active),
                -20,
                Rejection::Stale,
            ),
            (
                setpoint(0, 0, [MID; 3], SetpointMode::Active),
                100,
                Rejection::FutureTime,
            ),
            (unknown_mode, 0, Rejection::Mode),
            (six, 0, Rejection::ActuatorCount),
            // Strokes far apart tilt beyond 7° (each in range).
            (
                setpoint(0, 0, [0.02, 0.33, 0.33], SetpointMode::Active),
                0,
                Rejection::Tilt,
            ),
            // The same sequence again.
            (
                setpoint(0, 0, [MID; 3], SetpointMode::Active),
                0,
                Rejection::Sequence,
            ),
        ];
        let mut sequence = 1;
        let mut now = 100 * MS;
        for (row, (mut sample, publish_offset_ms, expected)) in table.into_iter().enumerate() {
            now += MS;
            if expected != Rejection::Sequence {
                sequence += 1;
            }
            sample.header.sequence = sequence;
            sample.header.t_origin_ns = now;
            sample.header.t_publish_ns = (now as i64 + publish_offset_ms * MS as i64) as u64;
            if expected == Rejection::Tilt {
                // Far apart: judged in a later stamp so that speed is not the first.
                sample.header.t_origin_ns = now + 1_000 * MS;
            }
            assert_eq!(g.check(now, &sample), Err(expected), "row {row}");
        }
        assert_eq!(g.total_rejections(), 9);
        for kind in [Rejection::Range, Rejection::Tilt, Rejection::Sequence] {
            assert_eq!(g.rejections(kind), 1, "{kind:?}");
        }
        let by_kind = g.rejections_by_kind();
        assert_eq!(by_kind.iter().map(|c| u64::from(*c)).sum::<u64>(), 9);
        // The reference is still the good one at the middle.
        now += MS;
        assert!(g
            .check(
                now,
                &setpoint(sequence + 1, now, [MID; 3], SetpointMode::Active)
            )
            .is_ok());
    }

    /// Acceleration on the origin stamps: at rest, then 0.5 m/s at once (each step within
    /// the speed limit) is refused as acceleration within the window; a ramp at 15 m/s²
    /// is not.
    #[test]
    fn a_velocity_step_is_refused_as_acceleration() {
        let mut g = guard();
        let refused = feed(&mut g, 1..60, |k| {
            [MID + 0.0005 * f64::from(k.saturating_sub(20)); 3]
        });
        let (k, kind) = refused.unwrap();
        assert_eq!(kind, Rejection::Acceleration);
        assert!((21..=26).contains(&k), "{k}");
        let mut g = guard();
        let ramp = |k: u32| {
            let t = f64::from(k.saturating_sub(20)) * 1e-3;
            [MID + 0.5 * 15.0 * t * t; 3]
        };
        assert_eq!(feed(&mut g, 1..60, ramp), None);
    }

    /// Tilt by the strokes' own forward kinematics: actuators 1 and 2 moving apart slowly
    /// (no rate problem) are refused once the platform would tilt beyond 7°.
    #[test]
    fn strokes_tilting_beyond_the_limit_are_refused() {
        let mut g = guard();
        // 0.02 m/s: 20 µm per ms.
        let at = |k: u32| {
            let d = 2e-5 * f64::from(k);
            [MID + d, MID - d, MID]
        };
        let (k, kind) = feed(&mut g, 1..10_000, at).unwrap();
        assert_eq!(kind, Rejection::Tilt);
        // The reference: forward kinematics walked along the same path (warm-started, as
        // the guard's; a cold start this far out can land on another branch).
        let mut fk = Attitude::new(&PlatformParams::default()).unwrap();
        for j in (0..k).step_by(10) {
            fk.solve(&at(j)).unwrap();
        }
        let last_ok = fk.solve(&at(k - 1)).unwrap();
        let refused = fk.solve(&at(k)).unwrap();
        let limit = WatchdogParams::default().max_tilt_rad();
        assert!(last_ok.tilt_rad() <= limit + TILT_TOLERANCE_RAD);
        assert!(refused.tilt_rad() > limit + TILT_TOLERANCE_RAD);
    }

    /// Tilt rate on the stamps: actuators 2 and 3 apart at 0.4 m/s each (within the speed
    /// limit; the safety review's case at 0.9 m/s tilted at ~90 °/s) is refused as tilt
    /// rate, before any tilt.
    #[test]
    fn strokes_moving_apart_fast_are_refused_as_tilt_rate() {
        let mut g = guard();
        // Accelerate at 15 m/s² to 0.4 m/s (27 ms), apart.
        let d = |k: u32| {
            let t = f64::from(k) * 1e-3;
            let t_ramp = 0.4 / 15.0;
            if t < t_ramp {
                0.5 * 15.0 * t * t
            } else {
                0.5 * 15.0 * t_ramp * t_ramp + 0.4 * (t - t_ramp)
            }
        };
        let (_, kind) = feed(&mut g, 1..200, |k| [MID, MID + d(k), MID - d(k)]).unwrap();
        assert_eq!(kind, Rejection::TiltRate);
    }

    /// The own clock: after plc-udp itself stalled 20, 50 or 80 ms in a heave at
    /// 0.5 m/s, a setpoint within reach of the last one sent over the elapsed own time
    /// passes, the queued ones sent together after it do not (a burst), and a jump
    /// beyond reach is refused until enough own time has passed.
    #[test]
    fn after_an_own_stall_only_what_is_within_reach_goes_out() {
        for stall_ms in [20u64, 50, 80] {
            let mut g = guard();
            let x = |k: u64| MID + 0.0005 * k as f64;
            let mut sequence = 0;
            let mut send = |g: &mut LinkGuard, now: u64, k: u64| {
                sequence += 1;
                let mut s = setpoint(sequence, k * MS, [x(k); 3], SetpointMode::Active);
                s.header.t_publish_ns = now;
                g.check(now, &s)
            };
            // Cruising from the start (steady 0.5 m/s: no acceleration).
            for k in 1..30 {
                send(&mut g, k * MS, k).unwrap();
            }
            let resume = 29 * MS + stall_ms * MS;
            let newest = 29 + stall_ms;
            // The newest is stall_ms of motion ahead: within reach after stall_ms.
            assert!(send(&mut g, resume, newest).is_ok(), "{stall_ms}");
            // Three more queued ones sent within 30 µs: the third is 1.5 mm from the
            // first in 30 µs + 1 ms allowance (1.1 mm): a burst.
            let mut results = Vec::new();
            for (i, k) in (newest + 1..newest + 4).enumerate() {
                results.push(send(&mut g, resume + 10_000 * (i as u64 + 1), k));
            }
            assert!(results[0].is_ok() && results[1].is_ok(), "{results:?}");
            assert_eq!(results[2], Err(Rejection::SendSpeed), "{stall_ms}");
            // A jump: 5 mm beyond the stream 1 ms later is refused on the own clock
            // (stamped 1 s later, so that the stamps allow it).
            sequence += 1;
            let mut jump = setpoint(
                sequence,
                10_000 * MS,
                [x(newest + 2) + 0.005; 3],
                SetpointMode::Hold,
            );
            jump.header.t_publish_ns = resume + MS;
            assert_eq!(g.check(resume + MS, &jump), Err(Rejection::SendSpeed));
            // The same strokes 10 ms later are within reach.
            jump.header.sequence += 1;
            jump.header.t_publish_ns = resume + 10 * MS;
            assert!(g.check(resume + 10 * MS, &jump).is_ok(), "{stall_ms}");
        }
    }

    #[test]
    fn an_e_stop_always_goes_out_but_never_with_bad_strokes() {
        let mut g = guard();
        let ok = setpoint(1, MS, [0.18, MID, MID], SetpointMode::Active);
        g.check(MS, &ok).unwrap();
        let s = setpoint(2, 2 * MS, [f64::NAN, 9.0, MID], SetpointMode::EStop);
        let cleared = g.check(2 * MS, &s).unwrap();
        assert_eq!(cleared.mode, SetpointMode::EStop);
        assert_eq!(&cleared.stroke_m[..3], &[0.18, MID, MID]);
    }

    /// A publish time 100 ms ahead is refused (it would look fresh for 100 ms); a step is
    /// judged on the time this guard saw pass, so a stamp ahead buys nothing either.
    #[test]
    fn a_future_publish_time_is_refused_and_buys_no_step() {
        let mut g = guard();
        let ok = setpoint(1, MS, [MID; 3], SetpointMode::Active);
        g.check(MS, &ok).unwrap();
        let future = setpoint(2, 102 * MS, [MID + 0.1; 3], SetpointMode::Active);
        assert_eq!(g.check(2 * MS, &future), Err(Rejection::FutureTime));
        assert_eq!(g.rejections(Rejection::FutureTime), 1);
        // 2.5 mm stamped 2.9 ms after the last (published 0.9 ms ahead of this clock),
        // checked 1 ms after it: too far for 1 ms + the 1 ms allowance.
        let mut early = setpoint(
            3,
            3 * MS + 9 * MS / 10,
            [MID + 0.0025; 3],
            SetpointMode::Hold,
        );
        early.header.t_publish_ns = 2 * MS + 9 * MS / 10;
        assert_eq!(g.check(2 * MS, &early), Err(Rejection::SendSpeed));
    }

    #[test]
    fn sequence_wraps() {
        let mut g = guard();
        let a = setpoint(u32::MAX, MS, [MID; 3], SetpointMode::Active);
        let b = setpoint(0, 2 * MS, [MID; 3], SetpointMode::Active);
        assert!(g.check(MS, &a).is_ok());
        assert!(g.check(2 * MS, &b).is_ok());
    }
}
