//! `double-lane-change`: the ISO 3888-1 course, driven again and again at the set speed.

use efds_config::InputParams;

use super::{DriverControls, Period, ScenarioState};
use crate::course::{DoubleLaneChangeCourse, ReferencePath};
use crate::speed::SpeedController;
use crate::steering::SteeringWheel;

/// The lane change's set speed.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LaneChange {
    set_speed_m_s: f64,
}

impl LaneChange {
    /// The scenario of `params`: the course repeated with its run-up and recovery.
    pub(super) fn scenario(params: &InputParams) -> (ScenarioState, ReferencePath) {
        (
            ScenarioState::DoubleLaneChange(Self {
                set_speed_m_s: params.lane_change_speed_m_s(),
            }),
            ReferencePath::repeated_course(
                DoubleLaneChangeCourse::new(params.vehicle_width_m, params.path_offset_at_cones_m),
                params.run_up_m,
                params.recovery_m,
            ),
        )
    }

    /// One period: follow the course at the set speed.
    pub(super) fn step(
        &self,
        period: &Period,
        controller: &mut SpeedController,
        wheel: &mut SteeringWheel,
    ) -> DriverControls {
        DriverControls {
            steering_wheel_angle_rad: wheel.turn_towards(period.road_wheel_rad, period.dt_s),
            pedals: controller.update(self.set_speed_m_s, period.speed_m_s, period.dt_s),
        }
    }
}
