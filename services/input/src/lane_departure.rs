//! Lane departure warning: the lane lines of the scenario's road and when a front wheel
//! leaves its lane.
//!
//! ## The road
//!
//! The lines follow the path the scenario's driver follows ([`ReferencePath`]):
//!
//! - a straight path: one lane of `[input.lane_departure] lane_width_m` centred on it;
//! - the double lane change: the ISO 3888-1 course's two lanes side by side, each as wide as
//!   the course's lateral offset between their centres (3.5 m), lines at −1.75, +1.75 and
//!   +5.25 m (world y); the lane change crosses the middle line twice;
//! - a closed track (the steady-state circle, the city loop): one lane of `lane_width_m`
//!   centred on the track.
//!
//! A point's lateral coordinate is its world y for the straight roads and its signed distance
//! from the track (positive left) for a track; the lines lie at `first_centre ± (k + ½)·width`.
//!
//! ## The warning
//!
//! Every tick, each front wheel's contact point (`l_f` ahead of the centre of gravity,
//! half the front track to its side, turned by the heading) is placed in its lane. A
//! warning starts when a front wheel crosses a line out of the lane the centre of gravity is
//! in (coming back into it warns nothing), or, with `warning_time_to_line_crossing_s > 0`,
//! already when that wheel's predicted time to the line (distance over lateral speed) falls
//! below it; only at or above `min_speed_km_h`, and not while the indicator of that side is on
//! ([`shared_types::buttons::INDICATOR_LEFT`], `INDICATOR_RIGHT`). A warning lasts
//! `vibration_duration_s`; a new departure during it extends it. Each start is an
//! [`LaneDepartureEvent`].

use efds_config::LaneDepartureParams;
use shared_types::{buttons, VehicleMotion};

use crate::course::{ReferencePath, LATERAL_OFFSET_M};
use crate::track::Track;

/// The lanes of a road, in a lateral coordinate.
// Built once per drive and never moved in the loop: boxing the track would only add an
// indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum LaneRoad {
    /// Lanes side by side along world x: lateral coordinate = world y.
    Straight {
        /// World y of the first (rightmost) lane's centre, m.
        first_centre_m: f64,
        /// Lane width, m.
        width_m: f64,
    },
    /// One lane on a closed track: lateral coordinate = signed distance from the track.
    Track {
        /// The track.
        track: Track,
        /// Lane width, m.
        width_m: f64,
    },
}

impl LaneRoad {
    /// The road of a scenario's path, with `lane_width_m` where the path has no lanes of its
    /// own (module docs).
    pub fn for_path(path: &ReferencePath, lane_width_m: f64) -> Self {
        match path {
            ReferencePath::Straight { lateral_m } => Self::Straight {
                first_centre_m: *lateral_m,
                width_m: lane_width_m,
            },
            ReferencePath::RepeatedCourse { .. } => Self::Straight {
                first_centre_m: 0.0,
                width_m: LATERAL_OFFSET_M,
            },
            ReferencePath::Track(track) => Self::Track {
                track: track.clone(),
                width_m: lane_width_m,
            },
        }
    }

    /// One straight lane of `lane_width_m` centred on the start line (playback, a real
    /// wheel, recorded motion: no path is known).
    pub fn start_line(lane_width_m: f64) -> Self {
        Self::Straight {
            first_centre_m: 0.0,
            width_m: lane_width_m,
        }
    }

    /// Lateral coordinate of world point `p`, m, and the lane width.
    fn lateral_and_width_m(&self, p: [f64; 2]) -> (f64, f64) {
        match self {
            Self::Straight {
                first_centre_m,
                width_m,
            } => (p[1] - first_centre_m, *width_m),
            Self::Track { track, width_m } => (track.position_of(p).lateral_m, *width_m),
        }
    }

    /// The lane of world point `p` (0 = the first lane, 1 the one to its left, −1 to its
    /// right) and its lateral coordinate relative to that lane's centre, m.
    pub fn lane_of(&self, p: [f64; 2]) -> (i64, f64) {
        let (lane, lateral_m) = self.lane_and_lateral_m(p);
        (lane, lateral_m - lane as f64 * self.width_m())
    }

    /// The lane of world point `p` and its lateral coordinate on the road, m.
    fn lane_and_lateral_m(&self, p: [f64; 2]) -> (i64, f64) {
        let (lateral_m, width_m) = self.lateral_and_width_m(p);
        // Far beyond any road the index saturates (`as` clamps; a NaN gives 0).
        ((lateral_m / width_m + 0.5).floor() as i64, lateral_m)
    }

    /// The lane width, m.
    pub fn width_m(&self) -> f64 {
        match self {
            Self::Straight { width_m, .. } | Self::Track { width_m, .. } => *width_m,
        }
    }
}

/// One warning's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneDepartureEvent {
    /// Vehicle time of the tick it started, s.
    pub t_s: f64,
    /// Which front wheel: 0 left, 1 right.
    pub wheel: usize,
    /// +1 leaving to the left, −1 to the right.
    pub side: i8,
    /// The centre of gravity's lateral position relative to its lane's centre, m (positive left).
    pub lateral_position_m: f64,
    /// The wheel's predicted time to the line at the warning, s (0 once it crossed).
    pub time_to_line_crossing_s: f64,
    /// Speed, m/s.
    pub speed_m_s: f64,
}

/// What one tick of the detector gives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneDepartureStep {
    /// The warning vibrates the wheel now.
    pub active: bool,
    /// A warning started at this tick.
    pub event: Option<LaneDepartureEvent>,
}

/// The lane departure warning of one drive.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneDeparture {
    road: LaneRoad,
    enabled: bool,
    min_speed_m_s: f64,
    warning_tlc_s: f64,
    duration_s: f64,
    /// Front wheel contact points in the body frame (x forward, y left): left, right.
    wheels_m: [[f64; 2]; 2],
    /// Each wheel's lane and lateral coordinate at the previous tick.
    last: Option<([i64; 2], [f64; 2], f64)>,
    /// Until when the current warning lasts, s.
    active_until_s: Option<f64>,
    /// Which wheel and side the current warning is for (so that the same departure does not
    /// start again by prediction every tick).
    armed: [bool; 2],
    warnings: u64,
}

impl LaneDeparture {
    /// A detector for `road` with the car's front axle `front_axle_m` ahead of the centre of
    /// gravity and a front track of `front_track_m`.
    pub fn new(
        params: &LaneDepartureParams,
        road: LaneRoad,
        front_axle_m: f64,
        front_track_m: f64,
    ) -> Self {
        let half = 0.5 * front_track_m;
        Self {
            road,
            enabled: params.enabled,
            min_speed_m_s: params.min_speed_km_h / 3.6,
            warning_tlc_s: params.warning_time_to_line_crossing_s,
            duration_s: params.vibration_duration_s,
            wheels_m: [[front_axle_m, half], [front_axle_m, -half]],
            last: None,
            active_until_s: None,
            armed: [true; 2],
            warnings: 0,
        }
    }

    /// The road.
    pub fn road(&self) -> &LaneRoad {
        &self.road
    }

    /// Warnings started so far.
    pub fn warnings(&self) -> u64 {
        self.warnings
    }

    /// World position of front wheel `wheel` for `motion`.
    pub fn wheel_position_m(&self, motion: &VehicleMotion, wheel: usize) -> [f64; 2] {
        let (sin, cos) = motion.yaw_rad.sin_cos();
        let [x, y] = self.wheels_m[wheel];
        [
            motion.position_world_m[0] + cos * x - sin * y,
            motion.position_world_m[1] + sin * x + cos * y,
        ]
    }

    /// One tick: the vehicle's motion at its end and the driver's buttons.
    pub fn step(&mut self, motion: &VehicleMotion, buttons_held: u32) -> LaneDepartureStep {
        let t_s = motion.t_s;
        let (cg_lane, cg_offset_m) = self.road.lane_of(motion.position_world_m);
        let mut lanes = [0_i64; 2];
        let mut laterals = [0.0_f64; 2];
        for wheel in 0..2 {
            (lanes[wheel], laterals[wheel]) = self
                .road
                .lane_and_lateral_m(self.wheel_position_m(motion, wheel));
        }
        let mut event = None;
        if let Some((last_lanes, last_laterals, last_t_s)) = self.last {
            let dt_s = t_s - last_t_s;
            for wheel in 0..2 {
                let rate_m_s = if dt_s > 0.0 {
                    (laterals[wheel] - last_laterals[wheel]) / dt_s
                } else {
                    0.0
                };
                // Which way out of the centre of gravity's lane this wheel is heading.
                let side: i8 = if rate_m_s > 0.0 { 1 } else { -1 };
                let crossed_out = lanes[wheel] != last_lanes[wheel] && lanes[wheel] != cg_lane;
                // Distance to the line of the CG's lane on that side, m.
                let line_m = (cg_lane as f64 + 0.5 * f64::from(side)) * self.road.width_m();
                let to_line_m = (line_m - laterals[wheel]) * f64::from(side);
                let tlc_s = if lanes[wheel] != cg_lane || to_line_m <= 0.0 {
                    0.0
                } else if rate_m_s.abs() > 1e-9 {
                    to_line_m / rate_m_s.abs()
                } else {
                    f64::INFINITY
                };
                let predicted = self.warning_tlc_s > 0.0 && tlc_s <= self.warning_tlc_s;
                // Re-armed once the wheel is back well inside and heading nowhere near a line.
                if lanes[wheel] == cg_lane && !predicted {
                    self.armed[wheel] = true;
                }
                let indicator = if side > 0 {
                    buttons::INDICATOR_LEFT
                } else {
                    buttons::INDICATOR_RIGHT
                };
                let fires = self.enabled
                    && self.armed[wheel]
                    && (crossed_out || predicted)
                    && motion.speed_m_s >= self.min_speed_m_s
                    && buttons_held & indicator == 0;
                if fires {
                    self.armed[wheel] = false;
                    self.active_until_s = Some(t_s + self.duration_s);
                    self.warnings = self.warnings.saturating_add(1);
                    event.get_or_insert(LaneDepartureEvent {
                        t_s,
                        wheel,
                        side,
                        lateral_position_m: cg_offset_m,
                        time_to_line_crossing_s: tlc_s,
                        speed_m_s: motion.speed_m_s,
                    });
                } else if crossed_out {
                    // Crossed without a warning (too slow, indicated): no late warning for it.
                    self.armed[wheel] = false;
                }
            }
        }
        self.last = Some((lanes, laterals, t_s));
        let active = self.active_until_s.is_some_and(|until| t_s < until);
        if !active {
            self.active_until_s = None;
        }
        LaneDepartureStep { active, event }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn params() -> LaneDepartureParams {
        LaneDepartureParams::default()
    }

    /// A car at world (x, y) heading `yaw_rad` at `speed_m_s`, at `t_s`.
    fn at(t_s: f64, x: f64, y: f64, yaw_rad: f64, speed_m_s: f64) -> VehicleMotion {
        VehicleMotion {
            t_s,
            position_world_m: [x, y],
            yaw_rad,
            speed_m_s,
            ..VehicleMotion::default()
        }
    }

    #[test]
    fn lanes_of_the_straight_road_and_of_the_double_lane_change() {
        let one = LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.0);
        assert_eq!(one.lane_of([10.0, 1.49]).0, 0);
        assert_eq!(one.lane_of([10.0, 1.51]).0, 1);
        assert_eq!(one.lane_of([10.0, -1.51]).0, -1);
        let (lane, offset) = one.lane_of([0.0, 0.4]);
        assert_eq!(lane, 0);
        assert!((offset - 0.4).abs() < 1e-12);
        let course = crate::course::DoubleLaneChangeCourse::new(1.73, 0.08);
        let dlc = LaneRoad::for_path(&ReferencePath::repeated_course(course, 50.0, 50.0), 3.0);
        // Two lanes 3.5 m wide: lines at −1.75, 1.75, 5.25 m.
        assert_eq!(dlc.width_m(), 3.5);
        assert_eq!(dlc.lane_of([0.0, 1.74]).0, 0);
        assert_eq!(dlc.lane_of([0.0, 1.76]).0, 1);
        assert_eq!(dlc.lane_of([0.0, 3.5]).1, 0.0);
    }

    #[test]
    fn drifting_left_warns_at_the_tick_the_left_front_wheel_crosses() {
        // Lane 3.5 m, front track 1.5 m: the left front wheel is at y + 0.75 and crosses the
        // line at y = 1.75 when the car's y passes 1.0. The car drifts left at 0.5 m/s.
        let road = LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.5);
        let mut ldw = LaneDeparture::new(&params(), road, 1.1, 1.5);
        let mut crossing_tick = None;
        let mut warned_tick = None;
        for tick in 0..3000_u32 {
            let t_s = f64::from(tick) * 1e-3;
            let y = 0.5 * t_s;
            let step = ldw.step(&at(t_s, 20.0 * t_s, y, 0.0, 20.0), 0);
            if crossing_tick.is_none() && y + 0.75 >= 1.75 {
                crossing_tick = Some(tick);
            }
            if let Some(event) = step.event {
                assert!(
                    warned_tick.is_none(),
                    "one warning per departure: {event:?}"
                );
                warned_tick = Some(tick);
                assert_eq!((event.wheel, event.side), (0, 1));
                assert_eq!(event.time_to_line_crossing_s, 0.0);
                assert!((event.lateral_position_m - 1.0).abs() < 1e-3, "{event:?}");
                assert!(step.active);
            }
        }
        assert_eq!(warned_tick, crossing_tick, "warned at the crossing tick");
        assert_eq!(ldw.warnings(), 1);
    }

    #[test]
    fn the_warning_lasts_its_duration_and_not_after() {
        let p = params();
        let road = LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.5);
        let mut ldw = LaneDeparture::new(&p, road, 1.1, 1.5);
        // Straight ahead, then a jump of the car's y over the line (one tick).
        assert!(!ldw.step(&at(0.0, 0.0, 0.0, 0.0, 20.0), 0).active);
        let first = ldw.step(&at(0.001, 0.02, 1.2, 0.0, 20.0), 0);
        assert!(first.active && first.event.is_some());
        let mut active_ticks = 1;
        for tick in 2..5000_u32 {
            let t_s = f64::from(tick) * 1e-3;
            if ldw.step(&at(t_s, 20.0 * t_s, 1.2, 0.0, 20.0), 0).active {
                active_ticks += 1;
            }
        }
        let expected = (p.vibration_duration_s / 1e-3).round() as i64;
        assert!(
            (active_ticks - expected).abs() <= 1,
            "{active_ticks} vs {expected}"
        );
    }

    #[test]
    fn no_warning_when_slow_indicated_or_coming_back() {
        let p = params();
        let road = || LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.5);
        let drift = |ldw: &mut LaneDeparture, speed: f64, buttons: u32, sign: f64| {
            let mut warnings = 0;
            for tick in 0..4000_u32 {
                let t_s = f64::from(tick) * 1e-3;
                let step = ldw.step(&at(t_s, speed * t_s, sign * 0.5 * t_s, 0.0, speed), buttons);
                warnings += u32::from(step.event.is_some());
            }
            warnings
        };
        let slow = p.min_speed_km_h / 3.6 * 0.9;
        // (speed, buttons, drift direction, warnings): too slow, indicated to the side it
        // drifts, indicated to the other side (no excuse), drifting right with the right
        // indicator on.
        let left = buttons::INDICATOR_LEFT;
        let right = buttons::INDICATOR_RIGHT;
        for (speed, held, sign, expected) in [
            (slow, 0, 1.0, 0),
            (20.0, left, 1.0, 0),
            (20.0, right, 1.0, 1),
            (20.0, right, -1.0, 0),
        ] {
            let mut ldw = LaneDeparture::new(&p, road(), 1.1, 1.5);
            assert_eq!(
                drift(&mut ldw, speed, held, sign),
                expected,
                "speed {speed}, buttons {held}, direction {sign}"
            );
        }
        let off = LaneDepartureParams {
            enabled: false,
            ..p.clone()
        };
        assert_eq!(
            drift(
                &mut LaneDeparture::new(&off, road(), 1.1, 1.5),
                20.0,
                0,
                1.0
            ),
            0
        );
        // Coming back from the neighbouring lane into the CG's lane warns nothing: start with
        // the car in lane 1 (y = 3.5) and move right until the CG is back in lane 0 … the
        // right wheel leaves lane 1 first (a departure), then the left wheel re-enters lane 0
        // behind the CG (not a departure).
        let mut ldw = LaneDeparture::new(&p, road(), 1.1, 1.5);
        let mut events = Vec::new();
        for tick in 0..8000_u32 {
            let t_s = f64::from(tick) * 1e-3;
            if let Some(e) = ldw
                .step(&at(t_s, 20.0 * t_s, 3.5 - 0.5 * t_s, 0.0, 20.0), 0)
                .event
            {
                events.push(e);
            }
        }
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!((events[0].wheel, events[0].side), (1, -1));
    }

    #[test]
    fn a_time_to_line_crossing_threshold_warns_that_much_earlier() {
        let p = LaneDepartureParams {
            warning_time_to_line_crossing_s: 0.5,
            ..params()
        };
        let road = LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.5);
        let mut ldw = LaneDeparture::new(&p, road, 1.1, 1.5);
        // The wheel crosses at y = 1.0, i.e. t = 2 s at 0.5 m/s: warned at 1.5 s.
        let mut warned = None;
        for tick in 0..3000_u32 {
            let t_s = f64::from(tick) * 1e-3;
            if let Some(e) = ldw
                .step(&at(t_s, 20.0 * t_s, 0.5 * t_s, 0.0, 20.0), 0)
                .event
            {
                warned.get_or_insert(e);
            }
        }
        let e = warned.expect("warned");
        assert!((e.t_s - 1.5).abs() < 2e-3, "{e:?}");
        assert!((e.time_to_line_crossing_s - 0.5).abs() < 2e-3, "{e:?}");
        assert_eq!(ldw.warnings(), 1, "the crossing itself does not warn again");
    }

    #[test]
    fn a_heading_turns_the_wheels_with_the_car() {
        let road = LaneRoad::for_path(&ReferencePath::Straight { lateral_m: 0.0 }, 3.5);
        let ldw = LaneDeparture::new(&params(), road, 1.0, 2.0);
        // Heading +90° (left): the left front wheel is ahead-left in the car, i.e. at world
        // (x − 1, y + 1).
        let m = at(0.0, 5.0, 0.0, std::f64::consts::FRAC_PI_2, 10.0);
        let left = ldw.wheel_position_m(&m, 0);
        assert!(
            (left[0] - 4.0).abs() < 1e-12 && (left[1] - 1.0).abs() < 1e-12,
            "{left:?}"
        );
        let right = ldw.wheel_position_m(&m, 1);
        assert!(
            (right[0] - 6.0).abs() < 1e-12 && (right[1] - 1.0).abs() < 1e-12,
            "{right:?}"
        );
    }
}
