//! Scripted manoeuvres: a scenario (what to do) driven by a driver model (how: pure
//! pursuit on a reference path, PI on speed).
//!
//! A new scenario is a variant of [`ScenarioKind`] (the config's `Scenario`, with its
//! config name) and of the private `Scenario` state, and an arm in
//! [`ScriptedDriver::step`]; the path follower, the steering wheel and the speed controller
//! are shared.

use efds_config::InputParams;
use shared_types::VehicleMotion;

use crate::course::{DoubleLaneChangeCourse, ReferencePath};
use crate::speed::{Pedals, SpeedController};
use crate::steering::{PurePursuit, SteeringWheel, VehiclePose};
use crate::track::Track;
use crate::InputError;

/// Below this speed the vehicle is standing still, m/s (as [`VehicleMotion::standstill`]).
const STANDSTILL_SPEED_M_S: f64 = 0.1;

/// The speed is "at" the set speed within this fraction of it.
const SETTLED_BAND_RATIO: f64 = 0.01;

/// Brake pedal of a scripted stop at a line or after a manoeuvre, and while standing.
const STOP_BRAKE_RATIO: f64 = 0.3;

/// The city driver brakes to a stop once the stop line is this close ahead (or passed), m.
const STOP_LINE_REACHED_M: f64 = 0.5;

/// The scripted scenarios: the config's [`efds_config::input::Scenario`], one type for
/// the name in the file and the manoeuvre driven here.
pub use efds_config::input::Scenario as ScenarioKind;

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

/// Where the `step-steer` is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepSteerPhase {
    /// Straight ahead to the test speed; `settled_at_s` as in [`BrakingPhase::Cruise`].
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
    SteadyStateCircle {
        start_m_s: f64,
        end_m_s: f64,
        rate_m_s2: f64,
        phase: CirclePhase,
    },
    StepSteer {
        speed_m_s: f64,
        hold_s: f64,
        wheel_angle_rad: f64,
        ramp_s: f64,
        duration_s: f64,
        phase: StepSteerPhase,
    },
    City {
        plan: CityPlan,
        phase: CityPhase,
        next_stop: usize,
        /// Track distance at the previous step, m (for counting laps).
        last_s_m: Option<f64>,
        laps: u64,
        stops_done: u64,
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
        let kind = params.scenario;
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
            ScenarioKind::SteadyStateCircle => (
                Scenario::SteadyStateCircle {
                    start_m_s: params.circle_start_speed_m_s(),
                    end_m_s: params.circle_end_speed_m_s(),
                    rate_m_s2: params.circle_speed_rate_m_s2,
                    phase: CirclePhase::RunUp,
                },
                // The car starts on the circle, tangent to it.
                ReferencePath::Track(Track::circle(params.circle_radius_m)),
            ),
            ScenarioKind::StepSteer => (
                Scenario::StepSteer {
                    speed_m_s: params.step_steer_speed_m_s(),
                    hold_s: params.step_steer_hold_s,
                    wheel_angle_rad: params.step_steer_wheel_angle_deg.to_radians(),
                    ramp_s: params.step_steer_ramp_s,
                    duration_s: params.step_steer_duration_s,
                    phase: StepSteerPhase::Approach { settled_at_s: None },
                },
                ReferencePath::Straight { lateral_m: 0.0 },
            ),
            ScenarioKind::City => {
                let track = Track::square_loop(params.city_block_m, params.city_corner_radius_m);
                // Stop lines in the middle of straights 2 and 4 (segments 2 and 6).
                let half_straight_m = 0.5 * track.segments()[0].length_m;
                let stop_lines_m = [
                    track.segment_start_m(2) + half_straight_m,
                    track.segment_start_m(6) + half_straight_m,
                ];
                (
                    Scenario::City {
                        plan: CityPlan {
                            cruise_m_s: params.city_speed_m_s(),
                            corner_m_s: params.city_corner_speed_m_s(),
                            deceleration_m_s2: params.city_deceleration_m_s2,
                            stop_s: params.city_stop_s,
                            stop_lines_m,
                        },
                        phase: CityPhase::Drive,
                        next_stop: 0,
                        last_s_m: None,
                        laps: 0,
                        stops_done: 0,
                    },
                    ReferencePath::Track(track),
                )
            }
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
            Scenario::SteadyStateCircle { phase, .. } => *phase == CirclePhase::Hold,
            Scenario::StepSteer { phase, .. } => *phase == StepSteerPhase::Done,
            Scenario::DoubleLaneChange { .. }
            | Scenario::Braking { .. }
            | Scenario::City { .. } => false,
        }
    }

    /// The phase of the `braking` cycle (`None` for other scenarios).
    pub fn braking_phase(&self) -> Option<BrakingPhase> {
        match &self.scenario {
            Scenario::Braking { phase, .. } => Some(*phase),
            _ => None,
        }
    }

    /// The phase of the `steady-state-circle` (`None` for other scenarios).
    pub fn circle_phase(&self) -> Option<CirclePhase> {
        match &self.scenario {
            Scenario::SteadyStateCircle { phase, .. } => Some(*phase),
            _ => None,
        }
    }

    /// The phase of the `step-steer` (`None` for other scenarios).
    pub fn step_steer_phase(&self) -> Option<StepSteerPhase> {
        match &self.scenario {
            Scenario::StepSteer { phase, .. } => Some(*phase),
            _ => None,
        }
    }

    /// The `city` loop's phase, laps completed and stops made (`None` for others).
    pub fn city_progress(&self) -> Option<(CityPhase, u64, u64)> {
        match &self.scenario {
            Scenario::City {
                phase,
                laps,
                stops_done,
                ..
            } => Some((*phase, *laps, *stops_done)),
            _ => None,
        }
    }

    /// The `city` loop's stop lines as track distances, m (`None` for others).
    pub fn city_stop_lines_m(&self) -> Option<[f64; 2]> {
        match &self.scenario {
            Scenario::City { plan, .. } => Some(plan.stop_lines_m),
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
        let road_wheel_rad = self.pursuit.road_wheel_angle_rad(&self.path, &pose);
        let standstill = motion.standstill != 0 || motion.speed_m_s.abs() < STANDSTILL_SPEED_M_S;
        if let Scenario::StepSteer {
            speed_m_s,
            hold_s,
            wheel_angle_rad,
            ramp_s,
            duration_s,
            phase,
        } = &mut self.scenario
        {
            let plan = StepSteerPlan {
                speed_m_s: *speed_m_s,
                hold_s: *hold_s,
                wheel_angle_rad: *wheel_angle_rad,
                ramp_s: *ramp_s,
                duration_s: *duration_s,
            };
            let (next, controls) = step_steer_step(
                *phase,
                plan,
                t_s,
                dt_s,
                road_wheel_rad,
                motion.speed_m_s,
                standstill,
                &mut self.speed,
                &mut self.wheel,
            );
            *phase = next;
            return controls;
        }
        let steering_wheel_angle_rad = self.wheel.turn_towards(road_wheel_rad, dt_s);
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
            Scenario::SteadyStateCircle {
                start_m_s,
                end_m_s,
                rate_m_s2,
                phase,
            } => {
                let set_speed_m_s = match *phase {
                    CirclePhase::RunUp => {
                        let reference_arrived = self.speed.reference_m_s() == Some(*start_m_s);
                        let at_speed = (motion.speed_m_s - *start_m_s).abs()
                            <= SETTLED_BAND_RATIO * *start_m_s;
                        if reference_arrived && at_speed {
                            *phase = CirclePhase::Ramp { since_s: t_s };
                        }
                        *start_m_s
                    }
                    CirclePhase::Ramp { since_s } => {
                        let ramped_m_s = *start_m_s + *rate_m_s2 * (t_s - since_s).max(0.0);
                        if ramped_m_s >= *end_m_s {
                            *phase = CirclePhase::Hold;
                        }
                        ramped_m_s.min(*end_m_s)
                    }
                    CirclePhase::Hold => *end_m_s,
                };
                self.speed.update(set_speed_m_s, motion.speed_m_s, dt_s)
            }
            Scenario::City {
                plan,
                phase,
                next_stop,
                last_s_m,
                laps,
                stops_done,
            } => {
                let ReferencePath::Track(track) = &self.path else {
                    return DriverControls {
                        steering_wheel_angle_rad,
                        pedals: Pedals::brake(STOP_BRAKE_RATIO),
                    };
                };
                let s_m = track.position_of([pose.x_m, pose.y_m]).s_m;
                let length_m = track.length_m();
                if let Some(previous_m) = *last_s_m {
                    // Crossing the start line forwards: from the last quarter to the first.
                    if previous_m > 0.75 * length_m && s_m < 0.25 * length_m {
                        *laps += 1;
                    }
                }
                *last_s_m = Some(s_m);
                let stop_line_m = plan.stop_lines_m[*next_stop % plan.stop_lines_m.len()];
                // Signed distance to the stop line along the track: negative once passed
                // (up to a quarter of the track; the two lines are half a track apart).
                let to_stop_m =
                    (stop_line_m - s_m + 0.25 * length_m).rem_euclid(length_m) - 0.25 * length_m;
                match *phase {
                    CityPhase::Drive if to_stop_m <= STOP_LINE_REACHED_M => {
                        *phase = CityPhase::Stopping;
                        Pedals::brake(STOP_BRAKE_RATIO)
                    }
                    CityPhase::Drive => {
                        let set_speed_m_s = city_set_speed_m_s(track, plan, s_m, to_stop_m);
                        self.speed.update(set_speed_m_s, motion.speed_m_s, dt_s)
                    }
                    CityPhase::Stopping => {
                        if standstill {
                            *phase = CityPhase::Standing { since_s: t_s };
                        }
                        Pedals::brake(STOP_BRAKE_RATIO)
                    }
                    CityPhase::Standing { since_s } if t_s - since_s >= plan.stop_s => {
                        *phase = CityPhase::Drive;
                        *next_stop = (*next_stop + 1) % plan.stop_lines_m.len();
                        *stops_done += 1;
                        self.speed.reset();
                        self.speed.update(plan.cruise_m_s, motion.speed_m_s, dt_s)
                    }
                    CityPhase::Standing { .. } => Pedals::brake(STOP_BRAKE_RATIO),
                }
            }
            // Handled above.
            Scenario::StepSteer { .. } => Pedals::RELEASED,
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
fn city_set_speed_m_s(track: &Track, plan: &CityPlan, s_m: f64, to_stop_m: f64) -> f64 {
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

#[derive(Debug, Clone, Copy)]
struct StepSteerPlan {
    speed_m_s: f64,
    hold_s: f64,
    wheel_angle_rad: f64,
    ramp_s: f64,
    duration_s: f64,
}

/// One period of the step steer: the next phase and the controls. Before the step the
/// driver keeps the lane and the speed; during it the wheel follows the open-loop ramp and
/// the throttle is frozen (ISO 7401); after it the wheel returns at the rate limit and the
/// car brakes to a stop.
#[allow(clippy::too_many_arguments)]
fn step_steer_step(
    phase: StepSteerPhase,
    plan: StepSteerPlan,
    t_s: f64,
    dt_s: f64,
    road_wheel_rad: f64,
    speed_m_s: f64,
    standstill: bool,
    controller: &mut SpeedController,
    wheel: &mut SteeringWheel,
) -> (StepSteerPhase, DriverControls) {
    match phase {
        StepSteerPhase::Approach { settled_at_s } => {
            let settled_at_s = settled_at_s.or_else(|| {
                let reference_arrived = controller.reference_m_s() == Some(plan.speed_m_s);
                let at_speed =
                    (speed_m_s - plan.speed_m_s).abs() <= SETTLED_BAND_RATIO * plan.speed_m_s;
                (reference_arrived && at_speed).then_some(t_s)
            });
            let steering_wheel_angle_rad = wheel.turn_towards(road_wheel_rad, dt_s);
            let pedals = controller.update(plan.speed_m_s, speed_m_s, dt_s);
            let next = match settled_at_s {
                Some(since_s) if t_s - since_s >= plan.hold_s => StepSteerPhase::Steer {
                    since_s: t_s,
                    throttle_ratio: pedals.throttle_ratio,
                },
                _ => StepSteerPhase::Approach { settled_at_s },
            };
            (
                next,
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals,
                },
            )
        }
        StepSteerPhase::Steer {
            since_s,
            throttle_ratio,
        } => {
            let elapsed_s = (t_s - since_s).max(0.0);
            let fraction = (elapsed_s / plan.ramp_s).min(1.0);
            let steering_wheel_angle_rad = wheel.set_angle_rad(plan.wheel_angle_rad * fraction);
            let next = if elapsed_s >= plan.ramp_s + plan.duration_s {
                controller.reset();
                StepSteerPhase::Stop
            } else {
                phase
            };
            (
                next,
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals: Pedals {
                        throttle_ratio,
                        brake_ratio: 0.0,
                    },
                },
            )
        }
        StepSteerPhase::Stop | StepSteerPhase::Done => {
            let steering_wheel_angle_rad = wheel.turn_towards(0.0, dt_s);
            let next = if standstill {
                StepSteerPhase::Done
            } else {
                StepSteerPhase::Stop
            };
            (
                next,
                DriverControls {
                    steering_wheel_angle_rad,
                    pedals: Pedals::brake(STOP_BRAKE_RATIO),
                },
            )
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
