//! The judge's own attitude of a 3-RPS platform from its strokes: written from the rig's
//! geometry for plc-sim alone, sharing no code with the host's kinematics (`efds_ik`),
//! so that a bug there cannot hide a tilt here.
//!
//! Each leg i is a prismatic joint from the base's revolute joint `A_i` (axis `u_i`,
//! horizontal) to the platform's spherical joint: it swings in the vertical plane through
//! `A_i` normal to `u_i`, so the platform joint sits at
//! `B_i = A_i + L_i (cos α_i e_z + sin α_i w_i)` with `w_i = u_i × e_z` and
//! `L_i = leg_length_at_zero_stroke_i + stroke_i`. The three swing angles α follow from
//! the platform being rigid, `|B_i − B_j| = |b_i − b_j|` for the three pairs, solved by
//! Newton's method (finite-difference Jacobian, warm-started from the last solution).
//! The attitude then follows from the two triangles: the platform frame spanned by the
//! `b_i`, the base frame spanned by the `B_i`, `R = M_B M_bᵀ`; with the host's convention
//! `R = Rz(ψ)·Ry(θ)·Rx(φ)`, roll `φ = atan2(R₂₁, R₂₂)` and pitch `θ = −asin(R₂₀)`.

use efds_config::platform::Mechanism;
use efds_config::PlatformParams;

type Vec3 = [f64; 3];

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: Vec3) -> Option<Vec3> {
    let length = dot(a, a).sqrt();
    (length > 1e-12).then(|| [a[0] / length, a[1] / length, a[2] / length])
}

/// Columns e1 (first edge), e2, e3 (normal) of the frame a triangle spans.
fn frame(p: &[Vec3; 3]) -> Option<[Vec3; 3]> {
    let e1 = unit(sub(p[1], p[0]))?;
    let e3 = unit(cross(sub(p[1], p[0]), sub(p[2], p[0])))?;
    Some([e1, cross(e3, e1), e3])
}

/// Newton iterations at most, and the residual (m²) that counts as solved.
const MAX_ITERATIONS: usize = 30;
const TOLERANCE_M2: f64 = 1e-18;

/// Roll and pitch of a 3-RPS platform from its three strokes.
#[derive(Debug, Clone)]
pub struct RpsAttitude {
    base_m: [Vec3; 3],
    swing: [Vec3; 3],
    leg_at_zero_m: [f64; 3],
    /// Squared distances between the platform joints, pairs (0,1), (1,2), (2,0).
    sides_m2: [f64; 3],
    platform_frame: [Vec3; 3],
    angles_rad: [f64; 3],
}

impl RpsAttitude {
    /// For a `[platform]` of mechanism rps3; `None` for the other mechanisms (their
    /// attitude is not judged here) or a degenerate geometry.
    pub fn new(platform: &PlatformParams) -> Option<Self> {
        if platform.mechanism != Mechanism::Rps3
            || platform.base_joints_m.len() != 3
            || platform.platform_joints_m.len() != 3
            || platform.revolute_axes.len() != 3
            || platform.leg_length_at_zero_stroke_m.len() != 3
        {
            return None;
        }
        let mut base_m = [[0.0; 3]; 3];
        let mut joints_m = [[0.0; 3]; 3];
        let mut swing = [[0.0; 3]; 3];
        let mut leg_at_zero_m = [0.0; 3];
        for i in 0..3 {
            base_m[i] = platform.base_joints_m[i];
            joints_m[i] = platform.platform_joints_m[i];
            swing[i] = unit(cross(platform.revolute_axes[i], [0.0, 0.0, 1.0]))?;
            leg_at_zero_m[i] = platform.leg_length_at_zero_stroke_m[i];
        }
        let side = |a: usize, b: usize| {
            let d = sub(joints_m[a], joints_m[b]);
            dot(d, d)
        };
        Some(Self {
            base_m,
            swing,
            leg_at_zero_m,
            sides_m2: [side(0, 1), side(1, 2), side(2, 0)],
            platform_frame: frame(&joints_m)?,
            angles_rad: [0.0; 3],
        })
    }

    fn joints(&self, angles: &[f64; 3], strokes_m: &[f64; 3]) -> [Vec3; 3] {
        let mut b = [[0.0; 3]; 3];
        for i in 0..3 {
            let length = self.leg_at_zero_m[i] + strokes_m[i];
            let (s, c) = angles[i].sin_cos();
            for k in 0..3 {
                b[i][k] = self.base_m[i][k] + length * (s * self.swing[i][k]);
            }
            b[i][2] += length * c;
        }
        b
    }

    fn residual(&self, angles: &[f64; 3], strokes_m: &[f64; 3]) -> [f64; 3] {
        let b = self.joints(angles, strokes_m);
        let side = |a: usize, c: usize| {
            let d = sub(b[a], b[c]);
            dot(d, d)
        };
        [
            side(0, 1) - self.sides_m2[0],
            side(1, 2) - self.sides_m2[1],
            side(2, 0) - self.sides_m2[2],
        ]
    }

    /// (roll, pitch), rad, of the platform whose strokes are `strokes_m`; `None` when
    /// the strokes make no platform (Newton did not converge).
    pub fn roll_pitch(&mut self, strokes_m: &[f64; 3]) -> Option<(f64, f64)> {
        let mut angles = self.angles_rad;
        for _ in 0..MAX_ITERATIONS {
            let r = self.residual(&angles, strokes_m);
            if r.iter().map(|v| v * v).sum::<f64>() <= TOLERANCE_M2 {
                return self.attitude(angles, strokes_m);
            }
            // Finite-difference Jacobian, then Cramer's rule.
            let h = 1e-7;
            let mut j = [[0.0; 3]; 3];
            for col in 0..3 {
                let mut shifted = angles;
                shifted[col] += h;
                let rs = self.residual(&shifted, strokes_m);
                for row in 0..3 {
                    j[row][col] = (rs[row] - r[row]) / h;
                }
            }
            let det = dot(j[0], cross(j[1], j[2]));
            if det.abs() < 1e-18 || !det.is_finite() {
                return None;
            }
            // Solve J·δ = r: δ_k = det(J with column k replaced by r) / det(J).
            let column = |k: usize| -> f64 {
                let mut m = j;
                for row in 0..3 {
                    m[row][k] = r[row];
                }
                dot(m[0], cross(m[1], m[2])) / det
            };
            let delta = [column(0), column(1), column(2)];
            for k in 0..3 {
                angles[k] -= delta[k];
            }
            if !angles.iter().all(|a| a.is_finite()) {
                return None;
            }
        }
        None
    }

    fn attitude(&mut self, angles: [f64; 3], strokes_m: &[f64; 3]) -> Option<(f64, f64)> {
        let world = frame(&self.joints(&angles, strokes_m))?;
        // R = M_B · M_bᵀ (columns of M are the frame vectors); only its last row matters.
        let mut r2 = [0.0; 3];
        for (col, value) in r2.iter_mut().enumerate() {
            *value = (0..3)
                .map(|k| world[k][2] * self.platform_frame[k][col])
                .sum();
        }
        self.angles_rad = angles;
        Some((r2[1].atan2(r2[2]), -r2[0].clamp(-1.0, 1.0).asin()))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Hand-derived cases on the default rig (joint 1 at x = −1 swings in x–z; joints 2
    /// and 3 at x = 0.5, y = ±0.6 swing in y–z): all legs equal is level at any stroke;
    /// legs 2 and 3 apart by ±d tilt about x by about atan(d / 0.6) (roll), leg 1 against
    /// 2 and 3 about y (pitch).
    #[test]
    fn level_rolled_and_pitched_platforms() {
        let platform = PlatformParams::default();
        let mut judge = RpsAttitude::new(&platform).unwrap();
        for s in [0.05, 0.175, 0.3] {
            let (roll, pitch) = judge.roll_pitch(&[s; 3]).unwrap();
            assert!(
                roll.abs() < 1e-9 && pitch.abs() < 1e-9,
                "{s}: {roll} {pitch}"
            );
        }
        // Strokes 2 up and 3 down by 20 mm: the line between joints 2 and 3 (1.2 m apart)
        // tilts by atan(0.04 / 1.2); right side (y < 0, joint 3) down is positive roll.
        let (roll, pitch) = judge.roll_pitch(&[0.175, 0.195, 0.155]).unwrap();
        let expected = (0.04_f64 / 1.2).atan();
        assert!((roll - expected).abs() < 2e-4, "{roll} vs {expected}");
        assert!(pitch.abs() < 2e-3, "{pitch}");
        // Joint 1 (x = −1, the rear) down by 30 mm against the front pair (x = 0.5): the
        // platform pitches by about atan(0.03 / 1.5), nose up = negative pitch.
        let (roll, pitch) = judge.roll_pitch(&[0.145, 0.175, 0.175]).unwrap();
        let expected = (0.03_f64 / 1.5).atan();
        assert!(roll.abs() < 2e-3, "{roll}");
        assert!(
            (pitch.abs() - expected).abs() < 3e-4,
            "{pitch} vs ±{expected}"
        );
        let none = PlatformParams {
            mechanism: Mechanism::Stewart6,
            ..PlatformParams::default()
        };
        assert!(RpsAttitude::new(&none).is_none());
    }
}
