//! `[input]`: where the driver input comes from, the scripted manoeuvres and their driver.
//!
//! The input process runs every `pipeline.input_period_ms` (20 ms, MODELS.md §1). Its source
//! is either a scripted manoeuvre driven by a path-following driver model (pure pursuit for
//! the steering, PI on speed for the pedals) or the playback of a recorded CSV file.
//!
//! Speeds are given in km/h here, the unit the user thinks in (the keys say `_km_h`); the
//! accessors convert them to m/s, the unit used inside. Angles in degrees only in keys that
//! say `_deg`.

use serde::Deserialize;

use crate::{check, ConfigError};

/// The names of the scripted scenarios, as written in `input.scenario`.
///
/// The input crate implements each of them; its `scenario_names()` returns this list.
pub const SCENARIO_NAMES: &[&str] = &["double-lane-change", "braking"];

/// How far the vehicle's centre may be off the centre of the narrowest ISO 3888-1 lane, m:
/// lane 1 is `1.1·W + 0.25` m wide, which leaves `(0.1·W + 0.25)/2` m either side.
fn narrowest_lane_slack_m(vehicle_width_m: f64) -> f64 {
    0.5 * (0.1 * vehicle_width_m + 0.25)
}

/// Seconds at the set speed the run-up must leave the speed controller to settle after the
/// reference ramp has arrived.
const RUN_UP_SETTLE_S: f64 = 2.0;

/// Where the driver input comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InputSourceKind {
    /// A scripted manoeuvre (`input.scenario`) with a path-following driver.
    Scripted,
    /// Playback of the CSV file `input.csv_path`.
    Csv,
}

impl InputSourceKind {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            InputSourceKind::Scripted => "scripted",
            InputSourceKind::Csv => "csv",
        }
    }
}

/// `[input]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputParams {
    /// `"scripted"` (a manoeuvre from `scenario`) or `"csv"` (playback of `csv_path`).
    pub source: InputSourceKind,
    /// The scripted scenario, one of [`SCENARIO_NAMES`].
    pub scenario: String,
    /// The CSV file played back when `source = "csv"`; empty = none.
    pub csv_path: String,
    /// Vehicle width W for the ISO 3888-1 lane widths, m (Golf IV: 1.73 m).
    pub vehicle_width_m: f64,
    /// Wheelbase the driver model assumes in its pure-pursuit law, m (Golf IV: 2.51 m).
    pub driver_wheelbase_m: f64,
    /// Set speed of the double lane change, km/h.
    pub lane_change_speed_km_h: f64,
    /// Straight from the start position (x = 0) to the first course, m; long enough to
    /// reach the set speed from standstill and settle.
    pub run_up_m: f64,
    /// Straight after the end of the course (section 6) before the course starts again, m.
    pub recovery_m: f64,
    /// Lateral distance from the lane centre, towards the next lane, at which the reference
    /// path passes the entry and exit cones of a lane next to a transition, m. It lengthens
    /// the transitions (lower lateral acceleration) the way a driver uses the lane width;
    /// 0 = the path leaves and reaches the lane centres exactly at the cones.
    pub path_offset_at_cones_m: f64,
    /// Preview time of the pure-pursuit driver: look-ahead distance = speed × this, s.
    pub preview_time_s: f64,
    /// Smallest look-ahead distance of the pure-pursuit driver (at low speed), m.
    pub min_preview_m: f64,
    /// Steering-wheel rate limit of the scripted driver, °/s.
    pub steering_wheel_rate_limit_deg_s: f64,
    /// Steering-wheel angle limit (either direction) of the scripted driver, °.
    pub max_steering_wheel_angle_deg: f64,
    /// Proportional gain of the speed controller, pedal ratio per m/s of speed error, s/m.
    pub speed_kp_s_per_m: f64,
    /// Integral gain of the speed controller, pedal ratio per m of integrated speed error, 1/m.
    pub speed_ki_per_m: f64,
    /// Rate at which the speed reference ramps to a new set speed, m/s².
    pub reference_acceleration_m_s2: f64,
    /// `braking`: speed from which the car brakes, km/h.
    pub braking_speed_km_h: f64,
    /// `braking`: time held at that speed before braking, s.
    pub braking_hold_s: f64,
    /// `braking`: brake pedal while braking and while standing still, 0…1.
    pub braking_brake_ratio: f64,
    /// `braking`: time standing still before accelerating again, s.
    pub braking_standstill_s: f64,
}

impl Default for InputParams {
    fn default() -> Self {
        Self {
            source: InputSourceKind::Scripted,
            scenario: "double-lane-change".into(),
            csv_path: String::new(),
            vehicle_width_m: 1.73,
            driver_wheelbase_m: 2.51,
            lane_change_speed_km_h: 60.0,
            run_up_m: 150.0,
            recovery_m: 75.0,
            path_offset_at_cones_m: 0.05,
            preview_time_s: 0.5,
            min_preview_m: 4.0,
            steering_wheel_rate_limit_deg_s: 720.0,
            max_steering_wheel_angle_deg: 540.0,
            speed_kp_s_per_m: 0.5,
            speed_ki_per_m: 0.2,
            reference_acceleration_m_s2: 2.0,
            braking_speed_km_h: 100.0,
            braking_hold_s: 3.0,
            braking_brake_ratio: 1.0,
            braking_standstill_s: 3.0,
        }
    }
}

impl InputParams {
    /// The double lane change's set speed, m/s.
    pub fn lane_change_speed_m_s(&self) -> f64 {
        self.lane_change_speed_km_h / 3.6
    }

    /// The `braking` scenario's speed before braking, m/s.
    pub fn braking_speed_m_s(&self) -> f64 {
        self.braking_speed_km_h / 3.6
    }

    /// The steering-wheel rate limit, rad/s.
    pub fn steering_wheel_rate_limit_rad_s(&self) -> f64 {
        self.steering_wheel_rate_limit_deg_s.to_radians()
    }

    /// The steering-wheel angle limit, rad.
    pub fn max_steering_wheel_angle_rad(&self) -> f64 {
        self.max_steering_wheel_angle_deg.to_radians()
    }

    /// The shortest run-up that reaches the lane-change speed with the reference ramp and
    /// leaves the controller 2 s at speed to settle, m.
    pub fn min_run_up_m(&self) -> f64 {
        let speed_m_s = self.lane_change_speed_m_s();
        speed_m_s * speed_m_s / (2.0 * self.reference_acceleration_m_s2)
            + RUN_UP_SETTLE_S * speed_m_s
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !SCENARIO_NAMES.contains(&self.scenario.as_str()) {
            return Err(ConfigError::invalid(
                "input.scenario",
                format!("{:?}", self.scenario),
                format!("one of {}", SCENARIO_NAMES.join(", ")),
            ));
        }
        if self.source == InputSourceKind::Csv && self.csv_path.trim().is_empty() {
            return Err(ConfigError::invalid(
                "input.csv_path",
                format!("{:?}", self.csv_path),
                "the path of a CSV file when input.source = \"csv\"",
            ));
        }
        check::in_range("input.vehicle_width_m", self.vehicle_width_m, 1.0, 2.6)?;
        check::in_range(
            "input.driver_wheelbase_m",
            self.driver_wheelbase_m,
            1.5,
            4.5,
        )?;
        check::above(
            "input.lane_change_speed_km_h",
            self.lane_change_speed_km_h,
            0.0,
            150.0,
        )?;
        check::above(
            "input.reference_acceleration_m_s2",
            self.reference_acceleration_m_s2,
            0.0,
            10.0,
        )?;
        check::in_range(
            "input.run_up_m",
            self.run_up_m,
            self.min_run_up_m(),
            100_000.0,
        )?;
        check::in_range("input.recovery_m", self.recovery_m, 10.0, 100_000.0)?;
        // Half the slack of the narrowest lane keeps the other half for tracking errors, and
        // keeps the transitions short enough that the path is on the lane centre at the
        // middle of every lane section.
        check::in_range(
            "input.path_offset_at_cones_m",
            self.path_offset_at_cones_m,
            0.0,
            0.5 * narrowest_lane_slack_m(self.vehicle_width_m),
        )?;
        check::above("input.preview_time_s", self.preview_time_s, 0.0, 5.0)?;
        check::above("input.min_preview_m", self.min_preview_m, 0.0, 50.0)?;
        check::above(
            "input.steering_wheel_rate_limit_deg_s",
            self.steering_wheel_rate_limit_deg_s,
            0.0,
            5000.0,
        )?;
        check::above(
            "input.max_steering_wheel_angle_deg",
            self.max_steering_wheel_angle_deg,
            0.0,
            540.0,
        )?;
        check::above("input.speed_kp_s_per_m", self.speed_kp_s_per_m, 0.0, 10.0)?;
        check::in_range("input.speed_ki_per_m", self.speed_ki_per_m, 0.0, 10.0)?;
        check::above(
            "input.braking_speed_km_h",
            self.braking_speed_km_h,
            0.0,
            250.0,
        )?;
        check::in_range("input.braking_hold_s", self.braking_hold_s, 0.0, 600.0)?;
        check::above(
            "input.braking_brake_ratio",
            self.braking_brake_ratio,
            0.0,
            1.0,
        )?;
        check::in_range(
            "input.braking_standstill_s",
            self.braking_standstill_s,
            0.0,
            600.0,
        )
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn key_of(err: ConfigError) -> String {
        err.key()
            .map(str::to_string)
            .unwrap_or_else(|| panic!("not an invalid value: {err}"))
    }

    #[test]
    fn defaults_are_valid() {
        InputParams::default().validate().unwrap();
    }

    #[test]
    fn unknown_scenario_is_named() {
        let params = InputParams {
            scenario: "slalom".into(),
            ..InputParams::default()
        };
        let err = params.validate().unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("slalom") && text.contains("braking"),
            "{text}"
        );
        assert_eq!(key_of(err), "input.scenario");
    }

    #[test]
    fn csv_source_needs_a_path() {
        let params = InputParams {
            source: InputSourceKind::Csv,
            ..InputParams::default()
        };
        assert_eq!(key_of(params.validate().unwrap_err()), "input.csv_path");
        let params = InputParams {
            source: InputSourceKind::Csv,
            csv_path: "drive.csv".into(),
            ..InputParams::default()
        };
        params.validate().unwrap();
    }

    #[test]
    fn run_up_too_short_for_the_set_speed_is_rejected() {
        // 80 km/h = 22.22 m/s at 2 m/s²: 123.5 m of ramp + 44.4 m of settling = 167.9 m.
        let params = InputParams {
            lane_change_speed_km_h: 80.0,
            run_up_m: 160.0,
            ..InputParams::default()
        };
        assert_eq!(key_of(params.validate().unwrap_err()), "input.run_up_m");
        let params = InputParams {
            lane_change_speed_km_h: 80.0,
            run_up_m: 170.0,
            ..InputParams::default()
        };
        params.validate().unwrap();
    }

    #[test]
    fn cone_offset_beyond_half_the_lane_slack_is_rejected() {
        // W = 1.73 m: lane 1 is 2.153 m wide, slack 0.2115 m, half of it 0.10575 m.
        let params = InputParams {
            path_offset_at_cones_m: 0.11,
            ..InputParams::default()
        };
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "input.path_offset_at_cones_m"
        );
    }

    #[test]
    fn source_parses_lowercase_and_rejects_others() {
        #[derive(Deserialize)]
        struct Wrap {
            input: InputParams,
        }
        let parsed: Wrap = toml::from_str("[input]\nsource = \"csv\"\n").unwrap();
        assert_eq!(parsed.input.source, InputSourceKind::Csv);
        assert!(toml::from_str::<Wrap>("[input]\nsource = \"wheel\"\n").is_err());
    }
}
