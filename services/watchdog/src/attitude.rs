//! The platform's attitude as the strokes make it: forward kinematics of the configured
//! mechanism, warm-started, fixed-size, no allocation.
//!
//! The watchdog judges tilt and tilt rate on the strokes, never on the pose a command
//! reports: a buggy IK, a wrong geometry or a foreign publisher can report a neutral pose
//! while it moves the strokes apart. Two uses:
//!
//! - **the command check**: the tilt of the commanded strokes and the tilt rate of the
//!   commanded stroke velocities (through the Jacobian), and whether the pose the command
//!   reports is the pose its strokes make;
//! - **the approved path**: before each step the roll and pitch rates the path wants are
//!   limited (to the rate limit, and to what can still be stopped at
//!   `max_tilt_acceleration_deg_s2` before the tilt limit), and after it the attitude of
//!   the new strokes is verified against the limits themselves.

use efds_config::PlatformParams;
use efds_ik::{dofs, FkSolution, Ik, IkError};
use nalgebra::SMatrix;
use shared_types::{Pose6, MAX_ACTUATORS};

/// Index of roll and pitch in the pose arrays of `efds_ik` (surge, sway, heave, roll,
/// pitch, yaw).
const ROLL: usize = 3;
const PITCH: usize = 4;

/// The attitude of one set of strokes.
#[derive(Debug, Clone, Copy)]
pub struct AttitudeState {
    /// The pose the strokes make (relative to neutral).
    pub pose: Pose6,
    /// d stroke_i / d dof_j at that pose (columns in the mechanism's dof order).
    jacobian: SMatrix<f64, MAX_ACTUATORS, MAX_ACTUATORS>,
}

impl AttitudeState {
    /// max(|roll|, |pitch|), rad.
    pub fn tilt_rad(&self) -> f64 {
        self.pose.roll_rad.abs().max(self.pose.pitch_rad.abs())
    }
}

/// Roll and pitch rates, rad/s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TiltRate {
    /// Roll rate, rad/s.
    pub roll_rad_s: f64,
    /// Pitch rate, rad/s.
    pub pitch_rad_s: f64,
}

/// The attitude limits, SI.
#[derive(Debug, Clone, Copy)]
pub struct AttitudeLimits {
    /// |roll| and |pitch| limit, rad.
    pub tilt_rad: f64,
    /// |roll rate| limit, rad/s.
    pub roll_rate_rad_s: f64,
    /// |pitch rate| limit, rad/s.
    pub pitch_rate_rad_s: f64,
    /// The deceleration of roll and pitch the path plans its stops with, rad/s².
    pub tilt_acceleration_rad_s2: f64,
}

/// Fraction of the rate limits the path aims at (the axes reach the wanted velocities
/// with a small lag; the verification after each step holds the limits themselves).
const RATE_MARGIN: f64 = 0.9;
/// The path plans to stop this far inside the tilt limit, rad (0.02°).
const ANGLE_MARGIN_RAD: f64 = 3.5e-4;

/// Forward kinematics of one mechanism for the watchdog.
#[derive(Debug, Clone)]
pub struct Attitude {
    ik: Ik,
    actuator_count: usize,
    roll_dof: Option<usize>,
    pitch_dof: Option<usize>,
}

impl Attitude {
    /// For the configured `[platform]`.
    pub fn new(platform: &PlatformParams) -> Result<Self, IkError> {
        let ik = Ik::new(platform)?;
        let dof_list = dofs(ik.mechanism());
        Ok(Self {
            actuator_count: ik.actuator_count(),
            roll_dof: dof_list.iter().position(|c| *c == ROLL),
            pitch_dof: dof_list.iter().position(|c| *c == PITCH),
            ik,
        })
    }

    /// The attitude the strokes make; `None` when they have no pose (forward kinematics
    /// did not converge, a stroke is not finite).
    pub fn solve(&mut self, strokes_m: &[f64]) -> Option<AttitudeState> {
        let n = self.actuator_count.min(strokes_m.len());
        match self.ik.forward(&strokes_m[..n]) {
            Ok(FkSolution { pose, jacobian, .. }) => Some(AttitudeState { pose, jacobian }),
            Err(_) => None,
        }
    }

    /// Roll and pitch rates that stroke velocities make at an attitude (J·ṗ = q̇);
    /// `None` when the Jacobian is singular there.
    pub fn tilt_rate(&self, state: &AttitudeState, velocities_m_s: &[f64]) -> Option<TiltRate> {
        let pose_rate = self.dof_rates(state, velocities_m_s)?;
        Some(TiltRate {
            roll_rad_s: self.roll_dof.map_or(0.0, |k| pose_rate[k]),
            pitch_rad_s: self.pitch_dof.map_or(0.0, |k| pose_rate[k]),
        })
    }

    fn dof_rates(
        &self,
        state: &AttitudeState,
        velocities_m_s: &[f64],
    ) -> Option<SMatrix<f64, MAX_ACTUATORS, 1>> {
        let n = self.actuator_count;
        let mut matrix = state.jacobian;
        for k in n..MAX_ACTUATORS {
            matrix[(k, k)] = 1.0;
        }
        let mut q_dot = SMatrix::<f64, MAX_ACTUATORS, 1>::zeros();
        for (i, v) in velocities_m_s.iter().take(n).enumerate() {
            q_dot[i] = *v;
        }
        let rates = matrix.lu().solve(&q_dot)?;
        rates.iter().all(|r| r.is_finite()).then_some(rates)
    }

    /// Limit the roll and pitch rates that the stroke velocities `wanted_m_s` would make
    /// at `state`, changing only their roll and pitch parts (heave and the other degrees
    /// of freedom keep their rates): each rate to `RATE_MARGIN` of its limit, and, while
    /// it tilts further out, to the rate that can still stop at the planned deceleration
    /// before the tilt limit (less a margin). Returns true when it changed anything.
    /// Without a solvable Jacobian the velocities become 0 (the axes then brake).
    pub fn limit_wanted(
        &self,
        state: &AttitudeState,
        limits: &AttitudeLimits,
        wanted_m_s: &mut [f64; MAX_ACTUATORS],
    ) -> bool {
        let n = self.actuator_count;
        let Some(rates) = self.dof_rates(state, &wanted_m_s[..n]) else {
            wanted_m_s.iter_mut().for_each(|v| *v = 0.0);
            return true;
        };
        let stop_limit_rad = (limits.tilt_rad - ANGLE_MARGIN_RAD).max(0.0);
        let allowed = |angle_rad: f64, rate_rad_s: f64, rate_limit_rad_s: f64| -> f64 {
            let cruise = RATE_MARGIN * rate_limit_rad_s;
            let outward = angle_rad * rate_rad_s >= 0.0;
            let cap = if outward {
                let room_rad = (stop_limit_rad - angle_rad.abs()).max(0.0);
                cruise.min((2.0 * limits.tilt_acceleration_rad_s2 * room_rad).sqrt())
            } else {
                cruise
            };
            rate_rad_s.clamp(-cap, cap)
        };
        let mut changed = false;
        for (dof, angle_rad, rate_limit) in [
            (self.roll_dof, state.pose.roll_rad, limits.roll_rate_rad_s),
            (
                self.pitch_dof,
                state.pose.pitch_rad,
                limits.pitch_rate_rad_s,
            ),
        ] {
            let Some(k) = dof else { continue };
            let limited = allowed(angle_rad, rates[k], rate_limit);
            let delta = limited - rates[k];
            if delta != 0.0 {
                changed = true;
                for i in 0..n {
                    wanted_m_s[i] += state.jacobian[(i, k)] * delta;
                }
            }
        }
        changed
    }

    /// True when going from `from` to `to` in `dt_s` keeps the tilt within its limit and
    /// the roll and pitch rates (finite differences of the poses) within theirs.
    pub fn step_within(
        from: &AttitudeState,
        to: &AttitudeState,
        dt_s: f64,
        limits: &AttitudeLimits,
    ) -> bool {
        let roll_rate = (to.pose.roll_rad - from.pose.roll_rad) / dt_s;
        let pitch_rate = (to.pose.pitch_rad - from.pose.pitch_rad) / dt_s;
        // A tilt beyond the limit is allowed only while it comes back.
        let tilt_ok = to.tilt_rad() <= limits.tilt_rad || to.tilt_rad() < from.tilt_rad();
        tilt_ok
            && roll_rate.abs() <= limits.roll_rate_rad_s
            && pitch_rate.abs() <= limits.pitch_rate_rad_s
    }
}
