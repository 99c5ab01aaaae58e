//! # EFDS driver input: the pure core
//!
//! Every input period (20 ms, docs/models.md §1) the input process asks [`InputCore::step`] for a
//! [`DriverInput`], passing the scenario time and the latest [`VehicleMotion`] so that a
//! scripted driver can close the loop. The source is either
//!
//! - a scripted manoeuvre ([`ScriptedDriver`]): `double-lane-change` (ISO 3888-1, docs/models.md
//!   §4.4, repeated along x), `braking` (to 100 km/h, hold, brake to a stop, stand, repeat),
//!   `steady-state-circle` (ISO 4138, R = 40 m, slowly rising speed), `step-steer`
//!   (ISO 7401) or `city` (a square loop with turns and stop lines, [`track`]),
//!   driven by a pure-pursuit path follower ([`steering`]) and a PI speed controller
//!   ([`speed`]); or
//! - the playback of a recorded CSV file ([`CsvPlayback`]), parsed in the constructor; or
//! - a real steering wheel and pedals ([`WheelInput`]: calibration, dead zones, buttons),
//!   whose events the shell reads from evdev ([`device`]) and feeds in.
//!
//! `step` does no I/O, reads no clock, allocates nothing and cannot fail.

pub mod course;
pub mod device;
mod error;
pub mod ff_device;
pub mod force_feedback;
pub mod haptics;
pub mod lane_departure;
pub mod playback;
pub mod scripted;
pub mod speed;
pub mod steering;
pub mod track;
pub mod wheel;

#[cfg(test)]
mod tests;

use efds_config::input::InputSourceKind;
use efds_config::InputParams;
use shared_types::{buttons, DriverInput, InputSource, SampleHeader, VehicleMotion};

pub use error::InputError;
pub use lane_departure::{LaneDeparture, LaneDepartureEvent, LaneDepartureStep, LaneRoad};
pub use playback::{CsvPlayback, CsvRow};
pub use scripted::{
    BrakingPhase, CirclePhase, CityPhase, DriverControls, ScenarioKind, ScriptedDriver,
    StepSteerPhase,
};
pub use wheel::{WheelControls, WheelInput};

/// Where the driver input comes from.
// One per process, built once and never moved in the loop: boxing would only add an
// indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum DriverSource {
    /// A scripted manoeuvre with its driver model.
    Scripted(ScriptedDriver),
    /// Playback of a recording.
    Csv(CsvPlayback),
    /// A real wheel and pedals; the shell feeds its events through [`InputCore::wheel_mut`].
    Wheel(WheelInput),
}

/// The input core: a driver source plus the buttons the shell asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct InputCore {
    source: DriverSource,
    /// Buttons requested since the last step, bits of [`shared_types::buttons`].
    pending_buttons: u32,
    /// Scenario time of the previous step, s.
    last_t_s: Option<f64>,
}

impl InputCore {
    /// `csv_text` is Some(contents of params.csv_path) when params.source is csv.
    ///
    /// `vehicle_steering_ratio` is the vehicle model's steering-wheel to road-wheel ratio
    /// (1 to 50), so that the scripted driver's wheel turns the wheels it means to.
    pub fn new(
        params: &InputParams,
        vehicle_steering_ratio: f64,
        csv_text: Option<&str>,
    ) -> Result<Self, InputError> {
        params.validate()?;
        if !(vehicle_steering_ratio.is_finite() && (1.0..=50.0).contains(&vehicle_steering_ratio)) {
            return Err(InputError::SteeringRatio(vehicle_steering_ratio));
        }
        let source = match params.source {
            InputSourceKind::Scripted => {
                DriverSource::Scripted(ScriptedDriver::new(params, vehicle_steering_ratio)?)
            }
            InputSourceKind::Csv => {
                let text = csv_text.ok_or(InputError::MissingCsvText)?;
                DriverSource::Csv(CsvPlayback::from_csv_str(text)?)
            }
            InputSourceKind::Wheel => DriverSource::Wheel(WheelInput::new(&params.wheel)?),
        };
        Ok(Self {
            source,
            pending_buttons: 0,
            last_t_s: None,
        })
    }

    /// The driver source.
    pub fn source(&self) -> &DriverSource {
        &self.source
    }

    /// The lane departure warning's road for this source: the scripted driver's path, a
    /// straight lane of `lane_width_m` along the start line for playback and a real wheel.
    pub fn lane_road(&self, lane_width_m: f64) -> LaneRoad {
        match &self.source {
            DriverSource::Scripted(scripted) => LaneRoad::for_path(scripted.path(), lane_width_m),
            DriverSource::Csv(_) | DriverSource::Wheel(_) => LaneRoad::start_line(lane_width_m),
        }
    }

    /// The wheel mapping, to feed device events into (`None` unless the source is a wheel).
    pub fn wheel_mut(&mut self) -> Option<&mut WheelInput> {
        match &mut self.source {
            DriverSource::Wheel(wheel) => Some(wheel),
            DriverSource::Scripted(_) | DriverSource::Csv(_) => None,
        }
    }

    /// Ask for a platform start: [`buttons::START`] is set in the next output (once).
    pub fn request_start(&mut self) {
        self.pending_buttons |= buttons::START;
    }

    /// Ask for parking: [`buttons::PARK`] is set in the next output (once).
    pub fn request_park(&mut self) {
        self.pending_buttons |= buttons::PARK;
    }

    /// Ask for an emergency stop: [`buttons::ESTOP`] is set in the next output (once).
    pub fn request_estop(&mut self) {
        self.pending_buttons |= buttons::ESTOP;
    }

    /// Ask for a fault reset: [`buttons::RESET`] is set in the next output (once).
    pub fn request_reset(&mut self) {
        self.pending_buttons |= buttons::RESET;
    }

    /// One input period at scenario time t_s (the shell passes k × period),
    /// with the latest vehicle motion if any (None before the vehicle runs).
    ///
    /// The header carries the tick and origin time of that vehicle motion (0 before the
    /// first); the shell sets the sequence number and the publish time. A vehicle sample
    /// with a non-finite position, heading or speed is treated as no sample.
    pub fn step(&mut self, t_s: f64, vehicle: Option<&VehicleMotion>) -> DriverInput {
        let t_s = if t_s.is_finite() {
            t_s
        } else {
            self.last_t_s.unwrap_or(0.0)
        };
        let dt_s = match self.last_t_s {
            Some(previous_s) if t_s > previous_s => t_s - previous_s,
            _ => 0.0,
        };
        self.last_t_s = Some(t_s);
        let motion = vehicle.filter(|motion| motion_is_usable(motion));
        let (tick, t_origin_ns) = vehicle.map_or((0, 0), |motion| {
            (motion.header.tick, motion.header.t_origin_ns)
        });
        let requested = core::mem::take(&mut self.pending_buttons);
        let mut input = DriverInput {
            header: SampleHeader::for_sample::<DriverInput>(tick, t_origin_ns),
            t_input_s: t_s,
            clutch_ratio: 0.0,
            gear: 1,
            buttons: requested,
            ..DriverInput::default()
        };
        match &mut self.source {
            DriverSource::Scripted(driver) => {
                let controls = driver.step(t_s, dt_s, motion);
                input.steering_wheel_angle_rad = controls.steering_wheel_angle_rad;
                input.throttle_ratio = controls.pedals.throttle_ratio;
                input.brake_ratio = controls.pedals.brake_ratio;
                input.source = InputSource::Scripted.code();
                input.finished = u32::from(driver.finished());
            }
            DriverSource::Csv(playback) => {
                let (row, finished) = playback.sample(t_s);
                input.steering_wheel_angle_rad = row.steering_wheel_angle_rad;
                input.throttle_ratio = row.throttle_ratio;
                input.brake_ratio = row.brake_ratio;
                input.clutch_ratio = row.clutch_ratio;
                input.gear = row.gear;
                // A recording's START and RESET are history, not the operator's intent
                // now: only its e-stop and park (the safe direction) are passed on, so a
                // played-back file never starts motion by itself.
                input.buttons |= row.buttons & (buttons::ESTOP | buttons::PARK);
                input.source = InputSource::CsvPlayback.code();
                input.finished = u32::from(finished);
            }
            DriverSource::Wheel(wheel) => {
                let controls = wheel.controls();
                input.steering_wheel_angle_rad = controls.steering_wheel_angle_rad;
                input.throttle_ratio = controls.throttle_ratio;
                input.brake_ratio = controls.brake_ratio;
                input.clutch_ratio = controls.clutch_ratio;
                input.gear = controls.gear;
                input.buttons |= controls.buttons;
                input.source = InputSource::Device.code();
            }
        }
        input
    }
}

fn motion_is_usable(motion: &VehicleMotion) -> bool {
    motion
        .position_world_m
        .iter()
        .all(|value| value.is_finite())
        && motion.yaw_rad.is_finite()
        && motion.speed_m_s.is_finite()
}
