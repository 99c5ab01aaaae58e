//! The tyre: a simplified Magic Formula with combined slip on the normalised slip vector.
//!
//! Pure slip: `F = μ·Fz·D·sin(C·atan(B·s − E·(B·s − atan(B·s))))` (docs/models.md §4.4), on slip
//! angle α (rad) laterally and slip ratio κ longitudinally. Combined slip: the B-scaled
//! slips form a vector `(B_x·κ, B_y·α)`; the Magic Formula is applied to its length and the
//! force points along it. Pure slip is reproduced exactly, the resultant never exceeds
//! μ·Fz·D (a friction circle in B-normalised slip), and a locked or spinning wheel, whose
//! slip vector is almost all longitudinal, loses almost all of its side force, as a
//! sliding tyre does. This is the "normalised slip" combination (Pacejka, *Tyre and
//! Vehicle Dynamics*, §4.3.2) with equal peak factors in both directions.

/// Magic Formula coefficients shared by both axles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MagicFormula {
    /// Stiffness factor on slip ratio.
    pub(crate) longitudinal_b: f64,
    /// Shape factor C.
    pub(crate) c: f64,
    /// Peak factor D (friction-normalised).
    pub(crate) d: f64,
    /// Curvature factor E.
    pub(crate) e: f64,
    /// Road friction coefficient μ.
    pub(crate) friction: f64,
}

/// Forces of one axle's tyre in the wheel frame (x along the wheel, y to its left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TyreForce {
    /// Longitudinal force, N, positive driving.
    pub(crate) longitudinal_n: f64,
    /// Lateral force, N, positive to the left.
    pub(crate) lateral_n: f64,
    /// ∂(longitudinal force)/∂κ at constant α, N per unit slip ratio (may be negative
    /// beyond the peak).
    pub(crate) longitudinal_slope_n: f64,
}

/// Below this normalised slip the force direction is taken from the small-slip limit.
const TINY_SLIP: f64 = 1.0e-9;

impl MagicFormula {
    /// `sin(C·atan(ξ(s)))` and its derivative in `s`, with `ξ(s) = s − E·(s − atan s)`.
    fn shape(&self, slip: f64) -> (f64, f64) {
        let xi = slip - self.e * (slip - slip.atan());
        let angle = self.c * xi.atan();
        let dxi_ds = 1.0 - self.e + self.e / (1.0 + slip * slip);
        let slope = angle.cos() * self.c / (1.0 + xi * xi) * dxi_ds;
        (angle.sin(), slope)
    }

    /// The cornering stiffness `∂F_y/∂α` at zero slip, `μ·D·C·B_y·F_z` (N/rad), and the
    /// friction-limited peak `μ·D·F_z` (N) at normal load `normal_load_n` with the axle's
    /// lateral stiffness factor `lateral_b`.
    pub(crate) fn cornering_stiffness_and_peak_n(
        &self,
        lateral_b: f64,
        normal_load_n: f64,
    ) -> (f64, f64) {
        let peak_n = self.friction * self.d * normal_load_n.max(0.0);
        (peak_n * self.c * lateral_b, peak_n)
    }

    /// Forces at slip ratio `slip_ratio` (−1 locked … +1 spinning), slip angle
    /// `slip_angle_rad` (positive: force to the left) and normal load `normal_load_n` ≥ 0,
    /// with the axle's lateral stiffness factor `lateral_b` (1/rad).
    pub(crate) fn forces(
        &self,
        lateral_b: f64,
        slip_ratio: f64,
        slip_angle_rad: f64,
        normal_load_n: f64,
    ) -> TyreForce {
        let peak_n = self.friction * self.d * normal_load_n;
        let slip_x = self.longitudinal_b * slip_ratio;
        let slip_y = lateral_b * slip_angle_rad;
        let slip = slip_x.hypot(slip_y);
        let (value, slope) = self.shape(slip);
        // value/slip → C and the direction is irrelevant as the slip vanishes.
        let (force_per_slip, x_share_sq) = if slip > TINY_SLIP {
            (value / slip, (slip_x / slip) * (slip_x / slip))
        } else {
            (self.c, 1.0)
        };
        // ∂(F·s_x/s)/∂s_x = F/s·(1 − c²) + F'·c², c = s_x/s.
        let slope_x = force_per_slip * (1.0 - x_share_sq) + slope * x_share_sq;
        TyreForce {
            longitudinal_n: peak_n * force_per_slip * slip_x,
            lateral_n: peak_n * force_per_slip * slip_y,
            longitudinal_slope_n: peak_n * slope_x * self.longitudinal_b,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DRY: MagicFormula = MagicFormula {
        longitudinal_b: 10.0,
        c: 1.9,
        d: 1.0,
        e: 0.97,
        friction: 1.0,
    };

    /// The printed formula, written out independently.
    fn pure(b: f64, s: f64) -> f64 {
        let bs = b * s;
        (1.9 * (bs - 0.97 * (bs - bs.atan())).atan()).sin()
    }

    #[test]
    fn pure_slip_is_the_printed_formula() {
        for &s in &[-1.0, -0.3, -0.05, 0.0, 0.01, 0.1, 0.18, 0.5, 1.0] {
            let longitudinal = DRY.forces(8.0, s, 0.0, 4000.0);
            assert!((longitudinal.longitudinal_n - 4000.0 * pure(10.0, s)).abs() < 1e-9);
            assert_eq!(longitudinal.lateral_n, 0.0);
            let lateral = DRY.forces(8.0, 0.0, s, 4000.0);
            assert!((lateral.lateral_n - 4000.0 * pure(8.0, s)).abs() < 1e-9);
        }
    }

    #[test]
    fn cornering_stiffness_is_b_c_d_fz() {
        // dF/dα at 0 = μ·D·B·C·Fz = 1·1·8·1.9·5000 = 76 000 N/rad.
        let small = 1e-6;
        let force = DRY.forces(8.0, 0.0, small, 5000.0).lateral_n;
        assert!((force / small - 76_000.0).abs() < 1e-3 * 76_000.0);
        let (stiffness, peak) = DRY.cornering_stiffness_and_peak_n(8.0, 5000.0);
        assert!((stiffness - 76_000.0).abs() < 1e-9 && (peak - 5000.0).abs() < 1e-9);
        let slope = DRY.forces(8.0, 0.0, 0.0, 5000.0).longitudinal_slope_n;
        assert!((slope - 95_000.0).abs() < 1e-6, "{slope}");
    }

    #[test]
    fn peak_is_mu_fz_near_slip_0_18_and_combined_stays_within_the_circle() {
        let (mut best_s, mut best_f) = (0.0, 0.0);
        for i in 0..=1000 {
            let s = f64::from(i) * 1e-3;
            let f = DRY.forces(10.0, s, 0.0, 1000.0).longitudinal_n;
            if f > best_f {
                (best_s, best_f) = (s, f);
            }
        }
        assert!((best_f - 1000.0).abs() < 1.0, "{best_f}");
        assert!((best_s - 0.18).abs() < 0.03, "{best_s}");
        for &(k, a) in &[(0.1, 0.1), (-0.5, 0.05), (0.18, 0.18), (-1.0, 0.3)] {
            let f = DRY.forces(10.0, k, a, 1000.0);
            assert!(f.longitudinal_n.hypot(f.lateral_n) <= 1000.0 + 1e-9);
        }
        // A locked wheel at a small slip angle keeps little side force.
        let locked = DRY.forces(10.0, -1.0, 0.02, 1000.0);
        let rolling = DRY.forces(10.0, 0.0, 0.02, 1000.0);
        assert!(locked.lateral_n < 0.1 * rolling.lateral_n);
    }

    #[test]
    fn longitudinal_slope_matches_a_finite_difference() {
        for &(k, a) in &[(0.0, 0.0), (0.05, 0.02), (-0.1, 0.05), (0.4, -0.1)] {
            let h = 1e-6;
            let numeric = (DRY.forces(9.0, k + h, a, 3000.0).longitudinal_n
                - DRY.forces(9.0, k - h, a, 3000.0).longitudinal_n)
                / (2.0 * h);
            let analytic = DRY.forces(9.0, k, a, 3000.0).longitudinal_slope_n;
            assert!((numeric - analytic).abs() < 1e-4 * analytic.abs().max(1.0));
        }
    }
}
