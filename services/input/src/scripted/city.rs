//! `city`: laps of a square block with rounded corners, slowing for every corner and
//! stopping at two stop lines (repeating).

use efds_config::InputParams;

use super::{DriverControls, Period, ScenarioState, STOP_BRAKE_RATIO};
use crate::course::ReferencePath;
use crate::speed::{Pedals, SpeedController};
use crate::steering::SteeringWheel;
use crate::track::Track;

/// The city driver brakes to a stop once the stop line is this close ahead (or passed), m.
const STOP_LINE_REACHED_M: f64 = 0.5;

/// Where the `city` loop is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CityPhase {
    /// Driving to the speed plan, towards stop line `next_stop`.
    Drive,
    /// At stop line `next_stop`: braking to standstill.
    Stopping,
    /// Standing at stop line `next_stop` since `since_s`.
    Standing {
        /// Scenario time the car stopped, s.
        since_s: f64,
    },
}

/// The city driver's plan.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CityPlan {
    cruise_m_s: f64,
    corner_m_s: f64,
    deceleration_m_s2: f64,
    stop_s: f64,
    /// Track distances of the stop lines, m.
    stop_lines_m: [f64; 2],
    /// How long the driver looks away on the straights without a stop line, s (0: never).
    distraction_s: f64,
    /// The steering-wheel angle the hands are off by meanwhile, rad.
    distraction_offset_rad: f64,
}

/// The straights (segment indices) without a stop line, where the driver looks away, and
/// which way the hands drift on each (+1 left).
const DISTRACTION_SEGMENTS: [(usize, f64); 2] = [(0, 1.0), (4, -1.0)];

/// The driver looks away once the speed is this share of the cruising speed.
const DISTRACTION_SPEED_RATIO: f64 = 0.9;

/// A driver looking away.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Distraction {
    /// Until this scenario time, s.
    until_s: f64,
    /// The steering-wheel angle held meanwhile, rad.
    held_rad: f64,
}

/// The city loop's plan and where it is.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct City {
    plan: CityPlan,
    pub(super) phase: CityPhase,
    next_stop: usize,
    /// Track distance at the previous step, m (for counting laps).
    last_s_m: Option<f64>,
    pub(super) laps: u64,
    pub(super) stops_done: u64,
    distraction: Option<Distraction>,
    /// The segment the driver last looked away on (once per pass).
    distracted_on: Option<usize>,
}

impl City {
    /// The scenario of `params`: stop lines in the middle of straights 2 and 4
    /// (segments 2 and 6).
    pub(super) fn scenario(params: &InputParams) -> (ScenarioState, ReferencePath) {
        let track = Track::square_loop(params.city_block_m, params.city_corner_radius_m);
        let half_straight_m = 0.5 * track.segments()[0].length_m;
        let stop_lines_m = [
            track.segment_start_m(2) + half_straight_m,
            track.segment_start_m(6) + half_straight_m,
        ];
        (
            ScenarioState::City(Self {
                plan: CityPlan {
                    cruise_m_s: params.city_speed_m_s(),
                    corner_m_s: params.city_corner_speed_m_s(),
                    deceleration_m_s2: params.city_deceleration_m_s2,
                    stop_s: params.city_stop_s,
                    stop_lines_m,
                    distraction_s: params.city_distraction_s,
                    distraction_offset_rad: params.city_distraction_steering_deg.to_radians(),
                },
                phase: CityPhase::Drive,
                next_stop: 0,
                last_s_m: None,
                laps: 0,
                stops_done: 0,
                distraction: None,
                distracted_on: None,
            }),
            ReferencePath::Track(track),
        )
    }

    /// The driver's steering this period: the path follower's, or while looking away the
    /// angle held since (the rate limit applies to both).
    fn steer(
        &mut self,
        track: &Track,
        s_m: f64,
        period: &Period,
        wheel: &mut SteeringWheel,
    ) -> f64 {
        let plan = self.plan;
        let segment = (0..track.segments().len())
            .rev()
            .find(|&index| track.segment_start_m(index) <= s_m);
        if self.distracted_on.is_some() && self.distracted_on != segment {
            self.distracted_on = None;
        }
        if let Some(distraction) = self.distraction {
            if period.t_s < distraction.until_s {
                return wheel.turn_to_wheel_angle(distraction.held_rad, period.dt_s);
            }
            self.distraction = None;
        }
        let drift = DISTRACTION_SEGMENTS
            .iter()
            .find(|(index, _)| Some(*index) == segment)
            .map(|(_, side)| *side);
        if let Some(side) = drift {
            if plan.distraction_s > 0.0
                && self.phase == CityPhase::Drive
                && self.distracted_on.is_none()
                && period.speed_m_s >= DISTRACTION_SPEED_RATIO * plan.cruise_m_s
            {
                self.distracted_on = segment;
                self.distraction = Some(Distraction {
                    until_s: period.t_s + plan.distraction_s,
                    held_rad: wheel.angle_rad() + side * plan.distraction_offset_rad,
                });
            }
        }
        wheel.turn_towards(period.road_wheel_rad, period.dt_s)
    }

    /// The stop lines as track distances, m.
    pub(super) fn stop_lines_m(&self) -> [f64; 2] {
        self.plan.stop_lines_m
    }

    /// One period on `path` (the loop's track).
    pub(super) fn step(
        &mut self,
        period: &Period,
        path: &ReferencePath,
        controller: &mut SpeedController,
        wheel: &mut SteeringWheel,
    ) -> DriverControls {
        let (t_s, dt_s, speed_m_s) = (period.t_s, period.dt_s, period.speed_m_s);
        let ReferencePath::Track(track) = path else {
            return DriverControls {
                steering_wheel_angle_rad: wheel.turn_towards(period.road_wheel_rad, dt_s),
                pedals: Pedals::brake(STOP_BRAKE_RATIO),
            };
        };
        let s_m = track.position_of(period.position_m).s_m;
        let steering_wheel_angle_rad = self.steer(track, s_m, period, wheel);
        let length_m = track.length_m();
        if let Some(previous_m) = self.last_s_m {
            // Crossing the start line forwards: from the last quarter to the first.
            if previous_m > 0.75 * length_m && s_m < 0.25 * length_m {
                self.laps += 1;
            }
        }
        self.last_s_m = Some(s_m);
        let plan = self.plan;
        let stop_line_m = plan.stop_lines_m[self.next_stop % plan.stop_lines_m.len()];
        // Signed distance to the stop line along the track: negative once passed (up to a
        // quarter of the track; the two lines are half a track apart).
        let to_stop_m =
            (stop_line_m - s_m + 0.25 * length_m).rem_euclid(length_m) - 0.25 * length_m;
        let pedals = match self.phase {
            CityPhase::Drive if to_stop_m <= STOP_LINE_REACHED_M => {
                self.phase = CityPhase::Stopping;
                Pedals::brake(STOP_BRAKE_RATIO)
            }
            CityPhase::Drive => {
                let set_speed_m_s = set_speed_m_s(track, &plan, s_m, to_stop_m);
                controller.update(set_speed_m_s, speed_m_s, dt_s)
            }
            CityPhase::Stopping => {
                if period.standstill {
                    self.phase = CityPhase::Standing { since_s: t_s };
                }
                Pedals::brake(STOP_BRAKE_RATIO)
            }
            CityPhase::Standing { since_s } if t_s - since_s >= plan.stop_s => {
                self.phase = CityPhase::Drive;
                self.next_stop = (self.next_stop + 1) % plan.stop_lines_m.len();
                self.stops_done += 1;
                controller.reset();
                controller.update(plan.cruise_m_s, speed_m_s, dt_s)
            }
            CityPhase::Standing { .. } => Pedals::brake(STOP_BRAKE_RATIO),
        };
        DriverControls {
            steering_wheel_angle_rad,
            pedals,
        }
    }
}

/// The city driver's set speed at track distance `s_m`, `to_stop_m` before the next stop
/// line: the cruising speed, capped so that braking at the planned deceleration reaches
/// the corner speed at the start of every turn ahead and 0 at the stop line
/// (`v = √(v_end² + 2·a·d)`), and the corner speed in a turn.
fn set_speed_m_s(track: &Track, plan: &CityPlan, s_m: f64, to_stop_m: f64) -> f64 {
    let length_m = track.length_m();
    let a_m_s2 = plan.deceleration_m_s2;
    let mut set_m_s = plan.cruise_m_s;
    for (index, segment) in track.segments().iter().enumerate() {
        if segment.curvature_1_m == 0.0 {
            continue;
        }
        let start_m = track.segment_start_m(index);
        let into_m = (s_m - start_m).rem_euclid(length_m);
        let ahead_m = if into_m < segment.length_m {
            0.0
        } else {
            (start_m - s_m).rem_euclid(length_m)
        };
        set_m_s = set_m_s.min((plan.corner_m_s.powi(2) + 2.0 * a_m_s2 * ahead_m).sqrt());
    }
    let to_line_m = (to_stop_m - STOP_LINE_REACHED_M).max(0.0);
    set_m_s.min((2.0 * a_m_s2 * to_line_m).sqrt())
}
