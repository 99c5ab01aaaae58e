//! `step-steer`: straight ahead to the test speed, then an open-loop steering ramp and hold
//! with the throttle frozen (ISO 7401), then the wheel back and a stop: finished.

use efds_config::InputParams;

use super::{settled_at, DriverControls, Period, ScenarioState, STOP_BRAKE_RATIO};
use crate::course::ReferencePath;
use crate::speed::{Pedals, SpeedController};
use crate::steering::SteeringWheel;

/// Where the `step-steer` is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepSteerPhase {
    /// Straight ahead to the test speed; `settled_at_s` as in
    /// [`super::BrakingPhase::Cruise`].
    Approach {
        /// Scenario time of arrival at the speed, s.
        settled_at_s: Option<f64>,
    },
    /// The steering ramp and hold since `since_s`, with the throttle held at `throttle`.
    Steer {
        /// Scenario time the ramp started, s.
        since_s: f64,
        /// The throttle held through the step.
        throttle_ratio: f64,
    },
    /// Wheel back to centre, braking to a stop.
    Stop,
    /// Standing still: finished.
    Done,
}

/// The step steer's plan and where it is.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct StepSteer {
    speed_m_s: f64,
    hold_s: f64,
    wheel_angle_rad: f64,
    ramp_s: f64,
    duration_s: f64,
    pub(super) phase: StepSteerPhase,
}

impl StepSteer {
    /// The scenario of `params`, on a straight line.
    pub(super) fn scenario(params: &InputParams) -> (ScenarioState, ReferencePath) {
        (
            ScenarioState::StepSteer(Self {
                speed_m_s: params.step_steer_speed_m_s(),
                hold_s: params.step_steer_hold_s,
                wheel_angle_rad: params.step_steer_wheel_angle_deg.to_radians(),
                ramp_s: params.step_steer_ramp_s,
                duration_s: params.step_steer_duration_s,
                phase: StepSteerPhase::Approach { settled_at_s: None },
            }),
            ReferencePath::Straight { lateral_m: 0.0 },
        )
    }

    /// One period: before the step the driver keeps the lane and the speed; during it the
    /// wheel follows the open-loop ramp and the throttle is frozen; after it the wheel
    /// returns at the rate limit and the car brakes to a stop.
    pub(super) fn step(
        &mut self,
        period: &Period,
        controller: &mut SpeedController,
        wheel: &mut SteeringWheel,
    ) -> DriverControls {
        let (t_s, dt_s) = (period.t_s, period.dt_s);
        match self.phase {
            StepSteerPhase::Approach { settled_at_s } => {
                let settled_at_s = settled_at(settled_at_s, controller, self.speed_m_s, period);
                let steering_wheel_angle_rad = wheel.turn_towards(period.road_wheel_rad, dt_s);
                let pedals = controller.update(self.speed_m_s, period.speed_m_s, dt_s);
                self.phase = match settled_at_s {
                    Some(since_s) if t_s - since_s >= self.hold_s => StepSteerPhase::Steer {
                        since_s: t_s,
                        throttle_ratio: pedals.throttle_ratio,
                    },
                    _ => StepSteerPhase::Approach { settled_at_s },
                };
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals,
                }
            }
            StepSteerPhase::Steer {
                since_s,
                throttle_ratio,
            } => {
                let elapsed_s = (t_s - since_s).max(0.0);
                let fraction = (elapsed_s / self.ramp_s).min(1.0);
                let steering_wheel_angle_rad = wheel.set_angle_rad(self.wheel_angle_rad * fraction);
                if elapsed_s >= self.ramp_s + self.duration_s {
                    controller.reset();
                    self.phase = StepSteerPhase::Stop;
                }
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals: Pedals {
                        throttle_ratio,
                        brake_ratio: 0.0,
                    },
                }
            }
            StepSteerPhase::Stop | StepSteerPhase::Done => {
                let steering_wheel_angle_rad = wheel.turn_towards(0.0, dt_s);
                self.phase = if period.standstill {
                    StepSteerPhase::Done
                } else {
                    StepSteerPhase::Stop
                };
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals: Pedals::brake(STOP_BRAKE_RATIO),
                }
            }
        }
    }
}
