//! The mechanisms whose strokes are explicit functions of the pose (docs/models.md §2,
//! eq. 3.12–3.13): the passive-central-chain platforms psu3, spu3, spu4 and the stewart6
//! hexapod.
//!
//! The platform turns about its passive centre `c` (platform frame; `c = 0` for stewart6):
//! `B_i = (x, y, h₀ + z) + c + R·(b_i − c)` with `R = Rz(ψ)·Ry(θ)·Rx(φ)`, so at zero tilt the
//! pose (x, y, z) is the displacement of the platform frame's origin from neutral, and the
//! centre itself only moves by (x, y, z). The central chain of psu3/spu3/spu4 holds
//! x = y = 0 (and ψ = 0 for the 3-DOF ones), so those pose components are not degrees of
//! freedom there. Legs: prismatic `q_i = |B_i − A_i|` (spu3, spu4, stewart6); vertical
//! slider carrying a link of length l (psu3): `q_i = z_Bi − z_Ai − sqrt(l² − Δx² − Δy²)`,
//! the carriage height above A_i; vertical post (post4): `q_i = z_Bi − z_Ai`, the height of the
//! wheel's contact point, which slides on the post's top as the car tilts.

use efds_config::platform::Mechanism;
use efds_config::PlatformParams;
use nalgebra::{SMatrix, Vector3};
use shared_types::MAX_ACTUATORS;

use crate::rotation::Attitude;
use crate::IkError;

/// How an actuator sets the distance to its platform joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum LegKind {
    /// A leg of variable length between A_i and B_i.
    Prismatic,
    /// A vertical slider at (x_Ai, y_Ai) carrying a fixed link to B_i, m.
    VerticalSlider { link_length_m: f64 },
    /// A vertical post at (x_Ai, y_Ai) under a contact point B_i that rests on its top
    /// (post4: a wheel on its post); the stroke is the height of B_i above A_i.
    VerticalPost,
}

/// The geometry of one explicit-IK mechanism.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DirectGeometry {
    pub(crate) kind: LegKind,
    pub(crate) actuator_count: usize,
    pub(crate) base_joints_m: [Vector3<f64>; MAX_ACTUATORS],
    /// b_i − c, platform frame, m.
    pub(crate) joints_from_centre_m: [Vector3<f64>; MAX_ACTUATORS],
    /// The base-frame position of the centre at the neutral pose, m: (0, 0, h₀) + c.
    pub(crate) neutral_centre_m: Vector3<f64>,
    pub(crate) length_scale_m: f64,
}

impl DirectGeometry {
    /// The geometry of validated params of a non-rps3 mechanism.
    pub(crate) fn from_params(params: &PlatformParams) -> Self {
        let n = params.actuator_count().min(MAX_ACTUATORS);
        let centre = match params.mechanism {
            Mechanism::Stewart6 | Mechanism::Rps3 | Mechanism::Post4 => Vector3::zeros(),
            Mechanism::Psu3 | Mechanism::Spu3 | Mechanism::Spu4 => {
                Vector3::from(params.passive_centre_m)
            }
        };
        let mut base_joints_m = [Vector3::zeros(); MAX_ACTUATORS];
        let mut joints_from_centre_m = [Vector3::zeros(); MAX_ACTUATORS];
        for i in 0..n {
            if let (Some(a), Some(b)) =
                (params.base_joints_m.get(i), params.platform_joints_m.get(i))
            {
                base_joints_m[i] = Vector3::from(*a);
                joints_from_centre_m[i] = Vector3::from(*b) - centre;
            }
        }
        let length_scale_m = params
            .base_joints_m
            .iter()
            .chain(&params.platform_joints_m)
            .map(|j| Vector3::from(*j).norm())
            .fold(params.neutral_height_m.max(1.0), f64::max);
        Self {
            kind: match params.mechanism {
                Mechanism::Psu3 => LegKind::VerticalSlider {
                    link_length_m: params.link_length_m,
                },
                Mechanism::Post4 => LegKind::VerticalPost,
                _ => LegKind::Prismatic,
            },
            actuator_count: n,
            base_joints_m,
            joints_from_centre_m,
            neutral_centre_m: Vector3::new(0.0, 0.0, params.neutral_height_m) + centre,
            length_scale_m,
        }
    }

    /// Leg lengths (psu3: carriage heights) and their Jacobian by the full pose
    /// (x, y, z m; φ, θ, ψ rad), rows = actuators (rows ≥ `actuator_count` are 0).
    pub(crate) fn legs(
        &self,
        pose: &[f64; 6],
    ) -> Result<([f64; MAX_ACTUATORS], SMatrix<f64, MAX_ACTUATORS, 6>), IkError> {
        let attitude = Attitude::new(pose[3], pose[4], pose[5]);
        let centre = self.neutral_centre_m + Vector3::new(pose[0], pose[1], pose[2]);
        let mut legs = [0.0; MAX_ACTUATORS];
        let mut jacobian = SMatrix::<f64, MAX_ACTUATORS, 6>::zeros();
        for i in 0..self.actuator_count {
            let rel = &self.joints_from_centre_m[i];
            let joint = centre + attitude.rotation * rel;
            let d = joint - self.base_joints_m[i];
            // ∂q/∂B_i.
            let (length, gradient) = match self.kind {
                LegKind::Prismatic => {
                    let length = d.norm();
                    if length.is_nan() || length <= 1e-9 * self.length_scale_m {
                        return Err(IkError::ZeroLeg { actuator_index: i });
                    }
                    (length, d / length)
                }
                LegKind::VerticalSlider { link_length_m } => {
                    let w2 = link_length_m * link_length_m - d.x * d.x - d.y * d.y;
                    if w2.is_nan() || w2 <= (1e-9 * self.length_scale_m).powi(2) {
                        return Err(IkError::LinkCannotReach {
                            actuator_index: i,
                            horizontal_m: d.x.hypot(d.y),
                            link_length_m,
                        });
                    }
                    let w = w2.sqrt();
                    (d.z - w, Vector3::new(d.x / w, d.y / w, 1.0))
                }
                LegKind::VerticalPost => (d.z, Vector3::new(0.0, 0.0, 1.0)),
            };
            legs[i] = length;
            let row = nalgebra::RowVector6::new(
                gradient.x,
                gradient.y,
                gradient.z,
                gradient.dot(&(attitude.d_roll * rel)),
                gradient.dot(&(attitude.d_pitch * rel)),
                gradient.dot(&(attitude.d_yaw * rel)),
            );
            jacobian.set_row(i, &row);
        }
        Ok((legs, jacobian))
    }
}
