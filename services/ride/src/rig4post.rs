//! The four-post rig as a plant: four hydraulic posts ([`crate::hydraulic::PostActuator`])
//! each carrying its corner of the car, and the car itself (the seven-DOF
//! [`crate::comfort7::ComfortModel`]) standing on the posts' achieved heights.
//!
//! What `road-report --rig`, plc-sim's simulated rig and `replay` of a `post4` platform
//! step: wanted post heights in (m, up from the rig at rest, order 1 front left, 2 rear
//! left, 3 front right, 4 rear right), the posts' achieved heights and the car's body
//! motion out. Each post carries its corner's static weight (body share plus wheel); the
//! variation of the tyre force is not fed back into the posts (docs/four-post-rig.md).

use crate::comfort7::{ComfortModel, ComfortParams};
use crate::hydraulic::{PostActuator, PostActuatorParams};

/// The car standing on the rig: the seven-DOF comfort model's car (docs/models.md §4.2), the
/// one the IK stage's inverse comfort model and plc-sim's simulated rig both use.
pub fn car_on_rig() -> ComfortParams {
    ComfortParams::default()
}

/// The posts and the car on them.
#[derive(Debug, Clone, PartialEq)]
pub struct FourPostRig {
    posts: [PostActuator; 4],
    car: ComfortModel,
    achieved_m: [f64; 4],
}

impl FourPostRig {
    /// At rest: every post at mid-stroke, the car standing level on them.
    pub fn new(car: ComfortParams, post: PostActuatorParams) -> Self {
        let corner_kg = car.corner_body_mass_kg();
        Self {
            posts: std::array::from_fn(|i| {
                PostActuator::carrying(post, corner_kg[i] + car.wheel_mass_kg)
            }),
            car: ComfortModel::new(car),
            achieved_m: [0.0; 4],
        }
    }

    /// One step of `dt_s` towards the wanted post heights: each post's loop and
    /// hydraulics, then the car over the step on the posts' path (start, middle, end).
    /// Returns the achieved post heights at the end of the step.
    pub fn step(&mut self, wanted_m: [f64; 4], dt_s: f64) -> [f64; 4] {
        let before = self.achieved_m;
        for (i, post) in self.posts.iter_mut().enumerate() {
            post.step(wanted_m[i], dt_s);
            self.achieved_m[i] = post.position_m();
        }
        let middle: [f64; 4] = std::array::from_fn(|i| 0.5 * (before[i] + self.achieved_m[i]));
        self.car
            .step_with_road(before, middle, self.achieved_m, dt_s);
        self.achieved_m
    }

    /// The posts' heights, m (up from the rig at rest).
    pub fn post_heights_m(&self) -> [f64; 4] {
        self.achieved_m
    }

    /// The posts' velocities, m/s.
    pub fn post_velocities_m_s(&self) -> [f64; 4] {
        std::array::from_fn(|i| self.posts[i].velocity_m_s())
    }

    /// The car standing on the posts (its body motion, seat point, tyre forces).
    pub fn car(&self) -> &ComfortModel {
        &self.car
    }

    /// The posts.
    pub fn posts(&self) -> &[PostActuator; 4] {
        &self.posts
    }

    /// Controller steps of any post at the ±1 V limit.
    pub fn saturated_steps(&self) -> u64 {
        self.posts.iter().map(PostActuator::saturated_steps).sum()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const DT_S: f64 = 1e-3;

    #[test]
    fn a_rig_at_rest_stays_at_rest() {
        let mut rig = FourPostRig::new(ComfortParams::default(), PostActuatorParams::default());
        for _ in 0..2000 {
            rig.step([0.0; 4], DT_S);
        }
        for h in rig.post_heights_m() {
            assert!(h.abs() < 1e-5, "post drifted to {h} m at rest");
        }
        assert!(rig.car().heave_m().abs() < 1e-5, "{}", rig.car().heave_m());
    }

    #[test]
    fn a_slow_rigid_lift_and_roll_moves_the_car_with_the_posts() {
        // 30 mm up on the left posts, 20 mm on the right: after 6 s every post is within a
        // millimetre (the PI loop's slow integral), and the car stands where a rigid body
        // on the achieved heights would: heave at the centre of gravity (front and rear
        // weighted by the lever arms), roll asin((left − right) / track), positive with the
        // left up.
        let params = ComfortParams::default();
        let mut rig = FourPostRig::new(params, PostActuatorParams::default());
        let wanted = [0.03, 0.03, 0.02, 0.02];
        for _ in 0..6000 {
            rig.step(wanted, DT_S);
        }
        let h = rig.post_heights_m();
        for (h, w) in h.iter().zip(wanted) {
            assert!((h - w).abs() < 1e-3, "post at {h} m, wanted {w} m");
        }
        let (a, b) = (params.cg_to_front_axle_m, params.cg_to_rear_axle_m);
        let at_cg = |front: f64, rear: f64| (b * front + a * rear) / (a + b);
        let left = at_cg(h[0], h[1]);
        let right = at_cg(h[2], h[3]);
        let expected_roll = ((left - right) / params.track_width_m).asin();
        let roll = rig.car().roll_rad();
        assert!(
            (roll - expected_roll).abs() < 0.01 * expected_roll.abs(),
            "roll {roll} rad, expected {expected_roll} rad"
        );
        let heave = rig.car().heave_m();
        let expected_heave = 0.5 * (left + right);
        assert!(
            (heave - expected_heave).abs() < 1e-4,
            "heave {heave} m, expected {expected_heave} m"
        );
        let expected_pitch = ((0.5 * (h[0] + h[2]) - 0.5 * (h[1] + h[3])) / (a + b)).asin();
        let pitch = -rig.car().pitch_rad();
        assert!(
            (pitch - expected_pitch).abs() < 1e-4,
            "nose-up pitch {pitch} rad, expected {expected_pitch} rad"
        );
    }
}
