//! Closed tracks made of straights and circular arcs, for the scenarios that turn for
//! real: the ISO 4138 steady-state circle (one full arc) and the city loop (a square of
//! four straights joined by four left turns).
//!
//! A track is parametrised by its arc length s (m, 0 at the start, wrapping at the track's
//! length). The driver needs two things from it: the point nearest the vehicle (where am
//! I along the track, how far off) and the point at a given s (the pure-pursuit aim point).
//! Both are closed-form per segment, over a fixed array of segments: no allocation.

use std::f64::consts::PI;

/// Most segments a track holds.
pub const MAX_SEGMENTS: usize = 8;

/// A straight or a circular arc, with its start pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start point, world m.
    pub start: [f64; 2],
    /// Heading at the start, rad.
    pub heading_rad: f64,
    /// Length along the path, m (> 0).
    pub length_m: f64,
    /// Curvature, 1/m: 0 for a straight, > 0 for a left turn, < 0 for a right turn.
    pub curvature_1_m: f64,
}

impl Segment {
    /// The point and heading at distance `d_m` (0 … length) along the segment.
    pub fn pose_at(&self, d_m: f64) -> ([f64; 2], f64) {
        let [x0, y0] = self.start;
        let k = self.curvature_1_m;
        if k == 0.0 {
            let (sin, cos) = self.heading_rad.sin_cos();
            ([x0 + d_m * cos, y0 + d_m * sin], self.heading_rad)
        } else {
            let heading = self.heading_rad + k * d_m;
            let x = x0 + (heading.sin() - self.heading_rad.sin()) / k;
            let y = y0 - (heading.cos() - self.heading_rad.cos()) / k;
            ([x, y], heading)
        }
    }

    /// The distance along the segment (clamped to it) of the point nearest `p`, and the
    /// squared distance from `p` to that point.
    fn nearest(&self, p: [f64; 2]) -> (f64, f64) {
        let k = self.curvature_1_m;
        let d_m = if k == 0.0 {
            let (sin, cos) = self.heading_rad.sin_cos();
            ((p[0] - self.start[0]) * cos + (p[1] - self.start[1]) * sin).clamp(0.0, self.length_m)
        } else {
            // Centre of the arc; the angle of p around it, measured from the start point
            // in the direction of travel.
            let radius = 1.0 / k;
            let (sin, cos) = self.heading_rad.sin_cos();
            let centre = [self.start[0] - radius * sin, self.start[1] + radius * cos];
            let start_angle = (self.start[1] - centre[1]).atan2(self.start[0] - centre[0]);
            let p_angle = (p[1] - centre[1]).atan2(p[0] - centre[0]);
            let swept = (p_angle - start_angle) * k.signum();
            let swept = swept.rem_euclid(2.0 * PI);
            let along_m = swept * radius.abs();
            if along_m <= self.length_m {
                along_m
            } else {
                // Beyond the arc's end: the nearer of its two ends.
                let to_end = distance_squared(self.pose_at(self.length_m).0, p);
                let to_start = distance_squared(self.start, p);
                if to_end <= to_start {
                    self.length_m
                } else {
                    0.0
                }
            }
        };
        (d_m, distance_squared(self.pose_at(d_m).0, p))
    }
}

fn distance_squared(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// A closed track of up to [`MAX_SEGMENTS`] segments, each starting where the previous ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    segments: [Segment; MAX_SEGMENTS],
    /// Track distance at the start of each segment, m.
    starts_m: [f64; MAX_SEGMENTS],
    count: usize,
    length_m: f64,
}

/// Where a point is relative to a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPosition {
    /// Track distance of the nearest point, m, in [0, length).
    pub s_m: f64,
    /// Signed distance from the track, m: positive to the left of the direction of travel.
    pub lateral_m: f64,
    /// Curvature of the track there, 1/m.
    pub curvature_1_m: f64,
}

impl Track {
    /// A track from a start pose and the (length, curvature) of each piece, in order; the
    /// pieces beyond [`MAX_SEGMENTS`] are ignored. Zero or negative lengths are skipped.
    fn from_pieces(start: [f64; 2], heading_rad: f64, pieces: &[(f64, f64)]) -> Self {
        let filler = Segment {
            start,
            heading_rad,
            length_m: 1.0,
            curvature_1_m: 0.0,
        };
        let mut track = Self {
            segments: [filler; MAX_SEGMENTS],
            starts_m: [0.0; MAX_SEGMENTS],
            count: 0,
            length_m: 0.0,
        };
        let (mut point, mut heading) = (start, heading_rad);
        for &(length_m, curvature_1_m) in pieces.iter().take(MAX_SEGMENTS) {
            if length_m.is_nan() || length_m <= 0.0 {
                continue;
            }
            let segment = Segment {
                start: point,
                heading_rad: heading,
                length_m,
                curvature_1_m,
            };
            track.segments[track.count] = segment;
            track.starts_m[track.count] = track.length_m;
            track.count += 1;
            track.length_m += length_m;
            (point, heading) = segment.pose_at(length_m);
        }
        track
    }

    /// A full circle of `radius_m`, turning left, starting at the origin heading +x (its
    /// centre is at (0, radius)): where a car standing at the origin already is.
    pub fn circle(radius_m: f64) -> Self {
        Self::from_pieces(
            [0.0, 0.0],
            0.0,
            &[(2.0 * PI * radius_m.abs(), 1.0 / radius_m.abs())],
        )
    }

    /// A square loop that fits a square of side `block_m`: four straights of
    /// `block_m − 2·corner_radius_m` joined by four left quarter turns of
    /// `corner_radius_m`, starting at the origin heading +x at the start of the first
    /// straight (the square spans x = −r … block − r, y = 0 … block).
    pub fn square_loop(block_m: f64, corner_radius_m: f64) -> Self {
        let straight_m = block_m - 2.0 * corner_radius_m;
        let turn_m = 0.5 * PI * corner_radius_m;
        let k = 1.0 / corner_radius_m;
        Self::from_pieces(
            [0.0, 0.0],
            0.0,
            &[
                (straight_m, 0.0),
                (turn_m, k),
                (straight_m, 0.0),
                (turn_m, k),
                (straight_m, 0.0),
                (turn_m, k),
                (straight_m, 0.0),
                (turn_m, k),
            ],
        )
    }

    /// The track's length, m.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// The segments, in order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments[..self.count]
    }

    /// Track distance at the start of segment `index`, m.
    pub fn segment_start_m(&self, index: usize) -> f64 {
        self.starts_m[index.min(self.count.saturating_sub(1))]
    }

    fn locate(&self, s_m: f64) -> (usize, f64) {
        let s_m = if self.length_m > 0.0 {
            s_m.rem_euclid(self.length_m)
        } else {
            0.0
        };
        let mut index = 0;
        for i in 0..self.count {
            if self.starts_m[i] <= s_m {
                index = i;
            }
        }
        (index, s_m - self.starts_m[index])
    }

    /// The point and heading at track distance `s_m` (wrapped onto the track).
    pub fn pose_at(&self, s_m: f64) -> ([f64; 2], f64) {
        let (index, d_m) = self.locate(s_m);
        self.segments[index].pose_at(d_m.min(self.segments[index].length_m))
    }

    /// The curvature at track distance `s_m`, 1/m.
    pub fn curvature_at(&self, s_m: f64) -> f64 {
        self.segments[self.locate(s_m).0].curvature_1_m
    }

    /// The nearest point of the track to `p`.
    pub fn position_of(&self, p: [f64; 2]) -> TrackPosition {
        let mut best = (0, 0.0, f64::INFINITY);
        for (index, segment) in self.segments().iter().enumerate() {
            let (d_m, dist2) = segment.nearest(p);
            if dist2 < best.2 {
                best = (index, d_m, dist2);
            }
        }
        let (index, d_m, dist2) = best;
        let segment = &self.segments[index];
        let (point, heading) = segment.pose_at(d_m);
        // Left of the direction of travel: the cross product of the tangent and (p − point).
        let cross = heading.cos() * (p[1] - point[1]) - heading.sin() * (p[0] - point[0]);
        let distance_m = if dist2.is_finite() { dist2.sqrt() } else { 0.0 };
        let s_m = self.starts_m[index] + d_m;
        TrackPosition {
            s_m: if s_m >= self.length_m { 0.0 } else { s_m },
            lateral_m: distance_m.copysign(cross),
            curvature_1_m: segment.curvature_1_m,
        }
    }

    /// The pure-pursuit aim point: the first point ahead of the nearest point to `p` (in
    /// the direction of travel) that is `look_ahead_m` from `p`; the nearest point itself
    /// when `p` is farther than that from the track.
    pub fn aim_point(&self, p: [f64; 2], look_ahead_m: f64) -> [f64; 2] {
        let here = self.position_of(p);
        let look2 = look_ahead_m * look_ahead_m;
        let distance2 = |s_m: f64| distance_squared(self.pose_at(s_m).0, p);
        if distance2(here.s_m) >= look2 {
            return self.pose_at(here.s_m).0;
        }
        // March ahead in steps of a tenth of the look-ahead until the distance reaches it
        // (at most 3 look-aheads of track: on any track of this module it is reached well
        // before), then bisect.
        let step_m = 0.1 * look_ahead_m;
        let (mut low_m, mut high_m) = (here.s_m, here.s_m);
        for _ in 0..30 {
            high_m += step_m;
            if distance2(high_m) >= look2 {
                break;
            }
            low_m = high_m;
        }
        for _ in 0..40 {
            let middle_m = 0.5 * (low_m + high_m);
            if distance2(middle_m) < look2 {
                low_m = middle_m;
            } else {
                high_m = middle_m;
            }
        }
        self.pose_at(high_m).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_closes_and_projects_onto_its_radius() {
        let track = Track::circle(40.0);
        assert!((track.length_m() - 80.0 * PI).abs() < 1e-12);
        // A quarter round: at (40, 40) heading +y; half round: (0, 80) heading −x.
        let (p, h) = track.pose_at(20.0 * PI);
        assert!(
            (p[0] - 40.0).abs() < 1e-9 && (p[1] - 40.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((h - 0.5 * PI).abs() < 1e-12);
        let (p, _) = track.pose_at(40.0 * PI);
        assert!(p[0].abs() < 1e-9 && (p[1] - 80.0).abs() < 1e-9, "{p:?}");
        let (p, _) = track.pose_at(80.0 * PI + 1e-9);
        assert!(p[0].abs() < 1e-6 && p[1].abs() < 1e-6, "{p:?}");
        // A point 1 m outside the circle at angle 30° past the start: s = R·30° and
        // 1 m to the right of the direction of travel; inside: to the left.
        let angle = 30.0_f64.to_radians();
        let outside = [41.0 * angle.sin(), 40.0 - 41.0 * angle.cos()];
        let position = track.position_of(outside);
        assert!((position.s_m - 40.0 * angle).abs() < 1e-9, "{position:?}");
        assert!((position.lateral_m + 1.0).abs() < 1e-9, "{position:?}");
        let inside = [39.0 * angle.sin(), 40.0 - 39.0 * angle.cos()];
        assert!((track.position_of(inside).lateral_m - 1.0).abs() < 1e-9);
        assert!((position.curvature_1_m - 1.0 / 40.0).abs() < 1e-15);
    }

    #[test]
    fn square_loop_has_the_closed_form_length_and_closes() {
        // 4 straights of 120 − 24 = 96 m and four quarter turns of 12 m: 384 + 24π m.
        let track = Track::square_loop(120.0, 12.0);
        assert!((track.length_m() - (384.0 + 24.0 * PI)).abs() < 1e-9);
        let (end, heading) = track.segments()[7].pose_at(track.segments()[7].length_m);
        assert!(end[0].abs() < 1e-9 && end[1].abs() < 1e-9, "{end:?}");
        assert!((heading - 2.0 * PI).abs() < 1e-12);
        // The loop fits the square x = −12 … 108, y = 0 … 120: the third straight runs
        // from (96, 120) towards −x, so 48 m along it is (48, 120).
        let (p, h) = track.pose_at(track.segment_start_m(4) + 48.0);
        assert!(
            (p[0] - 48.0).abs() < 1e-9 && (p[1] - 120.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((h - PI).abs() < 1e-12);
        // Projection: 2 m to the right of the far side (outside the square) at x = 60.
        let position = track.position_of([60.0, 122.0]);
        assert!((position.lateral_m + 2.0).abs() < 1e-9, "{position:?}");
        assert!((position.s_m - (track.segment_start_m(4) + 36.0)).abs() < 1e-9);
    }

    #[test]
    fn aim_point_is_on_the_track_at_the_look_ahead_distance() {
        let track = Track::circle(40.0);
        // On the circle at the start, l_d = 10 m: the chord of 10 m, angle 2·asin(10/80).
        let aim = track.aim_point([0.0, 0.0], 10.0);
        let angle = 2.0 * (10.0_f64 / 80.0).asin();
        assert!((aim[0] - 40.0 * angle.sin()).abs() < 1e-6, "{aim:?}");
        assert!(
            (aim[1] - 40.0 * (1.0 - angle.cos())).abs() < 1e-6,
            "{aim:?}"
        );
        // Far off the track: the nearest point.
        let aim = track.aim_point([0.0, -20.0], 10.0);
        assert!(aim[0].abs() < 1e-9 && aim[1].abs() < 1e-9, "{aim:?}");
    }
}
