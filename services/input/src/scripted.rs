//! Scripted manoeuvres: a scenario (what to do) driven by a driver model (how: pure
//! pursuit on a reference path, PI on speed).
//!
//! A new scenario is a variant of [`ScenarioKind`] (with its config name in
//! `efds_config::input::SCENARIO_NAMES`) and of the private `Scenario` state, and an arm in
//! [`ScriptedDriver::step`]; the path follower, the steering wheel and the speed controller
//! are shared.

use efds_config::InputParams;
use shared_types::VehicleMotion;

use crate::course::{DoubleLaneChangeCourse, ReferencePath};
use crate::speed::{Pedals, SpeedController};
use crate::steering::{PurePursuit, SteeringWheel, VehiclePose};
use crate::InputError;

/// Below this speed the vehicle is standing still, m/s (as [`VehicleMotion::standstill`]).
const STANDSTILL_SPEED_M_S: f64 = 0.1;

/// The speed is "at" the set speed within this fraction of it.
const SETTLED_BAND_RATIO: f64 = 0.01;

/// The scripted scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioKind {
    /// ISO 3888-1 double lane change at the set speed, after a run-up, repeated.
    DoubleLaneChange,
    /// Accelerate, hold the speed, brake to a stop, stand still, repeated.
    Braking,
}

impl ScenarioKind {
    /// Every scenario, in the order of [`crate::scenario_names`].
    pub const ALL: &'static [ScenarioKind] =
        &[ScenarioKind::DoubleLaneChange, ScenarioKind::Braking];

    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::DoubleLaneChange => "double-lane-change",
            ScenarioKind::Braking => "braking",
        }
    }

    /// The scenario of a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|kind| kind.name() == name)
    }

    /// Whether the scenario starts again after its end (and so never finishes).
    pub fn repeats(self) -> bool {
        match self {
            ScenarioKind::DoubleLaneChange | ScenarioKind::Braking => true,
        }
    }
}

/// Where the `braking` cycle is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BrakingPhase {
    /// Accelerating to and holding the speed; `settled_at_s` is the scenario time at which
    /// the speed first came within 1 % of it.
    Cruise {
        /// Scenario time of arrival at the speed, s.
        settled_at_s: Option<f64>,
    },
    /// Braking at the configured brake ratio until standstill.
    Brake,
    /// Standing still on the brake since `since_s` (scenario time, s).
    Standstill {
        /// Scenario time the vehicle stopped, s.
        since_s: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
enum Scenario {
    DoubleLaneChange {
        set_speed_m_s: f64,
    },
    Braking {
        speed_m_s: f64,
        hold_s: f64,
        brake_ratio: f64,
        standstill_s: f64,
        phase: BrakingPhase,
    },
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
    scenario: Scenario,
    path: ReferencePath,
    pursuit: PurePursuit,
    wheel: SteeringWheel,
    speed: SpeedController,
}

impl ScriptedDriver {
    /// The scenario `params.scenario`; `steering_ratio` is the vehicle's (wheel / road wheel).
    pub fn new(params: &InputParams, steering_ratio: f64) -> Result<Self, InputError> {
        let kind = ScenarioKind::from_name(&params.scenario).ok_or_else(|| {
            InputError::UnknownScenario {
                name: params.scenario.clone(),
                known: crate::scenario_names().join(", "),
            }
        })?;
        let (scenario, path) = match kind {
            ScenarioKind::DoubleLaneChange => (
                Scenario::DoubleLaneChange {
                    set_speed_m_s: params.lane_change_speed_m_s(),
                },
                ReferencePath::repeated_course(
                    DoubleLaneChangeCourse::new(
                        params.vehicle_width_m,
                        params.path_offset_at_cones_m,
                    ),
                    params.run_up_m,
                    params.recovery_m,
                ),
            ),
            ScenarioKind::Braking => (
                Scenario::Braking {
                    speed_m_s: params.braking_speed_m_s(),
                    hold_s: params.braking_hold_s,
                    brake_ratio: params.braking_brake_ratio,
                    standstill_s: params.braking_standstill_s,
                    phase: BrakingPhase::Cruise { settled_at_s: None },
                },
                // Light lane keeping on the line the vehicle starts on.
                ReferencePath::Straight { lateral_m: 0.0 },
            ),
        };
        Ok(Self {
            kind,
            scenario,
            path,
            pursuit: PurePursuit {
                wheelbase_m: params.driver_wheelbase_m,
                preview_time_s: params.preview_time_s,
                min_preview_m: params.min_preview_m,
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

    /// Whether a non-repeating scenario has reached its end. Both scenarios of this version
    /// repeat for as long as the pipeline runs, so they never finish.
    pub fn finished(&self) -> bool {
        match &self.scenario {
            Scenario::DoubleLaneChange { .. } | Scenario::Braking { .. } => false,
        }
    }

    /// The phase of the `braking` cycle (`None` for other scenarios).
    pub fn braking_phase(&self) -> Option<BrakingPhase> {
        match &self.scenario {
            Scenario::Braking { phase, .. } => Some(*phase),
            Scenario::DoubleLaneChange { .. } => None,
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
        };
        let road_wheel_rad = self.pursuit.road_wheel_angle_rad(&self.path, &pose);
        let steering_wheel_angle_rad = self.wheel.turn_towards(road_wheel_rad, dt_s);
        let standstill = motion.standstill != 0 || motion.speed_m_s.abs() < STANDSTILL_SPEED_M_S;
        let pedals = match &mut self.scenario {
            Scenario::DoubleLaneChange { set_speed_m_s } => {
                self.speed.update(*set_speed_m_s, motion.speed_m_s, dt_s)
            }
            Scenario::Braking {
                speed_m_s,
                hold_s,
                brake_ratio,
                standstill_s,
                phase,
            } => {
                let (next_phase, pedals) = braking_step(
                    *phase,
                    BrakingPlan {
                        speed_m_s: *speed_m_s,
                        hold_s: *hold_s,
                        brake_ratio: *brake_ratio,
                        standstill_s: *standstill_s,
                    },
                    t_s,
                    dt_s,
                    motion.speed_m_s,
                    standstill,
                    &mut self.speed,
                );
                *phase = next_phase;
                pedals
            }
        };
        DriverControls {
            steering_wheel_angle_rad,
            pedals,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct BrakingPlan {
    speed_m_s: f64,
    hold_s: f64,
    brake_ratio: f64,
    standstill_s: f64,
}

/// One period of the braking cycle: the next phase and the pedals.
fn braking_step(
    phase: BrakingPhase,
    plan: BrakingPlan,
    t_s: f64,
    dt_s: f64,
    speed_m_s: f64,
    standstill: bool,
    controller: &mut SpeedController,
) -> (BrakingPhase, Pedals) {
    match phase {
        BrakingPhase::Cruise { settled_at_s } => {
            let settled_at_s = settled_at_s.or_else(|| {
                let reference_arrived = controller.reference_m_s() == Some(plan.speed_m_s);
                let at_speed =
                    (speed_m_s - plan.speed_m_s).abs() <= SETTLED_BAND_RATIO * plan.speed_m_s;
                (reference_arrived && at_speed).then_some(t_s)
            });
            match settled_at_s {
                Some(since_s) if t_s - since_s >= plan.hold_s => {
                    controller.reset();
                    (BrakingPhase::Brake, Pedals::brake(plan.brake_ratio))
                }
                _ => (
                    BrakingPhase::Cruise { settled_at_s },
                    controller.update(plan.speed_m_s, speed_m_s, dt_s),
                ),
            }
        }
        BrakingPhase::Brake if standstill => (
            BrakingPhase::Standstill { since_s: t_s },
            Pedals::brake(plan.brake_ratio),
        ),
        BrakingPhase::Brake => (BrakingPhase::Brake, Pedals::brake(plan.brake_ratio)),
        BrakingPhase::Standstill { since_s } if t_s - since_s >= plan.standstill_s => {
            controller.reset();
            (
                BrakingPhase::Cruise { settled_at_s: None },
                controller.update(plan.speed_m_s, speed_m_s, dt_s),
            )
        }
        BrakingPhase::Standstill { since_s } => (
            BrakingPhase::Standstill { since_s },
            Pedals::brake(plan.brake_ratio),
        ),
    }
}
