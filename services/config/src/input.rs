//! `[input]`: where the driver input comes from, the scripted manoeuvres and their driver.
//!
//! The input process runs every `pipeline.input_period_ms` (20 ms, docs/models.md §1). Its source
//! is either a scripted manoeuvre driven by a path-following driver model (pure pursuit for
//! the steering, PI on speed for the pedals) or the playback of a recorded CSV file.
//!
//! Speeds are given in km/h here, the unit the user thinks in (the keys say `_km_h`); the
//! accessors convert them to m/s, the unit used inside. Angles in degrees only in keys that
//! say `_deg`.

use serde::Deserialize;

use crate::section::config_section;
use crate::{check, ConfigError};

/// The scripted scenarios, as `input.scenario` names them (kebab-case); the input crate
/// drives each of them (its `ScenarioKind` is this type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    /// ISO 3888-1 double lane change at the set speed, after a run-up, repeated.
    DoubleLaneChange,
    /// Accelerate, hold the speed, brake to a stop, stand still, repeated.
    Braking,
    /// ISO 4138 constant-radius steady-state circle: a left circle of the configured
    /// radius, driven from the start speed with a slowly rising speed up to the end speed,
    /// which is then held.
    SteadyStateCircle,
    /// ISO 7401 step steer: straight at the test speed, a fast steering ramp to a fixed
    /// angle with the throttle held, then centre, brake to a stop; finished.
    StepSteer,
    /// A square city loop of four straights and four left turns, with stop lines in the
    /// middle of straights 2 and 4, repeated.
    City,
}

impl Scenario {
    /// Every scenario, in config-name order.
    pub const ALL: [Scenario; 5] = [
        Scenario::DoubleLaneChange,
        Scenario::Braking,
        Scenario::SteadyStateCircle,
        Scenario::StepSteer,
        Scenario::City,
    ];

    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::DoubleLaneChange => "double-lane-change",
            Scenario::Braking => "braking",
            Scenario::SteadyStateCircle => "steady-state-circle",
            Scenario::StepSteer => "step-steer",
            Scenario::City => "city",
        }
    }

    /// The scenario of a config name (command lines: `replay --scenario`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.name() == name)
    }

    /// Every config name, comma-separated (for messages).
    pub fn names() -> String {
        Self::ALL.map(Scenario::name).join(", ")
    }
}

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
    /// A real steering wheel and pedals (`[input.wheel]`), read through Linux evdev.
    Wheel,
}

impl InputSourceKind {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            InputSourceKind::Scripted => "scripted",
            InputSourceKind::Csv => "csv",
            InputSourceKind::Wheel => "wheel",
        }
    }
}

config_section! {
/// `[input]`.
pub struct InputParams in "input" |s| {
    /// `"scripted"` (a manoeuvre from `scenario`) or `"csv"` (playback of `csv_path`).
    source: InputSourceKind = InputSourceKind::Scripted;
    /// The scripted scenario.
    scenario: Scenario = Scenario::DoubleLaneChange;
    /// The CSV file played back when `source = "csv"`; empty = none.
    csv_path: String = String::new();
    /// Vehicle width W for the ISO 3888-1 lane widths, m (Golf IV: 1.73 m).
    vehicle_width_m: f64 = 1.73, in_range(1.0, 2.6);
    /// Wheelbase the driver model assumes in its pure-pursuit law, m (Golf IV: 2.51 m).
    driver_wheelbase_m: f64 = 2.51, in_range(1.5, 4.5);
    /// Set speed of the double lane change, km/h.
    lane_change_speed_km_h: f64 = 60.0, above(0.0, 150.0);
    /// Rate at which the speed reference ramps to a new set speed, m/s².
    reference_acceleration_m_s2: f64 = 2.0, above(0.0, 10.0);
    /// Straight from the start position (x = 0) to the first course, m; long enough to
    /// reach the set speed from standstill and settle.
    run_up_m: f64 = 150.0, in_range(s.min_run_up_m(), 100_000.0);
    /// Straight after the end of the course (section 6) before the course starts again, m.
    recovery_m: f64 = 75.0, in_range(10.0, 100_000.0);
    /// Lateral distance from the lane centre, towards the next lane, at which the reference
    /// path passes the entry and exit cones of a lane next to a transition, m. It lengthens
    /// the transitions (lower lateral acceleration) the way a driver uses the lane width;
    /// 0 = the path leaves and reaches the lane centres exactly at the cones.
    // Half the slack of the narrowest lane keeps the other half for tracking errors, and
    // keeps the transitions short enough that the path is on the lane centre at the
    // middle of every lane section.
    path_offset_at_cones_m: f64 = 0.1, in_range(0.0, 0.5 * narrowest_lane_slack_m(s.vehicle_width_m));
    /// Preview time of the pure-pursuit driver: look-ahead distance = speed × this, s.
    preview_time_s: f64 = 0.5, above(0.0, 5.0);
    /// Smallest look-ahead distance of the pure-pursuit driver (at low speed), m.
    min_preview_m: f64 = 4.0, above(0.0, 50.0);
    /// Yaw-rate feedback of the scripted driver: the road-wheel angle is
    /// `atan(L·(κ + gain·(κ − r/v)))` with κ the pure-pursuit curvature and r/v the
    /// curvature the car drives; 0 = plain pure pursuit. It damps the overshoot of a car
    /// whose yaw lags the steering (tyres, understeer).
    yaw_rate_gain: f64 = 2.0, in_range(0.0, 10.0);
    /// Steering-wheel rate limit of the scripted driver, °/s.
    steering_wheel_rate_limit_deg_s: f64 = 720.0, above(0.0, 5000.0);
    /// Steering-wheel angle limit (either direction) of the scripted driver, °.
    max_steering_wheel_angle_deg: f64 = 540.0, above(0.0, 540.0);
    /// Proportional gain of the speed controller, pedal ratio per m/s of speed error, s/m.
    speed_kp_s_per_m: f64 = 0.5, above(0.0, 10.0);
    /// Integral gain of the speed controller, pedal ratio per m of integrated speed error, 1/m.
    speed_ki_per_m: f64 = 0.2, in_range(0.0, 10.0);
    /// `braking`: speed from which the car brakes, km/h.
    braking_speed_km_h: f64 = 100.0, above(0.0, 250.0);
    /// `braking`: time held at that speed before braking, s.
    braking_hold_s: f64 = 3.0, in_range(0.0, 600.0);
    /// `braking`: brake pedal while braking and while standing still, 0…1.
    braking_brake_ratio: f64 = 1.0, above(0.0, 1.0);
    /// `braking`: time standing still before accelerating again, s.
    braking_standstill_s: f64 = 3.0, in_range(0.0, 600.0);
    /// `steady-state-circle` (ISO 4138, constant radius): radius of the circle, m.
    circle_radius_m: f64 = 40.0, in_range(10.0, 500.0);
    /// `steady-state-circle`: speed at which the slow speed ramp starts, km/h.
    circle_start_speed_km_h: f64 = 20.0, above(0.0, 200.0);
    /// `steady-state-circle`: speed at which the ramp ends (then held), km/h.
    circle_end_speed_km_h: f64 = 55.0, in_range(s.circle_start_speed_km_h, 200.0);
    /// `steady-state-circle`: rate of the slow speed ramp, m/s² (quasi-steady: ≤ 0.2).
    circle_speed_rate_m_s2: f64 = 0.1, above(0.0, 0.2);
    /// `step-steer` (ISO 7401): speed of the test, km/h.
    step_steer_speed_km_h: f64 = 80.0, above(0.0, 200.0);
    /// `step-steer`: time held at the speed (within 1 %) before the step, s.
    step_steer_hold_s: f64 = 2.0, in_range(0.0, 600.0);
    /// `step-steer`: steering-wheel angle of the step, ° (positive: left).
    step_steer_wheel_angle_deg: f64 = 30.0, in_range(-s.max_steering_wheel_angle_deg, s.max_steering_wheel_angle_deg);
    /// `step-steer`: duration of the linear steering ramp from 0 to the angle, s (ISO 7401:
    /// 10 % to 90 % within 0.15 s, so at most 0.1875 s).
    step_steer_ramp_s: f64 = 0.1, above(0.0, 0.15 / 0.8);
    /// `step-steer`: time the angle and the throttle are held after the ramp, s; then the
    /// wheel returns to centre, the car brakes to a stop and the scenario is finished.
    step_steer_duration_s: f64 = 4.0, above(0.0, 600.0);
    /// `city`: length of each of the four straights of the square loop, m.
    city_block_m: f64 = 120.0, in_range(40.0, 10_000.0);
    /// `city`: radius of the four left turns joining the straights, m.
    city_corner_radius_m: f64 = 12.0, in_range(5.0, 0.25 * s.city_block_m);
    /// `city`: cruising speed on the straights, km/h.
    city_speed_km_h: f64 = 50.0, above(0.0, 130.0);
    /// `city`: speed through the turns, km/h.
    city_corner_speed_km_h: f64 = 25.0, in_range(1.0, s.city_speed_km_h);
    /// `city`: deceleration the driver plans with before turns and stop lines, m/s².
    city_deceleration_m_s2: f64 = 1.5, in_range(0.3, 8.0);
    /// `city`: time standing at each stop line (middle of straights 2 and 4), s.
    city_stop_s: f64 = 3.0, in_range(0.0, 600.0);
    /// `city`: how long the driver looks away on each straight without a stop line, s (0:
    /// never). Looking away, the driver holds the wheel off by `city_distraction_steering_deg`
    /// (left on the first straight, right on the third) and the car drifts towards a lane
    /// line: the lane departure warning's experiment.
    city_distraction_s: f64 = 0.0, in_range(0.0, 20.0);
    /// `city`: the steering-wheel angle the looking-away driver's hands are off by, °.
    city_distraction_steering_deg: f64 = 2.0, in_range(0.0, 45.0);
    /// `[input.wheel]`: the real steering wheel and pedals (`source = "wheel"`).
    wheel: WheelParams = WheelParams::default();
    /// `[input.lane_departure]`: the lane departure warning on the scenario's road.
    lane_departure: LaneDepartureParams = LaneDepartureParams::default();
    /// `[input.haptics]`: force feedback to the driver's wheel.
    haptics: HapticsParams = HapticsParams::default();
}
}

/// Where the haptics loop's force goes (`[input.haptics] output`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HapticsOutput {
    /// The `[input.wheel]` device, through the kernel's force-feedback interface
    /// (needs `input.source = "wheel"`).
    Wheel,
    /// Only the `wheel_feedback` samples (recordings, the live view, tests): with any
    /// input source, and on a rig whose wheel has no force feedback.
    Record,
}

impl HapticsOutput {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            HapticsOutput::Wheel => "wheel",
            HapticsOutput::Record => "record",
        }
    }
}

config_section! {
/// `[input.haptics]`: force feedback to the driver's wheel (docs/wheel.md): a loop of the
/// input process at `rate_hz` that turns the vehicle model's steering-wheel torque and the
/// lane departure warning's vibration into the level of one constant-force effect.
pub struct HapticsParams in "input.haptics" |s| {
    /// Whether the haptics loop runs (off by default: a wheel that suddenly pushes should
    /// be asked for).
    enabled: bool = false;
    /// Where the force goes: "wheel" (the `[input.wheel]` device) or "record" (only the
    /// `wheel_feedback` samples).
    output: HapticsOutput = HapticsOutput::Wheel;
    /// The loop's rate, Hz (steering feel needs at least 250).
    rate_hz: f64 = 500.0, in_range(250.0, 2000.0);
    /// The device's torque at full level (0x7FFF), N·m (a Logitech G29: about 2.2).
    device_max_torque_nm: f64 = 2.2, above(0.0, 50.0);
    /// Overall gain on the model's torque and the vibration.
    gain: f64 = 1.0, in_range(0.0, 10.0);
    /// Hard limit of the torque sent, N·m (at most the device's maximum).
    max_torque_nm: f64 = 2.0, above(0.0, s.device_max_torque_nm);
    /// The wheel turns clockwise for a positive level (the kernel's convention is
    /// counter-clockwise, "left"; check a new wheel with docs/wheel.md).
    invert: bool = false;
    /// Fade-in and fade-out time, s (0: at once).
    fade_s: f64 = 0.5, in_range(0.0, 10.0);
    /// Motion older than this fades the force out, s.
    motion_stale_s: f64 = 0.05, in_range(0.002, 1.0);
    /// Corner frequency of the first-order low-pass on the model's torque, Hz (0: none):
    /// it smooths the ripple of the driver's 20 ms steering steps.
    torque_filter_hz: f64 = 15.0, in_range(0.0, 0.5 * s.rate_hz);
    /// The lane departure warning's vibration frequency, Hz.
    vibration_frequency_hz: f64 = 30.0, above(0.0, 0.25 * s.rate_hz);
    /// The warning's vibration amplitude at the steering wheel (before the gain), N·m.
    vibration_amplitude_nm: f64 = 0.8, in_range(0.0, s.device_max_torque_nm);
}
}

config_section! {
/// `[input.lane_departure]`: the lane departure warning (docs/wheel.md): when a front wheel
/// leaves its lane on the scenario's road, a warning starts (and vibrates the wheel with
/// `[input.haptics]` enabled). The dissertation's experiment (ch. 4)
/// vibrated the wheel on leaving the lane and prints no pattern or duration: the duration
/// below is a documented choice.
pub struct LaneDepartureParams in "input.lane_departure" |s| {
    /// Whether the warning runs.
    enabled: bool = true;
    /// Lane width of the straight roads and of the tracks (the double lane change has its own
    /// two lanes, as wide as the course's 3.5 m offset), m.
    lane_width_m: f64 = 3.5, in_range(2.0, 8.0);
    /// No warning below this speed, km/h.
    min_speed_km_h: f64 = 30.0, in_range(0.0, 250.0);
    /// Warn already when a front wheel's predicted time to the line falls below this, s
    /// (0: warn when it crosses the line).
    warning_time_to_line_crossing_s: f64 = 0.0, in_range(0.0, 5.0);
    /// How long one warning lasts (vibrates the wheel), s.
    vibration_duration_s: f64 = 1.0, above(0.0, 10.0);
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

    /// The steady-state circle's start speed, m/s.
    pub fn circle_start_speed_m_s(&self) -> f64 {
        self.circle_start_speed_km_h / 3.6
    }

    /// The steady-state circle's end speed, m/s.
    pub fn circle_end_speed_m_s(&self) -> f64 {
        self.circle_end_speed_km_h / 3.6
    }

    /// The step steer's speed, m/s.
    pub fn step_steer_speed_m_s(&self) -> f64 {
        self.step_steer_speed_km_h / 3.6
    }

    /// The city loop's cruising speed, m/s.
    pub fn city_speed_m_s(&self) -> f64 {
        self.city_speed_km_h / 3.6
    }

    /// The city loop's speed through the turns, m/s.
    pub fn city_corner_speed_m_s(&self) -> f64 {
        self.city_corner_speed_km_h / 3.6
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
        self.check_keys()?;
        if self.source == InputSourceKind::Csv && self.csv_path.trim().is_empty() {
            return Err(ConfigError::invalid(
                "input.csv_path",
                format!("{:?}", self.csv_path),
                "the path of a CSV file when input.source = \"csv\"",
            ));
        }
        self.wheel.validate()?;
        self.lane_departure.check_keys()?;
        self.haptics.check_keys()?;
        if self.haptics.enabled
            && self.haptics.output == HapticsOutput::Wheel
            && self.source != InputSourceKind::Wheel
        {
            return Err(ConfigError::invalid(
                "input.haptics.output",
                "\"wheel\"",
                format!(
                    "\"record\" with input.source = \"{}\" (force feedback to a wheel needs \
                     input.source = \"wheel\")",
                    self.source.as_str()
                ),
            ));
        }
        Ok(())
    }
}

/// Linux evdev absolute-axis names that `[input.wheel.*] axis` accepts, with their codes
/// (linux/input-event-codes.h).
pub const ABS_AXIS_NAMES: &[(&str, u16)] = &[
    ("ABS_X", 0x00),
    ("ABS_Y", 0x01),
    ("ABS_Z", 0x02),
    ("ABS_RX", 0x03),
    ("ABS_RY", 0x04),
    ("ABS_RZ", 0x05),
    ("ABS_THROTTLE", 0x06),
    ("ABS_RUDDER", 0x07),
    ("ABS_WHEEL", 0x08),
    ("ABS_GAS", 0x09),
    ("ABS_BRAKE", 0x0a),
    ("ABS_HAT0X", 0x10),
    ("ABS_HAT0Y", 0x11),
    ("ABS_HAT1X", 0x12),
    ("ABS_HAT1Y", 0x13),
];

/// The evdev code of an absolute-axis name of [`ABS_AXIS_NAMES`].
pub fn abs_axis_code(name: &str) -> Option<u16> {
    ABS_AXIS_NAMES
        .iter()
        .find(|(known, _)| *known == name)
        .map(|(_, code)| *code)
}

/// The name of an evdev absolute-axis code, if it is one of [`ABS_AXIS_NAMES`].
pub fn abs_axis_name(code: u16) -> Option<&'static str> {
    ABS_AXIS_NAMES
        .iter()
        .find(|(_, known)| *known == code)
        .map(|(name, _)| *name)
}

/// One axis of the wheel or a pedal: which evdev axis, and its calibration.
///
/// The raw value is mapped linearly so that `raw_min` and `raw_max` are the ends of the
/// travel (a pedal: released at `raw_min`, floored at `raw_max`, swapped by `invert`; the
/// steering wheel: full left lock at `raw_min`… see `invert`) and `raw_centre` the
/// steering's straight-ahead; a dead zone around rest (pedals) or the centre (steering) is
/// cut out and the rest rescaled so the output still reaches its ends.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxisParams {
    /// The evdev axis, one of [`ABS_AXIS_NAMES`] (`--show-axes` prints them live); empty =
    /// not connected (allowed for the clutch only).
    pub axis: String,
    /// Raw value at one end of the travel (`input --show-axes`).
    pub raw_min: f64,
    /// Raw value at the other end.
    pub raw_max: f64,
    /// Steering only: raw value straight ahead (between raw_min and raw_max).
    pub raw_centre: f64,
    /// Reverse the direction: a pedal whose raw value falls when pressed, a steering wheel
    /// whose raw value rises to the right (the output is positive to the left).
    pub invert: bool,
    /// Dead zone at rest (pedals) or around the centre (steering), fraction of the travel.
    pub dead_zone_ratio: f64,
}

impl Default for AxisParams {
    /// Not connected, raw 0…255: what a key left out of an `[input.wheel.*]` table takes
    /// (the tables' own defaults, for a G29, are in [`WheelParams::default`]).
    fn default() -> Self {
        Self::pedal("", 255.0, false)
    }
}

impl AxisParams {
    fn pedal(axis: &str, raw_max: f64, invert: bool) -> Self {
        Self {
            axis: axis.into(),
            raw_min: 0.0,
            raw_max,
            raw_centre: 0.5 * raw_max,
            invert,
            dead_zone_ratio: 0.03,
        }
    }

    /// The axis' evdev code; `None` when not connected.
    pub fn code(&self) -> Option<u16> {
        abs_axis_code(&self.axis)
    }

    fn validate(&self, key: &str, optional: bool) -> Result<(), ConfigError> {
        if !(self.axis.is_empty() && optional) && abs_axis_code(&self.axis).is_none() {
            let names: Vec<&str> = ABS_AXIS_NAMES.iter().map(|(name, _)| *name).collect();
            return Err(ConfigError::invalid(
                format!("{key}.axis"),
                format!("{:?}", self.axis),
                format!(
                    "one of {}{}",
                    names.join(", "),
                    if optional { " or \"\" (none)" } else { "" }
                ),
            ));
        }
        let raw_limit = f64::from(i32::MAX);
        check::in_range(
            &format!("{key}.raw_min"),
            self.raw_min,
            -raw_limit,
            raw_limit,
        )?;
        check::in_range(
            &format!("{key}.raw_max"),
            self.raw_max,
            -raw_limit,
            raw_limit,
        )?;
        if self.raw_max <= self.raw_min {
            return Err(ConfigError::invalid(
                format!("{key}.raw_max"),
                self.raw_max,
                format!("more than {key}.raw_min = {}", self.raw_min),
            ));
        }
        check::above(
            &format!("{key}.raw_centre"),
            self.raw_centre,
            self.raw_min,
            self.raw_max,
        )?;
        if self.raw_centre >= self.raw_max {
            return Err(ConfigError::invalid(
                format!("{key}.raw_centre"),
                self.raw_centre,
                format!("less than {key}.raw_max = {}", self.raw_max),
            ));
        }
        check::in_range(
            &format!("{key}.dead_zone_ratio"),
            self.dead_zone_ratio,
            0.0,
            0.5,
        )
    }
}

config_section! {
/// `[input.wheel]`: a real steering wheel and pedals, read through Linux evdev
/// (`/dev/input/event*`). docs/wheel.md says how to find and calibrate one.
pub struct WheelParams in "input.wheel" |s| {
    // A Logitech G29 as the kernel's hid-logitech driver reports it: steering ABS_X
    // 0…65535 rising to the right, pedals 0…255 falling when pressed.
    /// The device: a path (`/dev/input/event5`) or a part of the device's name
    /// (`"G29"`, case-insensitive); `input --list-devices` lists them.
    device: String = "G29".into();
    /// Steering-wheel rotation from full left to full right lock, ° (900 for most wheels);
    /// raw_min … raw_max of the steering axis spans this.
    lock_to_lock_deg: f64 = 900.0, in_range(90.0, 1440.0);
    /// Forward gears the shift buttons step through (1 = single ratio: no shifting).
    gears: i32 = 1, int(1, 8);
    /// Key code (evdev, `--show-axes` prints it) that shifts up; 0 = none.
    gear_up_key: u16 = 0;
    /// Key code that shifts down; 0 = none.
    gear_down_key: u16 = 0;
    /// Key code of the driver's start button (platform soft start); 0 = none.
    start_key: u16 = 0;
    /// Key code of the park button; 0 = none.
    park_key: u16 = 0;
    /// Key code of the emergency-stop button; 0 = none.
    estop_key: u16 = 0;
    /// Key code of the fault-reset button; 0 = none.
    reset_key: u16 = 0;
    /// Key code that switches the left turn indicator on or off (no lane departure warning
    /// to the left while it is on); 0 = none.
    indicator_left_key: u16 = 0;
    /// Key code that switches the right turn indicator on or off; 0 = none.
    indicator_right_key: u16 = 0;
    /// The steering wheel (axis, calibration; `raw_centre` used).
    steering: AxisParams = AxisParams {
        axis: "ABS_X".into(),
        raw_min: 0.0,
        raw_max: 65535.0,
        raw_centre: 32767.5,
        invert: true,
        dead_zone_ratio: 0.0,
    };
    /// The throttle pedal.
    throttle: AxisParams = AxisParams::pedal("ABS_Z", 255.0, true);
    /// The brake pedal.
    brake: AxisParams = AxisParams::pedal("ABS_RZ", 255.0, true);
    /// The clutch pedal (axis "" = none).
    clutch: AxisParams = AxisParams::pedal("ABS_Y", 255.0, true);
}
}

impl WheelParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        if self.device.trim().is_empty() {
            return Err(ConfigError::invalid(
                "input.wheel.device",
                format!("{:?}", self.device),
                "a device path (/dev/input/eventN) or a part of its name",
            ));
        }
        self.steering.validate("input.wheel.steering", false)?;
        self.throttle.validate("input.wheel.throttle", false)?;
        self.brake.validate("input.wheel.brake", false)?;
        self.clutch.validate("input.wheel.clutch", true)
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
    fn force_feedback_to_a_wheel_needs_the_wheel_and_bad_haptics_keys_are_named() {
        let mut params = InputParams::default();
        params.haptics.enabled = true;
        let err = params.validate().unwrap_err();
        let text = err.to_string();
        assert_eq!(key_of(err), "input.haptics.output", "{text}");
        assert!(
            text.contains("record") && text.contains("scripted"),
            "{text}"
        );
        params.haptics.output = HapticsOutput::Record;
        params.validate().unwrap();
        params.source = InputSourceKind::Wheel;
        params.haptics.output = HapticsOutput::Wheel;
        params.validate().unwrap();
        let mut params = InputParams::default();
        params.haptics.rate_hz = 100.0;
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "input.haptics.rate_hz"
        );
        let mut params = InputParams::default();
        params.haptics.max_torque_nm = 3.0;
        let err = params.validate().unwrap_err();
        let text = err.to_string();
        assert_eq!(key_of(err), "input.haptics.max_torque_nm", "{text}");
        assert!(text.contains("2.2"), "names the device's maximum: {text}");
        let parsed = crate::Config::from_toml_str(
            "[input.haptics]\noutput = \"wheels\"\n",
            std::path::Path::new("t.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(parsed.contains("wheels"), "{parsed}");
    }

    #[test]
    fn scenarios_parse_by_name_and_an_unknown_one_is_named_with_the_known_ones() {
        #[derive(Deserialize)]
        struct Wrap {
            input: InputParams,
        }
        for scenario in Scenario::ALL {
            let text = format!("[input]\nscenario = \"{}\"\n", scenario.name());
            let parsed: Wrap = toml::from_str(&text).unwrap();
            assert_eq!(parsed.input.scenario, scenario);
            assert_eq!(Scenario::from_name(scenario.name()), Some(scenario));
        }
        let err = crate::Config::from_toml_str(
            "[input]\nscenario = \"slalom\"\n",
            std::path::Path::new("x.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("slalom") && err.contains("scenario") && err.contains("step-steer"),
            "{err}"
        );
        assert_eq!(Scenario::from_name("slalom"), None);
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
        let parsed: Wrap = toml::from_str("[input]\nsource = \"wheel\"\n").unwrap();
        assert_eq!(parsed.input.source, InputSourceKind::Wheel);
        assert!(toml::from_str::<Wrap>("[input]\nsource = \"joystick\"\n").is_err());
    }

    #[test]
    fn wheel_axes_and_calibration_are_checked_by_name() {
        let with = |edit: fn(&mut WheelParams)| {
            let mut params = InputParams::default();
            edit(&mut params.wheel);
            params.validate().map_err(key_of)
        };
        assert_eq!(with(|_| {}), Ok(()));
        let err = with(|w| w.steering.axis = "ABS_Q".into()).unwrap_err();
        assert_eq!(err, "input.wheel.steering.axis");
        // The clutch may be left unconnected, the throttle may not.
        assert_eq!(with(|w| w.clutch.axis = String::new()), Ok(()));
        let err = with(|w| w.throttle.axis = String::new()).unwrap_err();
        assert_eq!(err, "input.wheel.throttle.axis");
        let err = with(|w| w.brake.raw_max = w.brake.raw_min).unwrap_err();
        assert_eq!(err, "input.wheel.brake.raw_max");
        let err = with(|w| w.steering.raw_centre = 70_000.0).unwrap_err();
        assert_eq!(err, "input.wheel.steering.raw_centre");
        let err = with(|w| w.throttle.dead_zone_ratio = 0.6).unwrap_err();
        assert_eq!(err, "input.wheel.throttle.dead_zone_ratio");
        let err = with(|w| w.lock_to_lock_deg = f64::NAN).unwrap_err();
        assert_eq!(err, "input.wheel.lock_to_lock_deg");
        let err = with(|w| w.device = " ".into()).unwrap_err();
        assert_eq!(err, "input.wheel.device");
        assert_eq!(abs_axis_code("ABS_RZ"), Some(5));
        assert_eq!(abs_axis_name(0x10), Some("ABS_HAT0X"));
    }

    #[test]
    fn new_scenarios_are_named_and_their_keys_checked() {
        for scenario in Scenario::ALL {
            let params = InputParams {
                scenario,
                ..InputParams::default()
            };
            params.validate().unwrap();
        }
        // ISO 7401: a linear ramp is 10 % → 90 % in 0.8 of its time: 0.2 s is too slow.
        let params = InputParams {
            step_steer_ramp_s: 0.2,
            ..InputParams::default()
        };
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "input.step_steer_ramp_s"
        );
        let params = InputParams {
            circle_end_speed_km_h: 10.0,
            ..InputParams::default()
        };
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "input.circle_end_speed_km_h"
        );
        let params = InputParams {
            city_corner_radius_m: 40.0,
            ..InputParams::default()
        };
        assert_eq!(
            key_of(params.validate().unwrap_err()),
            "input.city_corner_radius_m"
        );
    }
}
