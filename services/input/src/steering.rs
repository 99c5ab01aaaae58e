//! The scripted driver's steering: a pure-pursuit path follower and the steering wheel it
//! turns, with its angle and rate limits.
//!
//! Pure pursuit (Coulter 1992): the driver aims at the point of the path a look-ahead
//! distance `l_d = max(min_preview, v · preview_time)` away and steers the circular arc
//! from its position, tangent to its heading, through that point:
//!
//! ```text
//! δ = atan(2 · L · sin α / l),   α = bearing of the aim point − heading
//! ```
//!
//! with L the wheelbase the driver assumes and l the distance to the aim point. On a
//! circle the arc is the path itself, so a kinematic vehicle follows curves of constant
//! curvature without a steady-state error; the preview time sets the closed loop's
//! bandwidth (ω ≈ √2·v/l_d, damping ≈ 0.7 for the linearised kinematic loop).

use std::f64::consts::PI;

use crate::course::ReferencePath;

/// Where the vehicle is, as the driver sees it (world frame, m and rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehiclePose {
    /// World x, m.
    pub x_m: f64,
    /// World y (left), m.
    pub y_m: f64,
    /// Heading, rad, positive left.
    pub yaw_rad: f64,
    /// Speed along the heading, m/s.
    pub speed_m_s: f64,
    /// Yaw rate, rad/s, positive left; `None`: not known (no yaw-rate feedback).
    pub yaw_rate_rad_s: Option<f64>,
}

/// The pure-pursuit law.
#[derive(Debug, Clone, PartialEq)]
pub struct PurePursuit {
    /// Wheelbase assumed by the driver, m.
    pub wheelbase_m: f64,
    /// Look-ahead time, s.
    pub preview_time_s: f64,
    /// Smallest look-ahead distance, m (> 0).
    pub min_preview_m: f64,
    /// Gain of the yaw-rate feedback on the commanded curvature (0 = plain pure pursuit).
    pub yaw_rate_gain: f64,
}

impl PurePursuit {
    /// The look-ahead distance at `speed_m_s`, m.
    pub fn look_ahead_m(&self, speed_m_s: f64) -> f64 {
        (speed_m_s.abs() * self.preview_time_s).max(self.min_preview_m)
    }

    /// The road-wheel angle that steers `pose` onto `path`, rad, positive left, in (−π/2, π/2).
    pub fn road_wheel_angle_rad(&self, path: &ReferencePath, pose: &VehiclePose) -> f64 {
        let look_ahead_m = self.look_ahead_m(pose.speed_m_s);
        let (aim_x_m, aim_y_m) = aim_point(path, pose, look_ahead_m);
        let (dx_m, dy_m) = (aim_x_m - pose.x_m, aim_y_m - pose.y_m);
        let distance_m = dx_m.hypot(dy_m).max(1e-3);
        let alpha_rad = wrap_angle_rad(dy_m.atan2(dx_m) - pose.yaw_rad);
        let curvature_1_m = 2.0 * alpha_rad.sin() / distance_m;
        // The curvature the car drives now, r/v; pushing against the difference gives the
        // loop the phase lead a car with tyre lag and understeer needs (at low speed r/v is
        // meaningless and the feedback is off).
        let feedback_1_m = match pose.yaw_rate_rad_s {
            Some(yaw_rate_rad_s) if pose.speed_m_s.abs() > 1.0 && yaw_rate_rad_s.is_finite() => {
                self.yaw_rate_gain * (curvature_1_m - yaw_rate_rad_s / pose.speed_m_s)
            }
            _ => 0.0,
        };
        (self.wheelbase_m * (curvature_1_m + feedback_1_m)).atan()
    }
}

/// The point of `path` ahead of the vehicle (larger world x) at `look_ahead_m` from it; the
/// point of the path beside the vehicle when the vehicle is farther than that from the path.
fn aim_point(path: &ReferencePath, pose: &VehiclePose, look_ahead_m: f64) -> (f64, f64) {
    if let ReferencePath::Track(track) = path {
        let [x_m, y_m] = track.aim_point([pose.x_m, pose.y_m], look_ahead_m);
        return (x_m, y_m);
    }
    let distance_squared = |x_m: f64| {
        let dy_m = path.lateral_m(x_m) - pose.y_m;
        (x_m - pose.x_m).powi(2) + dy_m * dy_m
    };
    let look_ahead_squared = look_ahead_m * look_ahead_m;
    if distance_squared(pose.x_m) >= look_ahead_squared {
        return (pose.x_m, path.lateral_m(pose.x_m));
    }
    // The distance is below l_d at the vehicle's x and at least l_d at x + l_d: bisection
    // finds the crossing to well below a millimetre in 40 halvings.
    let (mut low_m, mut high_m) = (pose.x_m, pose.x_m + look_ahead_m);
    for _ in 0..40 {
        let middle_m = 0.5 * (low_m + high_m);
        if distance_squared(middle_m) < look_ahead_squared {
            low_m = middle_m;
        } else {
            high_m = middle_m;
        }
    }
    (high_m, path.lateral_m(high_m))
}

/// `angle` wrapped to [−π, π), rad.
fn wrap_angle_rad(angle_rad: f64) -> f64 {
    (angle_rad + PI).rem_euclid(2.0 * PI) - PI
}

/// The steering wheel the scripted driver turns: road-wheel angle × steering ratio, limited
/// in angle and in rate.
#[derive(Debug, Clone, PartialEq)]
pub struct SteeringWheel {
    steering_ratio: f64,
    max_angle_rad: f64,
    rate_limit_rad_s: f64,
    angle_rad: f64,
}

impl SteeringWheel {
    /// A centred wheel; `steering_ratio` = steering-wheel angle / road-wheel angle.
    pub fn new(steering_ratio: f64, max_angle_rad: f64, rate_limit_rad_s: f64) -> Self {
        Self {
            steering_ratio,
            max_angle_rad,
            rate_limit_rad_s,
            angle_rad: 0.0,
        }
    }

    /// Put the wheel at `angle_rad` (clamped to the angle limit), as an open-loop
    /// manoeuvre does; a non-finite angle leaves it where it is.
    pub fn set_angle_rad(&mut self, angle_rad: f64) -> f64 {
        if angle_rad.is_finite() {
            self.angle_rad = angle_rad.clamp(-self.max_angle_rad, self.max_angle_rad);
        }
        self.angle_rad
    }

    /// The current steering-wheel angle, rad, positive left.
    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }

    /// Turn towards the wheel angle for `road_wheel_angle_rad`, as far as the rate limit
    /// allows in `dt_s`; returns the new steering-wheel angle, rad.
    pub fn turn_towards(&mut self, road_wheel_angle_rad: f64, dt_s: f64) -> f64 {
        self.turn_to_wheel_angle(road_wheel_angle_rad * self.steering_ratio, dt_s)
    }

    /// Turn towards the steering-wheel angle `wanted_rad`, as far as the rate limit allows in
    /// `dt_s`; returns the new steering-wheel angle, rad.
    pub fn turn_to_wheel_angle(&mut self, wanted_rad: f64, dt_s: f64) -> f64 {
        let wanted_rad = wanted_rad.clamp(-self.max_angle_rad, self.max_angle_rad);
        if !wanted_rad.is_finite() {
            return self.angle_rad;
        }
        let max_change_rad = self.rate_limit_rad_s * dt_s.max(0.0);
        self.angle_rad += (wanted_rad - self.angle_rad).clamp(-max_change_rad, max_change_rad);
        self.angle_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight() -> ReferencePath {
        ReferencePath::Straight { lateral_m: 0.0 }
    }

    #[test]
    fn pure_pursuit_aims_at_the_look_ahead_point() {
        let pursuit = PurePursuit {
            wheelbase_m: 2.5,
            preview_time_s: 0.5,
            min_preview_m: 4.0,
            yaw_rate_gain: 1.0,
        };
        assert_eq!(pursuit.look_ahead_m(20.0), 10.0);
        assert_eq!(pursuit.look_ahead_m(2.0), 4.0);
        // 1 m to the right of a straight path, aligned, at 20 m/s (l_d = 10 m): the aim
        // point is (√99, 0) from (0, −1), so sin α = 1/10 and δ = atan(2·2.5·0.1/10).
        let pose = VehiclePose {
            x_m: 0.0,
            y_m: -1.0,
            yaw_rad: 0.0,
            speed_m_s: 20.0,
            yaw_rate_rad_s: None,
        };
        let steer_rad = pursuit.road_wheel_angle_rad(&straight(), &pose);
        assert!((steer_rad - 0.05_f64.atan()).abs() < 1e-9, "{steer_rad}");
        // On the path but heading 0.1 rad to the left: α = −0.1, δ = atan(2·2.5·sin(−0.1)/10).
        let pose = VehiclePose {
            y_m: 0.0,
            yaw_rad: 0.1,
            ..pose
        };
        let steer_rad = pursuit.road_wheel_angle_rad(&straight(), &pose);
        let expected_rad = (-0.5 * 0.1_f64.sin()).atan();
        assert!((steer_rad - expected_rad).abs() < 1e-9, "{steer_rad}");
    }

    #[test]
    fn far_off_the_path_the_driver_steers_at_it_across() {
        let pursuit = PurePursuit {
            wheelbase_m: 2.5,
            preview_time_s: 0.5,
            min_preview_m: 4.0,
            yaw_rate_gain: 1.0,
        };
        // 10 m to the right of the path, aligned, at 5 m/s (l_d 4 m): the aim point is
        // straight to the left, α = π/2, δ = atan(2·2.5/10) = atan(0.5).
        let pose = VehiclePose {
            x_m: 0.0,
            y_m: -10.0,
            yaw_rad: 0.0,
            speed_m_s: 5.0,
            yaw_rate_rad_s: None,
        };
        let steer_rad = pursuit.road_wheel_angle_rad(&straight(), &pose);
        assert!((steer_rad - 0.5_f64.atan()).abs() < 1e-12, "{steer_rad}");
    }

    #[test]
    fn wheel_is_limited_in_angle_and_rate() {
        // Ratio 16, limit 540° = 3π rad, 360°/s = 2π rad/s: in 20 ms at most 0.04π rad.
        let mut wheel = SteeringWheel::new(16.0, 3.0 * PI, 2.0 * PI);
        let angle_rad = wheel.turn_towards(1.0, 0.02);
        assert!((angle_rad - 0.04 * PI).abs() < 1e-15);
        for _ in 0..200 {
            wheel.turn_towards(1.0, 0.02);
        }
        assert_eq!(wheel.angle_rad(), 3.0 * PI);
        // 0.01 rad of road wheel = 0.16 rad of wheel: reached once the rate allows.
        for _ in 0..200 {
            wheel.turn_towards(0.01, 0.02);
        }
        assert!((wheel.angle_rad() - 0.16).abs() < 1e-12);
        assert_eq!(wheel.turn_towards(f64::NAN, 0.02), wheel.angle_rad());
    }
}
