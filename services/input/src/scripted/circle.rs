//! `steady-state-circle`: on a circle, up to the start speed, then a slow speed ramp to
//! the end speed, which is then held (ISO 4138's constant-radius method).

use efds_config::InputParams;

use super::{settled_at, DriverControls, Period, ScenarioState};
use crate::course::ReferencePath;
use crate::speed::SpeedController;
use crate::steering::SteeringWheel;
use crate::track::Track;

/// Where the `steady-state-circle` is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CirclePhase {
    /// Accelerating on the circle to the start speed.
    RunUp,
    /// The slow speed ramp, started at scenario time `since_s`.
    Ramp {
        /// Scenario time the ramp started, s.
        since_s: f64,
    },
    /// At the end speed (the scenario is finished; the speed is held).
    Hold,
}

/// The circle's speed ramp and where it is.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Circle {
    start_m_s: f64,
    end_m_s: f64,
    rate_m_s2: f64,
    pub(super) phase: CirclePhase,
}

impl Circle {
    /// The scenario of `params`: the car starts on the circle, tangent to it.
    pub(super) fn scenario(params: &InputParams) -> (ScenarioState, ReferencePath) {
        (
            ScenarioState::SteadyStateCircle(Self {
                start_m_s: params.circle_start_speed_m_s(),
                end_m_s: params.circle_end_speed_m_s(),
                rate_m_s2: params.circle_speed_rate_m_s2,
                phase: CirclePhase::RunUp,
            }),
            ReferencePath::Track(Track::circle(params.circle_radius_m)),
        )
    }

    /// One period: follow the circle at the ramp's speed.
    pub(super) fn step(
        &mut self,
        period: &Period,
        controller: &mut SpeedController,
        wheel: &mut SteeringWheel,
    ) -> DriverControls {
        let steering_wheel_angle_rad = wheel.turn_towards(period.road_wheel_rad, period.dt_s);
        let set_speed_m_s = match self.phase {
            CirclePhase::RunUp => {
                if settled_at(None, controller, self.start_m_s, period).is_some() {
                    self.phase = CirclePhase::Ramp {
                        since_s: period.t_s,
                    };
                }
                self.start_m_s
            }
            CirclePhase::Ramp { since_s } => {
                let ramped_m_s = self.start_m_s + self.rate_m_s2 * (period.t_s - since_s).max(0.0);
                if ramped_m_s >= self.end_m_s {
                    self.phase = CirclePhase::Hold;
                }
                ramped_m_s.min(self.end_m_s)
            }
            CirclePhase::Hold => self.end_m_s,
        };
        DriverControls {
            steering_wheel_angle_rad,
            pedals: controller.update(set_speed_m_s, period.speed_m_s, period.dt_s),
        }
    }
}
