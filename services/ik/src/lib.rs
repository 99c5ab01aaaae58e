//! # EFDS inverse kinematics
//!
//! The pure core of the `ik` stage: the wanted platform pose (heave, roll, pitch from the
//! MCA) in, the actuator strokes of the rig's 3-RPS platform out (MODELS.md §2).
//!
//! Each revolute base joint keeps its leg in the plane through A_i normal to its axis u_i:
//! `(B_i − A_i)·u_i = 0`, `B_i = r + R·b_i`, `r = (x, y, neutral_height_m + heave)`,
//! `R = Rz(ψ)·Ry(θ)·Rx(φ)`. These three constraints fix the parasitic surge x, sway y and
//! yaw ψ; [`Ik`] solves them by Newton's method warm-started from the last solution, for
//! any geometry (no closed form is assumed). The strokes are `|B_i − A_i| −
//! leg_length_at_zero_stroke_m[i]`; the stroke velocities follow from the heave, roll and
//! pitch rates through the Jacobian d strokes / d(heave, roll, pitch) that includes the
//! parasitic motion (implicit function theorem on the constraints).
//!
//! Out-of-stroke poses are never clamped: their strokes are reported with the violated
//! limits and `reachable = 0`; the watchdog decides.

mod error;
mod rotation;
mod rps3;
mod verdict;

pub use error::IkError;
pub use verdict::{StrokeLimit, StrokeViolation, Violations, RPS3_ACTUATORS};

use nalgebra::{Matrix3, Vector3};
use shared_types::{ActuatorCommand, PlatformPose, Pose6, PoseRate6, MAX_ACTUATORS};

use rps3::Rps3Geometry;

/// A stroke within this distance outside a limit still counts as inside, m: rounding of an
/// exact ±0.175 m heave must not flip the verdict; far below anything the PLC resolves
/// (0.01 mm).
const STROKE_LIMIT_TOLERANCE_M: f64 = 1e-9;
/// SVD sweeps allowed for the 3×3 condition number (converges in a handful).
const SVD_MAX_ITERATIONS: usize = 100;
/// Below this ratio σ_min/σ_max the leg Jacobian counts as singular.
const SINGULAR_SIGMA_RATIO: f64 = 1e-12;

/// One IK solution with its verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// The pose the strokes realise, relative to neutral: the wanted heave, roll, pitch and
    /// the parasitic surge x, sway y, yaw ψ the constraints force (x, y are the platform
    /// origin's position in the base frame, ψ the yaw Euler angle; all 0 at neutral when
    /// the neutral legs already satisfy the constraints, as on the default rig).
    pub pose: Pose6,
    /// Rates of that pose: the wanted heave, roll, pitch rates and the parasitic ones.
    pub rate: PoseRate6,
    /// Stroke of each actuator from its retracted end, m, unclamped.
    pub stroke_m: [f64; RPS3_ACTUATORS],
    /// Stroke velocity of each actuator, m/s.
    pub stroke_velocity_m_s: [f64; RPS3_ACTUATORS],
    /// Condition number σ_max/σ_min of the 3×3 Jacobian d strokes / d(heave m, roll rad,
    /// pitch rad) (mixed units, so it depends on them: m/m and m/rad).
    pub condition_number: f64,
    /// The stroke limits this solution violates (empty: reachable).
    pub violations: Violations,
}

impl IkSolution {
    /// True when every stroke is within its limits.
    pub fn is_reachable(&self) -> bool {
        self.violations.is_empty()
    }
}

/// The 3-RPS inverse kinematics stage.
#[derive(Debug, Clone)]
pub struct Ik {
    geometry: Rps3Geometry,
    /// Parasitic (x m, y m, ψ rad) of the neutral pose: the cold start.
    neutral_parasitic: Vector3<f64>,
    /// Parasitic (x, y, ψ) of the last converged solution: the warm start.
    last_parasitic: Vector3<f64>,
    neutral_strokes_m: [f64; RPS3_ACTUATORS],
    /// The last command that was reachable (initially the neutral one), with zero rates:
    /// what `step` holds when a pose has no solution.
    last_good: ActuatorCommand,
}

impl Ik {
    /// An IK for the `[platform]` parameters, solved once at the neutral pose.
    ///
    /// Fails when the parameters are invalid, the mechanism is not `rps3`, or the neutral
    /// pose has no solution.
    pub fn new(params: &efds_config::PlatformParams) -> Result<Self, IkError> {
        let geometry = Rps3Geometry::from_params(params)?;
        let mut ik = Self {
            geometry,
            neutral_parasitic: Vector3::zeros(),
            last_parasitic: Vector3::zeros(),
            neutral_strokes_m: [0.0; RPS3_ACTUATORS],
            last_good: ActuatorCommand::default(),
        };
        let neutral = ik.solve(&Pose6::default(), &PoseRate6::default())?;
        ik.neutral_parasitic = ik.last_parasitic;
        ik.neutral_strokes_m = neutral.stroke_m;
        ik.last_good = command_from(&neutral, true);
        Ok(ik)
    }

    /// One tick: the strokes for the wanted pose.
    ///
    /// Reachable: the solution, `reachable = 1`. Outside the stroke: the unclamped
    /// strokes, `reachable = 0`. No solution or non-finite input: the last reachable
    /// command with zero rates, `reachable = 0`. The header is left default (the shell
    /// copies it).
    pub fn step(&mut self, pose: &PlatformPose) -> ActuatorCommand {
        match self.solve(&pose.pose, &pose.rate) {
            Ok(solution) => {
                let reachable = solution.is_reachable();
                let command = command_from(&solution, reachable);
                if reachable {
                    self.last_good = command;
                }
                command
            }
            Err(_) => ActuatorCommand {
                rate: PoseRate6::default(),
                stroke_velocity_m_s: [0.0; MAX_ACTUATORS],
                reachable: 0,
                ..self.last_good
            },
        }
    }

    /// The full solution with a typed verdict, for tools and tests.
    ///
    /// Uses `pose.heave_m`, `roll_rad`, `pitch_rad` and their rates; surge, sway and yaw
    /// are not degrees of freedom of a 3-RPS (the solution reports the ones the mechanism
    /// forces), but every field must be finite. A converged solution becomes the next
    /// warm start, whether or not it is within the stroke.
    pub fn solve(&mut self, pose: &Pose6, rate: &PoseRate6) -> Result<IkSolution, IkError> {
        check_finite(pose, rate)?;
        let actuated = Vector3::new(
            self.geometry.neutral_height_m + pose.heave_m,
            pose.roll_rad,
            pose.pitch_rad,
        );
        // A jump (first pose, recovery after a fault) can leave the warm start in
        // another basin; the neutral solution is the fallback.
        let parasitic = match self
            .geometry
            .solve_parasitic(&actuated, &self.last_parasitic)
        {
            Ok(parasitic) => parasitic,
            Err(warm_error) => {
                if self.last_parasitic == self.neutral_parasitic {
                    return Err(warm_error);
                }
                self.geometry
                    .solve_parasitic(&actuated, &self.neutral_parasitic)?
            }
        };
        let differential = self.geometry.differential(&actuated, &parasitic)?;
        let condition_number = condition_number(&differential.stroke_from_actuated)?;

        let actuated_rate = Vector3::new(rate.heave_m_s, rate.roll_rad_s, rate.pitch_rad_s);
        let parasitic_rate = differential.parasitic_from_actuated * actuated_rate;
        let stroke_rate = differential.stroke_from_actuated * actuated_rate;

        let stroke_m: [f64; RPS3_ACTUATORS] = core::array::from_fn(|i| {
            differential.leg_length_m[i] - self.geometry.leg_length_at_zero_stroke_m[i]
        });
        let stroke_velocity_m_s = [stroke_rate.x, stroke_rate.y, stroke_rate.z];
        let violations = Violations::check(
            &stroke_m,
            self.geometry.stroke_min_m,
            self.geometry.stroke_max_m,
            STROKE_LIMIT_TOLERANCE_M,
        );
        self.last_parasitic = parasitic;
        Ok(IkSolution {
            pose: Pose6 {
                surge_m: parasitic.x,
                sway_m: parasitic.y,
                heave_m: pose.heave_m,
                roll_rad: pose.roll_rad,
                pitch_rad: pose.pitch_rad,
                yaw_rad: parasitic.z,
            },
            rate: PoseRate6 {
                surge_m_s: parasitic_rate.x,
                sway_m_s: parasitic_rate.y,
                heave_m_s: rate.heave_m_s,
                roll_rad_s: rate.roll_rad_s,
                pitch_rad_s: rate.pitch_rad_s,
                yaw_rad_s: parasitic_rate.z,
            },
            stroke_m,
            stroke_velocity_m_s,
            condition_number,
            violations,
        })
    }

    /// The strokes at the neutral pose (heave, roll, pitch 0), m.
    pub fn neutral_strokes_m(&self) -> [f64; 3] {
        self.neutral_strokes_m
    }
}

/// The command for a solution.
fn command_from(solution: &IkSolution, reachable: bool) -> ActuatorCommand {
    let mut command = ActuatorCommand {
        pose: solution.pose,
        rate: solution.rate,
        condition_number: solution.condition_number,
        actuator_count: RPS3_ACTUATORS as u32,
        reachable: u32::from(reachable),
        ..ActuatorCommand::default()
    };
    for (slot, stroke) in command.stroke_m.iter_mut().zip(solution.stroke_m) {
        *slot = stroke;
    }
    for (slot, velocity) in command
        .stroke_velocity_m_s
        .iter_mut()
        .zip(solution.stroke_velocity_m_s)
    {
        *slot = velocity;
    }
    command
}

fn check_finite(pose: &Pose6, rate: &PoseRate6) -> Result<(), IkError> {
    let fields = [
        (pose.surge_m, "pose.surge_m"),
        (pose.sway_m, "pose.sway_m"),
        (pose.heave_m, "pose.heave_m"),
        (pose.roll_rad, "pose.roll_rad"),
        (pose.pitch_rad, "pose.pitch_rad"),
        (pose.yaw_rad, "pose.yaw_rad"),
        (rate.surge_m_s, "rate.surge_m_s"),
        (rate.sway_m_s, "rate.sway_m_s"),
        (rate.heave_m_s, "rate.heave_m_s"),
        (rate.roll_rad_s, "rate.roll_rad_s"),
        (rate.pitch_rad_s, "rate.pitch_rad_s"),
        (rate.yaw_rad_s, "rate.yaw_rad_s"),
    ];
    match fields.iter().find(|(value, _)| !value.is_finite()) {
        Some(&(_, field)) => Err(IkError::NotFinite { field }),
        None => Ok(()),
    }
}

/// σ_max/σ_min of the stroke Jacobian; singular when the ratio is beyond 1/1e-12.
fn condition_number(jacobian: &Matrix3<f64>) -> Result<f64, IkError> {
    let singular = IkError::Singular {
        condition_number: f64::INFINITY,
    };
    let svd = jacobian
        .try_svd_unordered(false, false, f64::EPSILON, SVD_MAX_ITERATIONS)
        .ok_or(singular)?;
    let sigma = svd.singular_values;
    let (sigma_min, sigma_max) = (sigma.min(), sigma.max());
    if !(sigma_max.is_finite() && sigma_min > SINGULAR_SIGMA_RATIO * sigma_max) {
        return Err(IkError::Singular {
            condition_number: sigma_max / sigma_min,
        });
    }
    Ok(sigma_max / sigma_min)
}

#[cfg(test)]
mod tests;
