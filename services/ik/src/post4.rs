//! post4 in the pipeline: the wanted body motion through the inverse comfort model.
//!
//! On the four-post rig the posts move the car's wheels, and the body follows through the
//! tyres and the suspension. The IK stage of a `post4` platform therefore does not place the
//! posts where a rigid body would put its wheels; it asks the car's own inverse comfort model
//! (`efds_ride::inverse4post`, eq. 3.66–3.70) which post heights make the body move as
//! wanted. That model needs the wanted accelerations, and the posts it computes depend on the
//! body motion up to its fourth derivative (the wheel's inertia on the tyre), so the wanted
//! heave, roll and pitch first pass a critically damped fourth-order low-pass (two
//! second-order sections at `[platform] post4_motion_filter_hz`): a step of the wanted
//! tilt rate, which the MCA's rate limiter makes, then asks the posts for a bounded
//! velocity; the second section's states give position, rate and acceleration that fit
//! each other. At rest and for a
//! held pose the result is the rigid placement (the static IK), since the suspension's static
//! deflections do not change when the car is moved as a rigid body.

use efds_ride::comfort7::ComfortParams;
use efds_ride::inverse4post::{BodyMotion, InverseComfort, InverseError};
use shared_types::{Pose6, PoseRate6};

/// The filter's damping ratio (critical: no overshoot of the wanted motion).
const FILTER_DAMPING: f64 = 1.0;

/// The car on the rig: the comfort model's car (docs/four-post-rig.md).
pub fn car() -> ComfortParams {
    efds_ride::rig4post::car_on_rig()
}

/// The dynamic part of post4's IK.
#[derive(Debug, Clone)]
pub(crate) struct RigInverse {
    inverse: InverseComfort,
    dt_s: f64,
    omega_rad_s: f64,
    /// First section: heave, roll, pitch and their rates.
    first: [f64; 3],
    first_rate: [f64; 3],
    /// Second section (the filtered motion): heave, roll, pitch and their rates.
    position: [f64; 3],
    velocity: [f64; 3],
    last_posts_m: [f64; 4],
    started: bool,
}

impl RigInverse {
    pub(crate) fn new(dt_s: f64, filter_hz: f64) -> Result<Self, InverseError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(InverseError::Step { dt_s });
        }
        Ok(Self {
            inverse: InverseComfort::new(car())?,
            dt_s,
            omega_rad_s: 2.0 * std::f64::consts::PI * filter_hz,
            first: [0.0; 3],
            first_rate: [0.0; 3],
            position: [0.0; 3],
            velocity: [0.0; 3],
            last_posts_m: [0.0; 4],
            started: false,
        })
    }

    /// One tick to the wanted pose: the post heights (m from the rig at rest, posts 1 front
    /// left, 2 rear left, 3 front right, 4 rear right) and their velocities. The filter
    /// starts at the first wanted pose (a stage restarted mid-run does not ramp from rest).
    pub(crate) fn step(&mut self, pose: &Pose6) -> Result<([f64; 4], [f64; 4]), InverseError> {
        let wanted = [pose.heave_m, pose.roll_rad, pose.pitch_rad];
        if !self.started {
            self.first = wanted;
            self.position = wanted;
        }
        let w = self.omega_rad_s;
        let section = |input: f64, x: &mut f64, v: &mut f64, dt_s: f64| -> f64 {
            let a = w * w * (input - *x) - 2.0 * FILTER_DAMPING * w * *v;
            // Semi-implicit Euler: the rate first, the position with the new rate.
            *v += dt_s * a;
            *x += dt_s * *v;
            a
        };
        let mut acceleration = [0.0; 3];
        for k in 0..3 {
            section(
                wanted[k],
                &mut self.first[k],
                &mut self.first_rate[k],
                self.dt_s,
            );
            acceleration[k] = section(
                self.first[k],
                &mut self.position[k],
                &mut self.velocity[k],
                self.dt_s,
            );
        }
        let motion = BodyMotion {
            position: self.position,
            velocity: self.velocity,
            acceleration,
        };
        let posts_m = self.inverse.step(&motion, self.dt_s)?;
        let velocities = if self.started {
            std::array::from_fn(|i| (posts_m[i] - self.last_posts_m[i]) / self.dt_s)
        } else {
            [0.0; 4]
        };
        self.started = true;
        self.last_posts_m = posts_m;
        Ok((posts_m, velocities))
    }

    /// The filtered motion the posts are computed for, as a pose and its rate.
    pub(crate) fn filtered(&self) -> (Pose6, PoseRate6) {
        (
            Pose6 {
                heave_m: self.position[0],
                roll_rad: self.position[1],
                pitch_rad: self.position[2],
                ..Pose6::default()
            },
            PoseRate6 {
                heave_m_s: self.velocity[0],
                roll_rad_s: self.velocity[1],
                pitch_rad_s: self.velocity[2],
                ..PoseRate6::default()
            },
        )
    }

    /// Ticks whose wanted motion needed a tyre to pull (a wheel lifting off its post).
    pub(crate) fn lift_off_steps(&self) -> u64 {
        self.inverse.lift_off_steps()
    }
}
