//! Scripted manoeuvres: a scenario (what to do) driven by a driver model (how: pure
//! pursuit on a reference path, PI on speed).
//!
//! One file per scenario, each with its plan, its phases and its step: a new scenario is a
//! variant of [`ScenarioKind`] (the config's `Scenario`, with its config name), a module
//! here and an arm in [`ScriptedDriver::new`] and in the private `ScenarioState`'s
//! dispatch; the path follower, the steering wheel and the speed controller are shared.

mod braking;
mod circle;
mod city;
mod lane_change;
mod step_steer;

use efds_config::InputParams;
use shared_types::VehicleMotion;

pub use braking::BrakingPhase;
pub use circle::CirclePhase;
pub use city::CityPhase;
pub use step_steer::StepSteerPhase;

use crate::course::ReferencePath;
use crate::speed::{Pedals, SpeedController};
use crate::steering::{PurePursuit, SteeringWheel, VehiclePose};
use crate::InputError;

/// Below this speed the vehicle is standing still, m/s (as [`VehicleMotion::standstill`]).
const STANDSTILL_SPEED_M_S: f64 = 0.1;

/// The speed is "at" the set speed within this fraction of it.
const SETTLED_BAND_RATIO: f64 = 0.01;

/// Brake pedal of a scripted stop at a line or after a manoeuvre, and while standing.
const STOP_BRAKE_RATIO: f64 = 0.3;

/// The scripted scenarios: the config's [`efds_config::input::Scenario`], one type for
/// the name in the file and the manoeuvre driven here.
pub use efds_config::input::Scenario as ScenarioKind;

/// What every scenario's step sees of one input period.
#[derive(Debug, Clone, Copy)]
struct Period {
    /// Scenario time, s.
    t_s: f64,
    /// Since the previous period, s (0 on the first).
    dt_s: f64,
    /// The vehicle's speed, m/s.
    speed_m_s: f64,
    /// The vehicle stands still.
    standstill: bool,
    /// The vehicle's position in the world, m (x, y).
    position_m: [f64; 2],
    /// The road-wheel angle the path follower wants, rad.
    road_wheel_rad: f64,
}

/// When the speed first settled at `set_m_s`: `previous` if it already had, else now if
/// the controller's reference has arrived there and the speed is within
/// [`SETTLED_BAND_RATIO`] of it.
fn settled_at(
    previous: Option<f64>,
    controller: &SpeedController,
    set_m_s: f64,
    period: &Period,
) -> Option<f64> {
    previous.or_else(|| {
        let reference_arrived = controller.reference_m_s() == Some(set_m_s);
        let at_speed = (period.speed_m_s - set_m_s).abs() <= SETTLED_BAND_RATIO * set_m_s;
        (reference_arrived && at_speed).then_some(period.t_s)
    })
}

/// Each scenario's plan and where it is.
#[derive(Debug, Clone, PartialEq)]
enum ScenarioState {
    DoubleLaneChange(lane_change::LaneChange),
    Braking(braking::Braking),
    SteadyStateCircle(circle::Circle),
    StepSteer(step_steer::StepSteer),
    City(city::City),
}

/// What the scripted driver does in one input period.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriverControls {
    /// Steering-wheel angle, rad, positive left.
    pub steering_wheel_angle_rad: f64,
    /// The pedals.
    pub pedals: Pedals,
}

/// A scripted scenario with its path-following driver.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptedDriver {
    kind: ScenarioKind,
    scenario: ScenarioState,
    path: ReferencePath,
    pursuit: PurePursuit,
    wheel: SteeringWheel,
    speed: SpeedController,
}

impl ScriptedDriver {
    /// The scenario `params.scenario`; `steering_ratio` is the vehicle's (wheel / road wheel).
    pub fn new(params: &InputParams, steering_ratio: f64) -> Result<Self, InputError> {
        let kind = params.scenario;
        let (scenario, path) = match kind {
            ScenarioKind::DoubleLaneChange => lane_change::LaneChange::scenario(params),
            ScenarioKind::Braking => braking::Braking::scenario(params),
            ScenarioKind::SteadyStateCircle => circle::Circle::scenario(params),
            ScenarioKind::StepSteer => step_steer::StepSteer::scenario(params),
            ScenarioKind::City => city::City::scenario(params),
        };
        Ok(Self {
            kind,
            scenario,
            path,
            pursuit: PurePursuit {
                wheelbase_m: params.driver_wheelbase_m,
                preview_time_s: params.preview_time_s,
                min_preview_m: params.min_preview_m,
                yaw_rate_gain: params.yaw_rate_gain,
            },
            wheel: SteeringWheel::new(
                steering_ratio,
                params.max_steering_wheel_angle_rad(),
                params.steering_wheel_rate_limit_rad_s(),
            ),
            speed: SpeedController::new(
                params.speed_kp_s_per_m,
                params.speed_ki_per_m,
                params.reference_acceleration_m_s2,
            ),
        })
    }

    /// The scenario.
    pub fn kind(&self) -> ScenarioKind {
        self.kind
    }

    /// The path the driver follows.
    pub fn path(&self) -> &ReferencePath {
        &self.path
    }

    /// Whether a non-repeating scenario has reached its end: the steady-state circle once
    /// its speed ramp has ended (the end speed is then held), the step steer once the car
    /// stands still after it. The repeating scenarios never finish.
    pub fn finished(&self) -> bool {
        match &self.scenario {
            ScenarioState::SteadyStateCircle(circle) => circle.phase == CirclePhase::Hold,
            ScenarioState::StepSteer(step) => step.phase == StepSteerPhase::Done,
            ScenarioState::DoubleLaneChange(_)
            | ScenarioState::Braking(_)
            | ScenarioState::City(_) => false,
        }
    }

    /// The phase of the `braking` cycle (`None` for other scenarios).
    pub fn braking_phase(&self) -> Option<BrakingPhase> {
        match &self.scenario {
            ScenarioState::Braking(braking) => Some(braking.phase),
            _ => None,
        }
    }

    /// The phase of the `steady-state-circle` (`None` for other scenarios).
    pub fn circle_phase(&self) -> Option<CirclePhase> {
        match &self.scenario {
            ScenarioState::SteadyStateCircle(circle) => Some(circle.phase),
            _ => None,
        }
    }

    /// The phase of the `step-steer` (`None` for other scenarios).
    pub fn step_steer_phase(&self) -> Option<StepSteerPhase> {
        match &self.scenario {
            ScenarioState::StepSteer(step) => Some(step.phase),
            _ => None,
        }
    }

    /// The `city` loop's phase, laps completed and stops made (`None` for others).
    pub fn city_progress(&self) -> Option<(CityPhase, u64, u64)> {
        match &self.scenario {
            ScenarioState::City(city) => Some((city.phase, city.laps, city.stops_done)),
            _ => None,
        }
    }

    /// The `city` loop's stop lines as track distances, m (`None` for others).
    pub fn city_stop_lines_m(&self) -> Option<[f64; 2]> {
        match &self.scenario {
            ScenarioState::City(city) => Some(city.stop_lines_m()),
            _ => None,
        }
    }

    /// One input period: scenario time `t_s` (s), `dt_s` since the previous period (s, 0 on
    /// the first), the latest vehicle motion (`None`: no vehicle yet, or its sample was not
    /// finite). Without a vehicle the driver holds the wheel and releases the pedals.
    pub fn step(&mut self, t_s: f64, dt_s: f64, vehicle: Option<&VehicleMotion>) -> DriverControls {
        let Some(motion) = vehicle else {
            return DriverControls {
                steering_wheel_angle_rad: self.wheel.angle_rad(),
                pedals: Pedals::RELEASED,
            };
        };
        let pose = VehiclePose {
            x_m: motion.position_world_m[0],
            y_m: motion.position_world_m[1],
            yaw_rad: motion.yaw_rad,
            speed_m_s: motion.speed_m_s,
            yaw_rate_rad_s: Some(motion.angular_velocity_rad_s[2]),
        };
        let period = Period {
            t_s,
            dt_s,
            speed_m_s: motion.speed_m_s,
            standstill: motion.standstill != 0 || motion.speed_m_s.abs() < STANDSTILL_SPEED_M_S,
            position_m: [pose.x_m, pose.y_m],
            road_wheel_rad: self.pursuit.road_wheel_angle_rad(&self.path, &pose),
        };
        let (speed, wheel) = (&mut self.speed, &mut self.wheel);
        match &mut self.scenario {
            ScenarioState::DoubleLaneChange(lane_change) => lane_change.step(&period, speed, wheel),
            ScenarioState::Braking(braking) => braking.step(&period, speed, wheel),
            ScenarioState::SteadyStateCircle(circle) => circle.step(&period, speed, wheel),
            ScenarioState::StepSteer(step) => step.step(&period, speed, wheel),
            ScenarioState::City(city) => city.step(&period, &self.path, speed, wheel),
        }
    }
}
