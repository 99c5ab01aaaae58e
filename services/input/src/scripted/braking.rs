//! `braking`: accelerate to the speed, hold it, brake at the configured brake ratio to a
//! standstill, stand, and again (repeating).

use efds_config::InputParams;

use super::{settled_at, DriverControls, Period, ScenarioState};
use crate::course::ReferencePath;
use crate::speed::{Pedals, SpeedController};
use crate::steering::SteeringWheel;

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

/// The braking cycle's plan and where it is.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Braking {
    speed_m_s: f64,
    hold_s: f64,
    brake_ratio: f64,
    standstill_s: f64,
    pub(super) phase: BrakingPhase,
}

impl Braking {
    /// The scenario of `params`, with light lane keeping on the line the vehicle starts on.
    pub(super) fn scenario(params: &InputParams) -> (ScenarioState, ReferencePath) {
        (
            ScenarioState::Braking(Self {
                speed_m_s: params.braking_speed_m_s(),
                hold_s: params.braking_hold_s,
                brake_ratio: params.braking_brake_ratio,
                standstill_s: params.braking_standstill_s,
                phase: BrakingPhase::Cruise { settled_at_s: None },
            }),
            ReferencePath::Straight { lateral_m: 0.0 },
        )
    }

    /// One period: the wheel keeps the lane, the pedals follow the cycle.
    pub(super) fn step(
        &mut self,
        period: &Period,
        controller: &mut SpeedController,
        wheel: &mut SteeringWheel,
    ) -> DriverControls {
        let steering_wheel_angle_rad = wheel.turn_towards(period.road_wheel_rad, period.dt_s);
        let (phase, pedals) = self.next(period, controller);
        self.phase = phase;
        DriverControls {
            steering_wheel_angle_rad,
            pedals,
        }
    }

    /// The next phase and the pedals.
    fn next(&self, period: &Period, controller: &mut SpeedController) -> (BrakingPhase, Pedals) {
        let (t_s, dt_s, speed_m_s) = (period.t_s, period.dt_s, period.speed_m_s);
        match self.phase {
            BrakingPhase::Cruise { settled_at_s } => {
                let settled_at_s = settled_at(settled_at_s, controller, self.speed_m_s, period);
                match settled_at_s {
                    Some(since_s) if t_s - since_s >= self.hold_s => {
                        controller.reset();
                        (BrakingPhase::Brake, Pedals::brake(self.brake_ratio))
                    }
                    _ => (
                        BrakingPhase::Cruise { settled_at_s },
                        controller.update(self.speed_m_s, speed_m_s, dt_s),
                    ),
                }
            }
            BrakingPhase::Brake if period.standstill => (
                BrakingPhase::Standstill { since_s: t_s },
                Pedals::brake(self.brake_ratio),
            ),
            BrakingPhase::Brake => (BrakingPhase::Brake, Pedals::brake(self.brake_ratio)),
            BrakingPhase::Standstill { since_s } if t_s - since_s >= self.standstill_s => {
                controller.reset();
                (
                    BrakingPhase::Cruise { settled_at_s: None },
                    controller.update(self.speed_m_s, speed_m_s, dt_s),
                )
            }
            BrakingPhase::Standstill { since_s } => (
                BrakingPhase::Standstill { since_s },
                Pedals::brake(self.brake_ratio),
            ),
        }
    }
}
