//! The ISO 3888-1 double lane change course (docs/models.md §4.4) and the reference paths the
//! scripted driver follows.
//!
//! Layout along the course distance s (m), lane centres y (m, ISO 8855: positive left):
//!
//! | section | s from … to | lane width      | lane centre |
//! |---------|-------------|-----------------|-------------|
//! | 1       | 0 … 15      | 1.1·W + 0.25    | 0           |
//! | 2       | 15 … 45     | (transition)    |             |
//! | 3       | 45 … 70     | 1.2·W + 0.25    | 3.5         |
//! | 4       | 70 … 95     | (transition)    |             |
//! | 5       | 95 … 110    | 1.3·W + 0.25    | 0           |
//! | 6       | 110 … 125   | 1.3·W + 0.25    | 0           |
//!
//! The lateral offset of 3.5 m is read, as docs/models.md §4.4 states it, as the distance between
//! the lane centres; the change goes to the left first. Cones stand at the start and end of
//! each lane section.
//!
//! The reference path follows the lane centres and changes lanes along quintic
//! "smoothstep" transitions `y = y₀ + A·(10u³ − 15u⁴ + 6u⁵)`: position, slope and curvature
//! are continuous (curvature starts and ends at zero), so no step of the steering wheel is
//! needed. A cosine transition would need one: its curvature jumps at both ends. Each
//! transition is centred on its gap between lanes and made longer than the gap so that it
//! passes the last cone of the lane it leaves and the first cone of the lane it enters
//! `path_offset_at_cones_m` from the lane centre: that lowers the peak lateral acceleration
//! the way a driver uses the width of the lanes.

use crate::track::Track;

/// Section lengths of ISO 3888-1, m.
pub const SECTION_LENGTHS_M: [f64; 6] = [15.0, 30.0, 25.0, 25.0, 15.0, 15.0];

/// Lateral offset between the centres of lane 1 and lane 3, m (positive: left).
pub const LATERAL_OFFSET_M: f64 = 3.5;

/// Length of the whole course, sections 1 to 6, m.
pub const COURSE_LENGTH_M: f64 = 125.0;

/// One lane section of the course.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lane {
    /// The ISO 3888-1 section number (1, 3, 5, 6).
    pub section: u8,
    /// Course distance at the entry cones, m.
    pub start_m: f64,
    /// Course distance at the exit cones, m.
    pub end_m: f64,
    /// Lateral position of the lane centre, m (positive: left).
    pub centre_m: f64,
    /// Width between the cones, m.
    pub width_m: f64,
}

/// A lane change between two lane centres, along a quintic smoothstep.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition {
    /// Course distance where the transition starts, m.
    start_m: f64,
    /// Length of the transition, m (> 0).
    length_m: f64,
    /// Lateral position before, m.
    from_m: f64,
    /// Lateral position after, m.
    to_m: f64,
}

impl Transition {
    /// A transition from lane centre `from_m` (whose section ends at `gap_start_m`) to lane
    /// centre `to_m` (whose section starts at `gap_end_m`) that passes both cones at
    /// `offset_at_cones_m` from the centres.
    fn through_gap(
        gap_start_m: f64,
        gap_end_m: f64,
        from_m: f64,
        to_m: f64,
        offset_at_cones_m: f64,
    ) -> Self {
        let gap_m = gap_end_m - gap_start_m;
        let change_m = (to_m - from_m).abs();
        // The fraction of the transition spent in each lane: smoothstep(u_edge) = offset/|A|,
        // and smoothstep is symmetric, 1 − s(u) = s(1 − u), so both ends match.
        let edge_ratio = if change_m > 0.0 {
            (offset_at_cones_m / change_m).clamp(0.0, 0.25)
        } else {
            0.0
        };
        let u_edge = inverse_smoothstep(edge_ratio);
        let length_m = gap_m / (1.0 - 2.0 * u_edge);
        Self {
            start_m: gap_start_m - u_edge * length_m,
            length_m,
            from_m,
            to_m,
        }
    }

    fn lateral_m(&self, s_m: f64) -> f64 {
        let u = (s_m - self.start_m) / self.length_m;
        self.from_m + (self.to_m - self.from_m) * smoothstep(u)
    }

    fn contains(&self, s_m: f64) -> bool {
        s_m > self.start_m && s_m < self.start_m + self.length_m
    }
}

/// `10u³ − 15u⁴ + 6u⁵` on [0, 1], 0 before, 1 after.
fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// The u in [0, 0.5] with `smoothstep(u) = ratio` (ratio in [0, 0.5]); smoothstep is
/// monotonic there, so bisection converges (to 2⁻⁶⁰).
fn inverse_smoothstep(ratio: f64) -> f64 {
    let (mut low, mut high) = (0.0_f64, 0.5_f64);
    for _ in 0..60 {
        let middle = 0.5 * (low + high);
        if smoothstep(middle) < ratio {
            low = middle;
        } else {
            high = middle;
        }
    }
    0.5 * (low + high)
}

/// The ISO 3888-1 double lane change for a vehicle of width W, with its reference path.
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleLaneChangeCourse {
    vehicle_width_m: f64,
    lanes: [Lane; 4],
    transitions: [Transition; 2],
}

impl DoubleLaneChangeCourse {
    /// The course for a vehicle `vehicle_width_m` wide (m); the reference path passes the
    /// cones next to a transition `path_offset_at_cones_m` (m, ≥ 0) from the lane centre.
    pub fn new(vehicle_width_m: f64, path_offset_at_cones_m: f64) -> Self {
        let [s1, s2, s3, s4, s5, s6] = SECTION_LENGTHS_M;
        let lane = |section, start_m: f64, length_m: f64, centre_m, factor: f64| Lane {
            section,
            start_m,
            end_m: start_m + length_m,
            centre_m,
            width_m: factor * vehicle_width_m + 0.25,
        };
        let lane1 = lane(1, 0.0, s1, 0.0, 1.1);
        let lane3 = lane(3, s1 + s2, s3, LATERAL_OFFSET_M, 1.2);
        let lane5 = lane(5, s1 + s2 + s3 + s4, s5, 0.0, 1.3);
        let lane6 = lane(6, lane5.end_m, s6, 0.0, 1.3);
        let offset_m = path_offset_at_cones_m.max(0.0);
        let transitions = [
            Transition::through_gap(
                lane1.end_m,
                lane3.start_m,
                lane1.centre_m,
                lane3.centre_m,
                offset_m,
            ),
            Transition::through_gap(
                lane3.end_m,
                lane5.start_m,
                lane3.centre_m,
                lane5.centre_m,
                offset_m,
            ),
        ];
        Self {
            vehicle_width_m,
            lanes: [lane1, lane3, lane5, lane6],
            transitions,
        }
    }

    /// The vehicle width the lanes are laid out for, m.
    pub fn vehicle_width_m(&self) -> f64 {
        self.vehicle_width_m
    }

    /// The lane sections 1, 3, 5, 6, in course order.
    pub fn lanes(&self) -> &[Lane; 4] {
        &self.lanes
    }

    /// How far the vehicle's centre may be from the centre of `lane` with the vehicle's
    /// body still between the cones: `(lane width − W)/2`, m.
    pub fn centre_tolerance_m(&self, lane: &Lane) -> f64 {
        0.5 * (lane.width_m - self.vehicle_width_m)
    }

    /// The reference path's lateral position at course distance `s_m` (m): the lane
    /// centres, joined by the transitions; 0 before and after the course.
    pub fn lateral_m(&self, s_m: f64) -> f64 {
        let [first, second] = &self.transitions;
        if s_m <= first.start_m || s_m >= second.start_m + second.length_m {
            first.from_m
        } else if first.contains(s_m) {
            first.lateral_m(s_m)
        } else if second.contains(s_m) {
            second.lateral_m(s_m)
        } else {
            first.to_m
        }
    }
}

/// The line a scripted driver follows, in the world frame (x forward at the start, y left):
/// the lateral position `y(x)` of the path as a function of the world x, m.
// Built once per driver and never moved in the loop: an indirection would only cost.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum ReferencePath {
    /// A straight line `y = lateral_m` along x.
    Straight {
        /// Lateral position of the line, m.
        lateral_m: f64,
    },
    /// The double lane change, first after a run-up straight, then again every `period_m`.
    RepeatedCourse {
        /// The course.
        course: DoubleLaneChangeCourse,
        /// World x at which the first course starts (section 1's entry cones), m.
        run_up_m: f64,
        /// Distance from one course start to the next: course plus recovery straight, m.
        period_m: f64,
    },
    /// A closed track of straights and arcs (the steady-state circle, the city loop),
    /// followed through [`Track::aim_point`]; it is not a function y(x).
    Track(Track),
}

impl ReferencePath {
    /// The repeated double lane change: the course starts at `run_up_m` and again every
    /// `COURSE_LENGTH_M + recovery_m`.
    pub fn repeated_course(course: DoubleLaneChangeCourse, run_up_m: f64, recovery_m: f64) -> Self {
        Self::RepeatedCourse {
            course,
            run_up_m,
            period_m: COURSE_LENGTH_M + recovery_m.max(0.0),
        }
    }

    /// Distance along the current repetition of the course at world x (m); `None` on the
    /// run-up or for a straight path.
    pub fn course_distance_m(&self, x_m: f64) -> Option<f64> {
        match self {
            ReferencePath::Straight { .. } | ReferencePath::Track(_) => None,
            ReferencePath::RepeatedCourse {
                run_up_m, period_m, ..
            } => (x_m >= *run_up_m).then(|| (x_m - run_up_m).rem_euclid(*period_m)),
        }
    }

    /// The path's lateral position at world x (m), m. A [`ReferencePath::Track`] is not a
    /// function of x: for it, the y of the track's start (the driver aims through
    /// [`Track::aim_point`] instead).
    pub fn lateral_m(&self, x_m: f64) -> f64 {
        match self {
            ReferencePath::Straight { lateral_m } => *lateral_m,
            ReferencePath::Track(track) => track.pose_at(0.0).0[1],
            ReferencePath::RepeatedCourse { course, .. } => match self.course_distance_m(x_m) {
                Some(s_m) => course.lateral_m(s_m),
                None => course.lateral_m(-1.0),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 1.73;

    #[test]
    fn lane_widths_follow_iso_3888_1() {
        // 1.1·1.73 + 0.25 = 2.153, 1.2·1.73 + 0.25 = 2.326, 1.3·1.73 + 0.25 = 2.499 m.
        let course = DoubleLaneChangeCourse::new(W, 0.08);
        let widths: Vec<f64> = course.lanes().iter().map(|lane| lane.width_m).collect();
        for (found, expected) in widths.iter().zip([2.153, 2.326, 2.499, 2.499]) {
            assert!((found - expected).abs() < 1e-12, "{widths:?}");
        }
        let starts: Vec<f64> = course.lanes().iter().map(|lane| lane.start_m).collect();
        assert_eq!(starts, [0.0, 45.0, 95.0, 110.0]);
        assert_eq!(course.lanes()[3].end_m, COURSE_LENGTH_M);
        // Lane 1 leaves (2.153 − 1.73)/2 = 0.2115 m either side of the vehicle's centre.
        assert!((course.centre_tolerance_m(&course.lanes()[0]) - 0.2115).abs() < 1e-12);
    }

    #[test]
    fn path_is_on_the_lane_centre_at_the_middle_of_every_lane_section() {
        for offset_m in [0.0, 0.05, 0.08, 0.105] {
            let course = DoubleLaneChangeCourse::new(W, offset_m);
            // Middles of sections 1, 3, 5, 6 at 7.5, 57.5, 102.5, 117.5 m: 0, 3.5, 0, 0.
            for (s_m, centre_m) in [(7.5, 0.0), (57.5, 3.5), (102.5, 0.0), (117.5, 0.0)] {
                let y_m = course.lateral_m(s_m);
                assert!(
                    (y_m - centre_m).abs() < 1e-12,
                    "offset {offset_m}: y({s_m}) = {y_m}"
                );
            }
            // A transition symmetric about the middle of its gap is half-way there:
            // y(30) = y(82.5) = 1.75 m.
            for s_m in [30.0, 82.5] {
                let y_m = course.lateral_m(s_m);
                assert!(
                    (y_m - 1.75).abs() < 1e-12,
                    "offset {offset_m}: y({s_m}) = {y_m}"
                );
            }
        }
    }

    #[test]
    fn path_passes_the_cones_next_to_a_transition_at_the_configured_offset() {
        let course = DoubleLaneChangeCourse::new(W, 0.08);
        // Exit of lane 1 at 15 m, entry of lane 3 at 45 m, exit of lane 3 at 70 m, entry of
        // lane 5 at 95 m: 0.08 m from the centre towards the other lane.
        for (s_m, expected_m) in [(15.0, 0.08), (45.0, 3.42), (70.0, 3.42), (95.0, 0.08)] {
            let y_m = course.lateral_m(s_m);
            assert!((y_m - expected_m).abs() < 1e-9, "y({s_m}) = {y_m}");
        }
        // Without the offset the path leaves and enters the centres exactly at the cones.
        let course = DoubleLaneChangeCourse::new(W, 0.0);
        for (s_m, expected_m) in [(15.0, 0.0), (45.0, 3.5), (70.0, 3.5), (95.0, 0.0)] {
            assert!((course.lateral_m(s_m) - expected_m).abs() < 1e-12);
        }
    }

    #[test]
    fn path_is_smooth() {
        // Slope and curvature bounds of a quintic smoothstep over the shortest transition
        // (gap 25 m, without cone offset): max slope 1.875·A/L = 0.2625, max curvature
        // 5.7735·A/L² = 0.03233 1/m. Finite differences at h = 0.01 m must stay below them.
        let course = DoubleLaneChangeCourse::new(W, 0.0);
        let h_m = 0.01;
        let mut max_slope: f64 = 0.0;
        let mut max_curvature: f64 = 0.0;
        let mut s_m = -10.0;
        while s_m < COURSE_LENGTH_M + 10.0 {
            let (y0, y1, y2) = (
                course.lateral_m(s_m),
                course.lateral_m(s_m + h_m),
                course.lateral_m(s_m + 2.0 * h_m),
            );
            max_slope = max_slope.max(((y1 - y0) / h_m).abs());
            max_curvature = max_curvature.max(((y2 - 2.0 * y1 + y0) / (h_m * h_m)).abs());
            s_m += h_m;
        }
        assert!(max_slope <= 0.2625 + 1e-6, "{max_slope}");
        assert!(max_slope >= 0.2625 * 0.99, "{max_slope}");
        assert!(max_curvature <= 0.03233 + 1e-4, "{max_curvature}");
    }

    #[test]
    fn repeated_path_is_periodic_and_straight_on_the_run_up() {
        let path =
            ReferencePath::repeated_course(DoubleLaneChangeCourse::new(W, 0.08), 150.0, 75.0);
        let period_m = 200.0;
        for step in 0..4000 {
            let x_m = 150.0 + f64::from(step) * 0.1;
            let y_m = path.lateral_m(x_m);
            for repetition in 1..4 {
                let later_m = path.lateral_m(x_m + f64::from(repetition) * period_m);
                assert!((later_m - y_m).abs() < 1e-9, "x {x_m}: {y_m} vs {later_m}");
            }
        }
        for step in 0..1500 {
            assert_eq!(path.lateral_m(f64::from(step) * 0.1), 0.0);
        }
        // Middle of lane 3 in the third repetition: 150 + 2·200 + 57.5 m.
        assert!((path.lateral_m(607.5) - 3.5).abs() < 1e-9);
    }
}
