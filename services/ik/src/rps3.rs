//! 3-RPS kinematics: the revolute-joint constraints, Newton's method for the parasitic
//! motion, and the Jacobians (docs/models.md §2).
//!
//! Coordinates: the actuated coordinates `a = (z, φ, θ)` (absolute height of the platform
//! frame's origin above the base frame's, m; roll, pitch, rad) and the parasitic ones
//! `p = (x, y, ψ)` (m, m, rad) that the three constraints `g_i = (B_i − A_i)·u_i = 0`
//! fix, with `B_i = r + R·b_i`, `r = (x, y, z)`, `R = Rz(ψ)·Ry(θ)·Rx(φ)`.

use efds_config::PlatformParams;
use nalgebra::{Matrix3, Vector3};

use crate::rotation::Attitude;
use crate::verdict::RPS3_ACTUATORS;
use crate::IkError;

/// Newton iterations per attempt. Warm-started at 1 kHz, 2–3 suffice; this bounds the
/// worst case of a cold start far from the solution.
pub(crate) const MAX_NEWTON_ITERATIONS: u32 = 30;
/// Step halvings per Newton iteration before the attempt is given up.
const MAX_STEP_HALVINGS: u32 = 12;
/// Converged when every |g_i| is below this times the geometry's length scale: three
/// orders of magnitude above rounding of a 1 m leg, yet far inside any mechanical play.
const RESIDUAL_TOLERANCE: f64 = 1e-13;
/// A matrix is treated as singular when |det| is below this fraction of Hadamard's bound
/// (product of the column norms): a scale-free measure, independent of the units mixed in
/// the columns.
const SINGULAR_DET_RATIO: f64 = 1e-12;

/// The geometry of one 3-RPS platform, in fixed-size arrays.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Rps3Geometry {
    /// Base joints A_i, base frame, m.
    pub(crate) base_joints_m: [Vector3<f64>; RPS3_ACTUATORS],
    /// Platform joints b_i, platform frame, m.
    pub(crate) platform_joints_m: [Vector3<f64>; RPS3_ACTUATORS],
    /// Unit revolute axes u_i, base frame.
    pub(crate) revolute_axes: [Vector3<f64>; RPS3_ACTUATORS],
    /// Leg length at zero stroke, m.
    pub(crate) leg_length_at_zero_stroke_m: [f64; RPS3_ACTUATORS],
    /// Stroke limits, m.
    pub(crate) stroke_min_m: f64,
    /// Stroke limits, m.
    pub(crate) stroke_max_m: f64,
    /// Height of the platform frame's origin at heave 0, m.
    pub(crate) neutral_height_m: f64,
    /// max(1 m, the largest joint distance from its frame's origin, the neutral height), m:
    /// the scale of the tolerances.
    pub(crate) length_scale_m: f64,
}

fn vectors(rows: &[[f64; 3]]) -> Option<[Vector3<f64>; RPS3_ACTUATORS]> {
    let rows: &[[f64; 3]; RPS3_ACTUATORS] = rows.try_into().ok()?;
    Some(rows.map(Vector3::from))
}

impl Rps3Geometry {
    /// The geometry of validated `[platform]` parameters.
    pub(crate) fn from_params(params: &PlatformParams) -> Result<Self, IkError> {
        params.validate()?;
        // `validate` checked the lengths; a mismatch here would be a bug of the config
        // crate, reported as the config error it is rather than a panic.
        let length_error = |key: &str, found: usize| {
            IkError::Config(efds_config::ConfigError::invalid(
                key,
                found,
                format!("exactly {RPS3_ACTUATORS} entries for rps3"),
            ))
        };
        let base_joints_m = vectors(&params.base_joints_m)
            .ok_or_else(|| length_error("platform.base_joints_m", params.base_joints_m.len()))?;
        let platform_joints_m = vectors(&params.platform_joints_m).ok_or_else(|| {
            length_error("platform.platform_joints_m", params.platform_joints_m.len())
        })?;
        let axes = vectors(&params.revolute_axes)
            .ok_or_else(|| length_error("platform.revolute_axes", params.revolute_axes.len()))?;
        let leg_length_at_zero_stroke_m: [f64; RPS3_ACTUATORS] = params
            .leg_length_at_zero_stroke_m
            .as_slice()
            .try_into()
            .map_err(|_| {
                length_error(
                    "platform.leg_length_at_zero_stroke_m",
                    params.leg_length_at_zero_stroke_m.len(),
                )
            })?;
        let length_scale_m = base_joints_m
            .iter()
            .chain(&platform_joints_m)
            .map(|joint| joint.norm())
            .fold(params.neutral_height_m.max(1.0), f64::max);
        Ok(Self {
            base_joints_m,
            platform_joints_m,
            revolute_axes: axes.map(|axis| axis.normalize()),
            leg_length_at_zero_stroke_m,
            stroke_min_m: params.stroke_min_m,
            stroke_max_m: params.stroke_max_m,
            neutral_height_m: params.neutral_height_m,
            length_scale_m,
        })
    }

    /// The platform joints B_i in the base frame and the attitude, for `a = (z, φ, θ)`
    /// and `p = (x, y, ψ)`.
    fn joints(
        &self,
        actuated: &Vector3<f64>,
        parasitic: &Vector3<f64>,
    ) -> (Attitude, [Vector3<f64>; RPS3_ACTUATORS]) {
        let attitude = Attitude::new(actuated.y, actuated.z, parasitic.z);
        let origin_m = Vector3::new(parasitic.x, parasitic.y, actuated.x);
        let joints = self
            .platform_joints_m
            .map(|joint| origin_m + attitude.rotation * joint);
        (attitude, joints)
    }

    /// The constraint residuals g_i, m.
    pub(crate) fn residual(
        &self,
        actuated: &Vector3<f64>,
        parasitic: &Vector3<f64>,
    ) -> Vector3<f64> {
        let (_, joints) = self.joints(actuated, parasitic);
        Vector3::from_fn(|i, _| {
            let leg_m = joints[i] - self.base_joints_m[i];
            leg_m.dot(&self.revolute_axes[i])
        })
    }

    /// The residuals g and their Jacobian ∂g/∂(x, y, ψ).
    fn residual_and_parasitic_jacobian(
        &self,
        actuated: &Vector3<f64>,
        parasitic: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let (attitude, joints) = self.joints(actuated, parasitic);
        let mut residual = Vector3::zeros();
        let mut jacobian = Matrix3::zeros();
        for i in 0..RPS3_ACTUATORS {
            let axis = &self.revolute_axes[i];
            residual[i] = (joints[i] - self.base_joints_m[i]).dot(axis);
            let d_yaw = attitude.d_yaw * self.platform_joints_m[i];
            jacobian.set_row(
                i,
                &nalgebra::RowVector3::new(axis.x, axis.y, axis.dot(&d_yaw)),
            );
        }
        (residual, jacobian)
    }

    /// Newton's method for `p` with `g(a, p) = 0`, from `start`, with step halving so that
    /// the largest residual decreases at every accepted step.
    pub(crate) fn solve_parasitic(
        &self,
        actuated: &Vector3<f64>,
        start: &Vector3<f64>,
    ) -> Result<Vector3<f64>, IkError> {
        let tolerance_m = RESIDUAL_TOLERANCE * self.length_scale_m;
        let mut parasitic = *start;
        let mut iterations = 0;
        loop {
            let (residual, jacobian) = self.residual_and_parasitic_jacobian(actuated, &parasitic);
            let residual_m = residual.amax();
            if !residual_m.is_finite() {
                return Err(IkError::NotConverged {
                    iterations,
                    residual_m,
                });
            }
            if residual_m <= tolerance_m {
                return Ok(parasitic);
            }
            let not_converged = IkError::NotConverged {
                iterations,
                residual_m,
            };
            if iterations >= MAX_NEWTON_ITERATIONS {
                return Err(not_converged);
            }
            iterations += 1;
            let Some(step) = solve_3x3(&jacobian, &residual) else {
                return Err(not_converged);
            };
            let mut scale = 1.0;
            let mut accepted = false;
            for _ in 0..=MAX_STEP_HALVINGS {
                let trial = parasitic - step * scale;
                let trial_residual_m = self.residual(actuated, &trial).amax();
                if trial_residual_m < residual_m {
                    parasitic = trial;
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                return Err(not_converged);
            }
        }
    }

    /// The differential kinematics at a solution `(a, p)`.
    pub(crate) fn differential(
        &self,
        actuated: &Vector3<f64>,
        parasitic: &Vector3<f64>,
    ) -> Result<Differential, IkError> {
        let (attitude, joints) = self.joints(actuated, parasitic);
        let mut leg_length_m = [0.0; RPS3_ACTUATORS];
        // Rows i of ∂g/∂p, ∂g/∂a, ∂q/∂p, ∂q/∂a.
        let mut constraint_parasitic = Matrix3::zeros();
        let mut constraint_actuated = Matrix3::zeros();
        let mut leg_parasitic = Matrix3::zeros();
        let mut leg_actuated = Matrix3::zeros();
        for i in 0..RPS3_ACTUATORS {
            let leg_m = joints[i] - self.base_joints_m[i];
            let length_m = leg_m.norm();
            if length_m.is_nan() || length_m <= 1e-9 * self.length_scale_m {
                return Err(IkError::ZeroLeg { actuator_index: i });
            }
            leg_length_m[i] = length_m;
            let direction = leg_m / length_m;
            let joint = &self.platform_joints_m[i];
            // ∂B_i/∂ψ, ∂B_i/∂φ, ∂B_i/∂θ (m/rad); ∂B_i/∂(x, y, z) are the unit vectors.
            let d_yaw = attitude.d_yaw * joint;
            let d_roll = attitude.d_roll * joint;
            let d_pitch = attitude.d_pitch * joint;
            let rows = |v: &Vector3<f64>| {
                (
                    nalgebra::RowVector3::new(v.x, v.y, v.dot(&d_yaw)),
                    nalgebra::RowVector3::new(v.z, v.dot(&d_roll), v.dot(&d_pitch)),
                )
            };
            let (gp, ga) = rows(&self.revolute_axes[i]);
            let (qp, qa) = rows(&direction);
            constraint_parasitic.set_row(i, &gp);
            constraint_actuated.set_row(i, &ga);
            leg_parasitic.set_row(i, &qp);
            leg_actuated.set_row(i, &qa);
        }
        if is_singular(&constraint_parasitic) {
            return Err(IkError::ConstraintSingular);
        }
        // Implicit function theorem: g(a, p(a)) = 0 ⇒ dp/da = −(∂g/∂p)⁻¹·∂g/∂a.
        let parasitic_from_actuated = -constraint_parasitic
            .try_inverse()
            .ok_or(IkError::ConstraintSingular)?
            * constraint_actuated;
        let stroke_from_actuated = leg_actuated + leg_parasitic * parasitic_from_actuated;
        Ok(Differential {
            leg_length_m,
            parasitic_from_actuated,
            stroke_from_actuated,
        })
    }
}

/// The first-order kinematics at one solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Differential {
    /// Leg lengths |B_i − A_i|, m.
    pub(crate) leg_length_m: [f64; RPS3_ACTUATORS],
    /// d(x, y, ψ)/d(z, φ, θ): rows x (m/m, m/rad, m/rad), y (same), ψ (rad/m, 1, 1).
    pub(crate) parasitic_from_actuated: Matrix3<f64>,
    /// d strokes/d(z, φ, θ): columns m/m, m/rad, m/rad.
    pub(crate) stroke_from_actuated: Matrix3<f64>,
}

/// Hadamard-relative singularity test.
fn is_singular(matrix: &Matrix3<f64>) -> bool {
    let bound = matrix.column(0).norm() * matrix.column(1).norm() * matrix.column(2).norm();
    let det = matrix.determinant();
    !(det.is_finite() && bound.is_finite() && det.abs() > SINGULAR_DET_RATIO * bound)
}

/// `matrix⁻¹·rhs`, or None when `matrix` is singular.
fn solve_3x3(matrix: &Matrix3<f64>, rhs: &Vector3<f64>) -> Option<Vector3<f64>> {
    if is_singular(matrix) {
        return None;
    }
    matrix.try_inverse().map(|inverse| inverse * rhs)
}
