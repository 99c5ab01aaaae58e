//! `[watchdog]`: the limits checked on every tick and the ramps of the state machine.

use serde::Deserialize;

use crate::{check, ConfigError};

/// `[watchdog]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogParams {
    /// Strokes must stay within [stroke_min + margin, stroke_max − margin], m.
    pub stroke_margin_m: f64,
    /// Actuator speed limit, m/s (the SEW SL2 actuators: 1 m/s).
    pub max_stroke_speed_m_s: f64,
    /// Actuator acceleration limit, m/s² (Table 3.4's smallest platform acceleration,
    /// 19.6 m/s², as a bound per actuator).
    pub max_stroke_acceleration_m_s2: f64,
    /// Jerk limit of the approved path, m/s³.
    pub max_stroke_jerk_m_s3: f64,
    /// Platform roll and pitch limit, degrees (the rig's ±7°).
    pub max_tilt_deg: f64,
    /// Roll-rate safety limit, °/s (well above the MCA's 3 °/s perception threshold).
    pub max_roll_rate_deg_s: f64,
    /// Pitch-rate safety limit, °/s (well above the MCA's 3.6 °/s perception threshold).
    pub max_pitch_rate_deg_s: f64,
    /// Roll and pitch deceleration the approved path plans with, °/s²: the path never
    /// tilts faster than it can stop at this deceleration before the tilt limit.
    pub max_tilt_acceleration_deg_s2: f64,
    /// A start request that cannot be carried out within this time (no fresh command,
    /// the PLC not parked) is dropped, ms: a start sent while upstream is dead does not
    /// start motion minutes later.
    pub start_request_timeout_ms: f64,
    /// A start is accepted only while the PLC reports parked with every actual stroke this
    /// close to the middle, m.
    pub start_plc_tolerance_m: f64,
    /// A `PlcStatus` sample older than this (its publish time to now) counts as a PLC that
    /// does not follow (a frozen or dead plc-udp), ms; plc-udp publishes every 10 ms.
    pub plc_status_max_age_ms: f64,
    /// How long the PLC may report parking, parked or off while the watchdog drives
    /// (soft start, active) before that is a `plc-fault`, ms: long enough for the PLC's
    /// first status after a soft start (status every 10 ms), short against the PLC's own
    /// parking.
    pub plc_not_following_ms: f64,
    /// A command older than this (origin time to now) is stale, ms.
    pub stale_after_ms: f64,
    /// Without a fresh command for this long while active, the watchdog faults and parks, ms.
    pub park_after_stale_ms: f64,
    /// A limit breach that lasts this many consecutive commands becomes a fault.
    pub persistent_breach_commands: u32,
    /// A breach beyond the limit by this factor (e.g. 1.5 × the speed limit) faults at once.
    pub gross_breach_factor: f64,
    /// Duration of the soft-start ramp from the middle to the live command, s.
    pub soft_start_s: f64,
    /// Speed of the smooth return to the middle, m/s.
    pub parking_speed_m_s: f64,
    /// Once a driver input has been seen, the newest one must have been published at most
    /// this long ago while soft-starting or active, else a driver-input fault parks the
    /// platform (an unplugged wheel, a stopped input process), ms. The vehicle stage also
    /// releases the throttle of an input older than this. At least a few input periods.
    pub driver_input_stale_ms: f64,
}

impl Default for WatchdogParams {
    fn default() -> Self {
        Self {
            stroke_margin_m: 0.005,
            max_stroke_speed_m_s: 1.0,
            max_stroke_acceleration_m_s2: 19.6,
            max_stroke_jerk_m_s3: 2000.0,
            max_tilt_deg: 7.0,
            max_roll_rate_deg_s: 30.0,
            max_pitch_rate_deg_s: 30.0,
            max_tilt_acceleration_deg_s2: 300.0,
            start_request_timeout_ms: 1000.0,
            start_plc_tolerance_m: 0.0005,
            plc_status_max_age_ms: 50.0,
            plc_not_following_ms: 100.0,
            stale_after_ms: 10.0,
            park_after_stale_ms: 50.0,
            persistent_breach_commands: 20,
            gross_breach_factor: 1.5,
            soft_start_s: 3.0,
            parking_speed_m_s: 0.05,
            driver_input_stale_ms: 200.0,
        }
    }
}

impl WatchdogParams {
    /// The tilt limit in radians.
    pub fn max_tilt_rad(&self) -> f64 {
        self.max_tilt_deg.to_radians()
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::in_range("watchdog.stroke_margin_m", self.stroke_margin_m, 0.0, 1.0)?;
        check::above(
            "watchdog.max_stroke_speed_m_s",
            self.max_stroke_speed_m_s,
            0.0,
            10.0,
        )?;
        check::above(
            "watchdog.max_stroke_acceleration_m_s2",
            self.max_stroke_acceleration_m_s2,
            0.0,
            200.0,
        )?;
        check::above(
            "watchdog.max_stroke_jerk_m_s3",
            self.max_stroke_jerk_m_s3,
            0.0,
            1.0e6,
        )?;
        check::above("watchdog.max_tilt_deg", self.max_tilt_deg, 0.0, 45.0)?;
        check::above(
            "watchdog.max_roll_rate_deg_s",
            self.max_roll_rate_deg_s,
            0.0,
            360.0,
        )?;
        check::above(
            "watchdog.max_pitch_rate_deg_s",
            self.max_pitch_rate_deg_s,
            0.0,
            360.0,
        )?;
        check::above(
            "watchdog.max_tilt_acceleration_deg_s2",
            self.max_tilt_acceleration_deg_s2,
            0.0,
            100_000.0,
        )?;
        check::in_range(
            "watchdog.start_request_timeout_ms",
            self.start_request_timeout_ms,
            1.0,
            60_000.0,
        )?;
        check::in_range(
            "watchdog.start_plc_tolerance_m",
            self.start_plc_tolerance_m,
            0.0,
            0.01,
        )?;
        check::in_range(
            "watchdog.plc_status_max_age_ms",
            self.plc_status_max_age_ms,
            20.0,
            10_000.0,
        )?;
        check::in_range(
            "watchdog.plc_not_following_ms",
            self.plc_not_following_ms,
            20.0,
            10_000.0,
        )?;
        check::in_range("watchdog.stale_after_ms", self.stale_after_ms, 1.0, 1000.0)?;
        check::in_range(
            "watchdog.park_after_stale_ms",
            self.park_after_stale_ms,
            self.stale_after_ms,
            10_000.0,
        )?;
        check::int_in_range(
            "watchdog.persistent_breach_commands",
            i64::from(self.persistent_breach_commands),
            1,
            10_000,
        )?;
        check::in_range(
            "watchdog.gross_breach_factor",
            self.gross_breach_factor,
            1.0,
            10.0,
        )?;
        check::in_range("watchdog.soft_start_s", self.soft_start_s, 0.1, 60.0)?;
        check::above(
            "watchdog.parking_speed_m_s",
            self.parking_speed_m_s,
            0.0,
            self.max_stroke_speed_m_s,
        )?;
        check::in_range(
            "watchdog.driver_input_stale_ms",
            self.driver_input_stale_ms,
            50.0,
            10_000.0,
        )
    }
}
