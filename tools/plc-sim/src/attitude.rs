//! The judge's own attitude of a 3-RPS platform ([`RpsAttitude`]) and of a car on four
//! posts ([`PostAttitude`]) from their strokes: written from the rig's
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

/// Roll and pitch of the car on a four-post rig from its four post strokes, written for
/// plc-sim alone (no code shared with `efds_ik`).
///
/// Each post is vertical and stands below a wheel whose contact point has the car-frame
/// coordinates `(x_i, y_i, 0)` (the `[platform]` platform joints). A rigid car with
/// `R = Rz(ψ)·Ry(θ)·Rx(φ)` and its reference point at height h puts that point at
/// `z_i = h − sin θ·x_i + cos θ·sin φ·y_i`, so the least-squares plane `z = a + b·x + c·y`
/// through the four post tops gives `θ = −asin(b)` and `φ = asin(c / cos θ)`. The part of
/// the strokes no rigid car makes (the warp, the diagonals against each other) is what the
/// fit leaves out.
#[derive(Debug, Clone)]
pub struct PostAttitude {
    /// The inverse of the normal matrix `Σ [1 x y]ᵀ [1 x y]`, rows of `(AᵀA)⁻¹`.
    normal_inverse: [Vec3; 3],
    /// The regressors `[1, x_i, y_i]` of the four posts.
    regressors: [Vec3; 4],
}

impl PostAttitude {
    /// For a `[platform]` of mechanism post4; `None` for the other mechanisms or posts on
    /// a line (no plane).
    pub fn new(platform: &PlatformParams) -> Option<Self> {
        if platform.mechanism != Mechanism::Post4 || platform.platform_joints_m.len() != 4 {
            return None;
        }
        let regressors: [Vec3; 4] = std::array::from_fn(|i| {
            let joint = platform.platform_joints_m[i];
            [1.0, joint[0], joint[1]]
        });
        let mut normal = [[0.0; 3]; 3];
        for r in &regressors {
            for row in 0..3 {
                for col in 0..3 {
                    normal[row][col] += r[row] * r[col];
                }
            }
        }
        let det = dot(normal[0], cross(normal[1], normal[2]));
        if !(det.abs() > 1e-12 && det.is_finite()) {
            return None;
        }
        // The inverse's columns are the cross products of the rows over the determinant
        // (the matrix is symmetric, so rows and columns agree).
        let columns = [
            cross(normal[1], normal[2]),
            cross(normal[2], normal[0]),
            cross(normal[0], normal[1]),
        ];
        let normal_inverse =
            std::array::from_fn(|row| std::array::from_fn(|col| columns[col][row] / det));
        Some(Self {
            normal_inverse,
            regressors,
        })
    }

    /// (roll, pitch), rad, of the car whose post strokes are `strokes_m`; `None` when the
    /// plane is steeper than any car can stand.
    pub fn roll_pitch(&self, strokes_m: &[f64; 4]) -> Option<(f64, f64)> {
        let mut moment = [0.0; 3];
        for (r, z) in self.regressors.iter().zip(strokes_m) {
            for k in 0..3 {
                moment[k] += r[k] * z;
            }
        }
        let slope_x = dot(self.normal_inverse[1], moment);
        let slope_y = dot(self.normal_inverse[2], moment);
        if !(slope_x.abs() < 1.0 && slope_x.is_finite() && slope_y.is_finite()) {
            return None;
        }
        let pitch = -slope_x.asin();
        let sin_roll = slope_y / pitch.cos();
        (sin_roll.abs() <= 1.0).then(|| (sin_roll.asin(), pitch))
    }
}

/// The judge's attitude of the rig's strokes, for the mechanisms it knows.
#[derive(Debug, Clone)]
pub enum Attitude {
    /// A 3-RPS platform.
    Rps(RpsAttitude),
    /// A car on four posts.
    Posts(PostAttitude),
}

impl Attitude {
    /// For rps3 and post4; `None` for the other mechanisms (their tilt is not judged
    /// here) or a degenerate geometry.
    pub fn new(platform: &PlatformParams) -> Option<Self> {
        RpsAttitude::new(platform)
            .map(Self::Rps)
            .or_else(|| PostAttitude::new(platform).map(Self::Posts))
    }

    /// (roll, pitch), rad, of the strokes (the first three or four are used).
    pub fn roll_pitch(&mut self, strokes_m: &[f64]) -> Option<(f64, f64)> {
        match self {
            Self::Rps(rps) => {
                rps.roll_pitch(&[*strokes_m.first()?, *strokes_m.get(1)?, *strokes_m.get(2)?])
            }
            Self::Posts(posts) => posts.roll_pitch(&[
                *strokes_m.first()?,
                *strokes_m.get(1)?,
                *strokes_m.get(2)?,
                *strokes_m.get(3)?,
            ]),
        }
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

    fn post4() -> PlatformParams {
        let path = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/rigs/post4.toml"
        ));
        efds_config::Config::load(path).unwrap().platform
    }

    /// Hand-derived cases on the four-post rig (wheels at x = 1.11 and −1.23 m, y = ±0.325 m,
    /// posts 1 FL, 2 RL, 3 FR, 4 RR): equal posts are level; the left posts up and the
    /// right ones down by d roll by asin(d / 0.325) (left up is positive roll, as the
    /// host's right side down); the rear posts up by d against the front pitch nose down
    /// (positive) by asin(d / 2.34); a pure warp is level.
    #[test]
    fn level_rolled_pitched_and_warped_cars_on_four_posts() {
        let judge = PostAttitude::new(&post4()).unwrap();
        for s in [0.0, 0.125, 0.25] {
            let (roll, pitch) = judge.roll_pitch(&[s; 4]).unwrap();
            assert!(
                roll.abs() < 1e-12 && pitch.abs() < 1e-12,
                "{s}: {roll} {pitch}"
            );
        }
        let d = 0.01;
        let (roll, pitch) = judge
            .roll_pitch(&[0.125 + d, 0.125 + d, 0.125 - d, 0.125 - d])
            .unwrap();
        assert!((roll - (d / 0.325_f64).asin()).abs() < 1e-12, "{roll}");
        assert!(pitch.abs() < 1e-12, "{pitch}");
        let (roll, pitch) = judge
            .roll_pitch(&[0.125, 0.125 + 2.0 * d, 0.125, 0.125 + 2.0 * d])
            .unwrap();
        assert!(roll.abs() < 1e-12, "{roll}");
        assert!(
            (pitch - (2.0 * d / 2.34_f64).asin()).abs() < 1e-12,
            "{pitch}"
        );
        let (roll, pitch) = judge
            .roll_pitch(&[0.125 + d, 0.125 - d, 0.125 - d, 0.125 + d])
            .unwrap();
        assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12, "{roll} {pitch}");
        assert!(PostAttitude::new(&PlatformParams::default()).is_none());
    }
}
