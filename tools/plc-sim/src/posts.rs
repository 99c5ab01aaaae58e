//! The simulated four-post rig (mechanism `post4`): four hydraulic posts, each in its PI
//! position loop (`efds_ride::hydraulic`, eq. 3.35–3.51), with the car standing on them
//! (`efds_ride::rig4post`, the seven-DOF comfort model on the posts' achieved heights).
//!
//! What the PLC of such a rig does with the modes: active, it gives each post's loop the
//! setpoint; hold, the loop holds where the post is; parking, the wanted position ramps to
//! mid-stroke at the parking speed; e-stop, off and fault, the loop holds the position the
//! posts had when the state began (a closed servo valve). The status reports the posts'
//! real positions, which lag the setpoints by the loop's ≈ 1 Hz bandwidth.

use efds_ride::comfort7::ComfortParams;
use efds_ride::hydraulic::PostActuatorParams;
use efds_ride::rig4post::FourPostRig;
use serde::{Deserialize, Serialize};

use crate::actuator::ActuatorState;

/// The posts.
pub const POSTS: usize = 4;

/// What the posts' loops are asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Demand {
    /// The setpoints (active, hold).
    Follow,
    /// Ramping to mid-stroke: the wanted heights now, m from mid-stroke.
    Park([f64; POSTS]),
    /// Holding the heights the stop began at, m from mid-stroke.
    Stop([f64; POSTS]),
}

/// What the simulated rig did over a run, for the report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PostRigSummary {
    /// The largest |post height| from mid-stroke, m.
    pub max_post_offset_m: f64,
    /// The largest |post velocity|, m/s.
    pub max_post_speed_m_s: f64,
    /// The largest |heave| of the car's body, m.
    pub max_body_heave_m: f64,
    /// The largest |roll| of the car's body, rad.
    pub max_body_roll_rad: f64,
    /// The largest |pitch| of the car's body, rad.
    pub max_body_pitch_rad: f64,
    /// Controller steps of any post at its ±1 V valve limit.
    pub saturated_steps: u64,
}

/// The rig and what its loops are told.
#[derive(Debug, Clone)]
pub struct PostRig {
    rig: FourPostRig,
    middle_m: f64,
    demand: Demand,
    summary: PostRigSummary,
}

/// The post stroke the simulator's stroke range must equal, m.
pub fn post_stroke_m() -> f64 {
    PostActuatorParams::default().stroke_m
}

impl PostRig {
    /// The car at rest on four posts at mid-stroke (`middle_m`, the stroke of the
    /// protocol's range there), the posts' velocity feed-forward at `feedforward_gain`
    /// (0: the dissertation's PI loop).
    pub fn new(car: ComfortParams, middle_m: f64, feedforward_gain: f64) -> Self {
        let post = PostActuatorParams {
            velocity_feedforward_gain: feedforward_gain,
            ..PostActuatorParams::default()
        };
        Self {
            rig: FourPostRig::new(car, post),
            middle_m,
            demand: Demand::Follow,
            summary: PostRigSummary::default(),
        }
    }

    fn stepped(&mut self, wanted: [f64; POSTS], dt_s: f64) {
        self.rig.step(wanted, dt_s);
        let s = &mut self.summary;
        for (height, velocity) in self
            .rig
            .post_heights_m()
            .iter()
            .zip(self.rig.post_velocities_m_s())
        {
            s.max_post_offset_m = s.max_post_offset_m.max(height.abs());
            s.max_post_speed_m_s = s.max_post_speed_m_s.max(velocity.abs());
        }
        let car = self.rig.car();
        s.max_body_heave_m = s.max_body_heave_m.max(car.heave_m().abs());
        s.max_body_roll_rad = s.max_body_roll_rad.max(car.roll_rad().abs());
        s.max_body_pitch_rad = s.max_body_pitch_rad.max(car.pitch_rad().abs());
        s.saturated_steps = self.rig.saturated_steps();
    }

    /// What the rig did so far.
    pub fn summary(&self) -> PostRigSummary {
        self.summary
    }

    fn heights(&self) -> [f64; POSTS] {
        self.rig.post_heights_m()
    }

    /// One step of `dt_s` following the setpoints `target_m` (strokes).
    pub fn follow(&mut self, target_m: &[f64], dt_s: f64) {
        self.demand = Demand::Follow;
        let wanted = std::array::from_fn(|i| target_m.get(i).map_or(0.0, |t| t - self.middle_m));
        self.stepped(wanted, dt_s);
    }

    /// One step of `dt_s` parking: the wanted heights ramp to mid-stroke at `speed_m_s`.
    pub fn park(&mut self, speed_m_s: f64, dt_s: f64) {
        let mut wanted = match self.demand {
            Demand::Park(wanted) => wanted,
            Demand::Follow | Demand::Stop(_) => self.heights(),
        };
        let step_m = speed_m_s * dt_s;
        for w in &mut wanted {
            *w -= w.clamp(-step_m, step_m);
        }
        self.demand = Demand::Park(wanted);
        self.stepped(wanted, dt_s);
    }

    /// One step of `dt_s` stopped (e-stop, off, fault): the loops hold the heights the stop
    /// began at.
    pub fn stop(&mut self, dt_s: f64) {
        let held = match self.demand {
            Demand::Stop(held) => held,
            Demand::Follow | Demand::Park(_) => self.heights(),
        };
        self.demand = Demand::Stop(held);
        self.stepped(held, dt_s);
    }

    /// The posts as actuators: strokes (middle + height) and velocities.
    pub fn write_actuators(&self, actuators: &mut [ActuatorState]) {
        let heights = self.heights();
        let velocities = self.rig.post_velocities_m_s();
        for (i, actuator) in actuators.iter_mut().take(POSTS).enumerate() {
            actuator.stroke_m = self.middle_m + heights[i];
            actuator.velocity_m_s = velocities[i];
        }
    }

    /// The rig (the car's body motion, the posts).
    pub fn rig(&self) -> &FourPostRig {
        &self.rig
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DT_S: f64 = 0.001;

    fn strokes(rig: &PostRig) -> [f64; POSTS] {
        let mut actuators = [ActuatorState::at_rest(0.0); POSTS];
        rig.write_actuators(&mut actuators);
        actuators.map(|a| a.stroke_m)
    }

    #[test]
    fn the_posts_follow_a_slow_setpoint_and_park_at_the_parking_speed() {
        let middle_m = 0.125;
        let mut rig = PostRig::new(ComfortParams::default(), middle_m, 0.0);
        assert_eq!(strokes(&rig), [middle_m; POSTS]);
        // 30 mm up, held for 10 s: the PI loop's integral takes the posts there.
        let target = [middle_m + 0.03; POSTS];
        for _ in 0..10_000 {
            rig.follow(&target, DT_S);
        }
        for s in strokes(&rig) {
            assert!((s - target[0]).abs() < 5e-4, "{s}");
        }
        // The car stands on them: its heave follows the posts (within a millimetre once settled).
        assert!((rig.rig().car().heave_m() - 0.03).abs() < 1e-3);
        let summary = rig.summary();
        assert!(
            (summary.max_post_offset_m - 0.03).abs() < 3e-3,
            "{summary:?}"
        );
        assert!(
            summary.max_body_heave_m >= 0.029 && summary.max_body_roll_rad < 1e-6,
            "{summary:?}"
        );
        // Parking at 10 mm/s: after 1 s the posts have come down about 10 mm (the loop lags
        // the ramp by its velocity error), and no post ever moves faster than the ramp by
        // more than the loop's overshoot.
        let mut fastest = 0.0_f64;
        for _ in 0..1000 {
            rig.park(0.01, DT_S);
            fastest = fastest.max(rig.rig().post_velocities_m_s()[0].abs());
        }
        let down_m = target[0] - strokes(&rig)[0];
        assert!(down_m > 0.005 && down_m < 0.0105, "{down_m}");
        assert!(fastest < 0.015, "{fastest}");
        for _ in 0..10_000 {
            rig.park(0.01, DT_S);
        }
        for s in strokes(&rig) {
            assert!((s - middle_m).abs() < 5e-4, "{s}");
        }
    }

    #[test]
    fn a_stop_holds_where_the_posts_were() {
        let middle_m = 0.125;
        let mut rig = PostRig::new(ComfortParams::default(), middle_m, 0.0);
        let target = [middle_m + 0.1, middle_m, middle_m, middle_m + 0.1];
        for _ in 0..300 {
            rig.follow(&target, DT_S);
        }
        let at_stop = strokes(&rig);
        assert!(at_stop[0] > middle_m + 0.01, "{at_stop:?}");
        for _ in 0..3000 {
            rig.stop(DT_S);
        }
        // The loop brakes the moving posts: they end within a few mm of where the stop began,
        // far from the setpoint they were heading for.
        for (s, a) in strokes(&rig).iter().zip(at_stop) {
            assert!((s - a).abs() < 0.01, "{s} vs {a}");
        }
        assert!(strokes(&rig)[0] < target[0] - 0.03);
    }
}
