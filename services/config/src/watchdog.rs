//! `[watchdog]`: the limits checked on every tick and the ramps of the state machine.

use crate::section::config_section;
use crate::ConfigError;

config_section! {
/// `[watchdog]`.
pub struct WatchdogParams in "watchdog" |s| {
    /// Strokes must stay within [stroke_min + margin, stroke_max − margin], m.
    stroke_margin_m: f64 = 0.005, in_range(0.0, 1.0);
    /// Actuator speed limit, m/s (the SEW SL2 actuators: 1 m/s).
    max_stroke_speed_m_s: f64 = 1.0, above(0.0, 10.0);
    /// Actuator acceleration limit, m/s² (Table 3.4's smallest platform acceleration,
    /// 19.6 m/s², as a bound per actuator).
    max_stroke_acceleration_m_s2: f64 = 19.6, above(0.0, 200.0);
    /// Jerk limit of the approved path, m/s³.
    max_stroke_jerk_m_s3: f64 = 2000.0, above(0.0, 1.0e6);
    /// Platform roll and pitch limit, degrees (the rig's ±7°).
    max_tilt_deg: f64 = 7.0, above(0.0, 45.0);
    /// Roll-rate safety limit, °/s (well above the MCA's 3 °/s perception threshold).
    max_roll_rate_deg_s: f64 = 30.0, above(0.0, 360.0);
    /// Pitch-rate safety limit, °/s (well above the MCA's 3.6 °/s perception threshold).
    max_pitch_rate_deg_s: f64 = 30.0, above(0.0, 360.0);
    /// Roll and pitch deceleration the approved path plans with, °/s²: the path never
    /// tilts faster than it can stop at this deceleration before the tilt limit.
    max_tilt_acceleration_deg_s2: f64 = 300.0, above(0.0, 100_000.0);
    /// A start request that cannot be carried out within this time (no fresh command,
    /// the PLC not parked) is dropped, ms: a start sent while upstream is dead does not
    /// start motion minutes later.
    start_request_timeout_ms: f64 = 1000.0, in_range(1.0, 60_000.0);
    /// A start is accepted only while the PLC reports parked with every actual stroke this
    /// close to the middle, m.
    start_plc_tolerance_m: f64 = 0.0005, in_range(0.0, 0.01);
    /// A `PlcStatus` sample older than this (its publish time to now) counts as a PLC that
    /// does not follow (a frozen or dead plc-udp), ms; plc-udp publishes every 10 ms.
    plc_status_max_age_ms: f64 = 50.0, in_range(20.0, 10_000.0);
    /// How long the PLC may report parking, parked or off while the watchdog drives
    /// (soft start, active) before that is a `plc-fault`, ms: long enough for the PLC's
    /// first status after a soft start (status every 10 ms), short against the PLC's own
    /// parking.
    plc_not_following_ms: f64 = 100.0, in_range(20.0, 10_000.0);
    /// A watchdog started by a supervisor parks when it hears nothing from it for this
    /// long (a stopped or hung supervisor; its death is noticed at once), ms. The
    /// supervisor beats every 20 ms.
    supervisor_timeout_ms: f64 = 500.0, in_range(100.0, 60_000.0);
    /// The PLC's status sequence (plc-udp's `PlcStatus.status_sequence`) not advancing
    /// for this long counts as a PLC that does not follow (a frozen status), ms; above a
    /// stall of the VM (100–150 ms) with the PLC's status every 10 ms.
    plc_status_frozen_ms: f64 = 200.0, in_range(20.0, 10_000.0);
    /// The sequence the PLC echoes as accepted may lag the last one plc-udp sent by at
    /// most this many tick periods of datagrams while the watchdog drives, ms; beyond it
    /// the PLC does not take what is sent: a `plc-fault`. An echo ahead of what was sent
    /// faults at once.
    plc_echo_lag_ms: f64 = 250.0, in_range(20.0, 10_000.0);
    /// Following error: the PLC's actual strokes farther than this from the approved
    /// path's (the status is up to ~20 ms old and the actuators lag), m.
    following_error_m: f64 = 0.02, in_range(0.0005, 0.35);
    /// ... for longer than this (while the watchdog drives, parks or is parked and the
    /// PLC reports active, parking or parked) is a `plc-fault`, ms.
    following_error_ms: f64 = 250.0, in_range(10.0, 10_000.0);
    /// A command older than this (origin time to now) is stale, ms.
    stale_after_ms: f64 = 10.0, in_range(1.0, 1000.0);
    /// Without a fresh command for this long while active, the watchdog faults and parks, ms.
    park_after_stale_ms: f64 = 50.0, in_range(s.stale_after_ms, 10_000.0);
    /// A limit breach that lasts this many consecutive commands becomes a fault.
    persistent_breach_commands: u32 = 20, int(1, 10_000);
    /// A breach beyond the limit by this factor (e.g. 1.5 × the speed limit) faults at once.
    gross_breach_factor: f64 = 1.5, in_range(1.0, 10.0);
    /// Duration of the soft-start ramp from the middle to the live command, s.
    soft_start_s: f64 = 3.0, in_range(0.1, 60.0);
    /// Speed of the smooth return to the middle, m/s.
    parking_speed_m_s: f64 = 0.05, above(0.0, s.max_stroke_speed_m_s);
    /// Once a driver input has been seen, the newest one must have been published at most
    /// this long ago while soft-starting or active, else a driver-input fault parks the
    /// platform (an unplugged wheel, a stopped input process), ms. The vehicle stage also
    /// releases the throttle of an input older than this. At least a few input periods.
    driver_input_stale_ms: f64 = 200.0, in_range(50.0, 10_000.0);
}
}

impl WatchdogParams {
    /// The tilt limit in radians.
    pub fn max_tilt_rad(&self) -> f64 {
        self.max_tilt_deg.to_radians()
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()
    }
}
