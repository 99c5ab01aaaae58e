//! The platform's attitude `R = Rz(ψ)·Ry(θ)·Rx(φ)` (docs/models.md §0, eq. 3.12) and its
//! partial derivatives by the three Euler angles.

use nalgebra::Matrix3;

/// The rotation platform → base and its derivatives at one attitude.
///
/// Built once per evaluation so that the IK's constraint and leg Jacobians share the
/// sines and cosines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Attitude {
    /// `R`, platform frame → base frame.
    pub(crate) rotation: Matrix3<f64>,
    /// `∂R/∂φ`, 1/rad.
    pub(crate) d_roll: Matrix3<f64>,
    /// `∂R/∂θ`, 1/rad.
    pub(crate) d_pitch: Matrix3<f64>,
    /// `∂R/∂ψ`, 1/rad.
    pub(crate) d_yaw: Matrix3<f64>,
}

impl Attitude {
    /// The attitude for roll φ, pitch θ, yaw ψ, rad (ISO 8855 signs: roll positive right
    /// side down, pitch positive nose down, yaw positive left).
    pub(crate) fn new(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> Self {
        let (s_roll, c_roll) = roll_rad.sin_cos();
        let (s_pitch, c_pitch) = pitch_rad.sin_cos();
        let (s_yaw, c_yaw) = yaw_rad.sin_cos();
        #[rustfmt::skip]
        let rx = Matrix3::new(
            1.0, 0.0, 0.0,
            0.0, c_roll, -s_roll,
            0.0, s_roll, c_roll,
        );
        #[rustfmt::skip]
        let drx = Matrix3::new(
            0.0, 0.0, 0.0,
            0.0, -s_roll, -c_roll,
            0.0, c_roll, -s_roll,
        );
        #[rustfmt::skip]
        let ry = Matrix3::new(
            c_pitch, 0.0, s_pitch,
            0.0, 1.0, 0.0,
            -s_pitch, 0.0, c_pitch,
        );
        #[rustfmt::skip]
        let dry = Matrix3::new(
            -s_pitch, 0.0, c_pitch,
            0.0, 0.0, 0.0,
            -c_pitch, 0.0, -s_pitch,
        );
        #[rustfmt::skip]
        let rz = Matrix3::new(
            c_yaw, -s_yaw, 0.0,
            s_yaw, c_yaw, 0.0,
            0.0, 0.0, 1.0,
        );
        #[rustfmt::skip]
        let drz = Matrix3::new(
            -s_yaw, -c_yaw, 0.0,
            c_yaw, -s_yaw, 0.0,
            0.0, 0.0, 0.0,
        );
        let rz_ry = rz * ry;
        Self {
            rotation: rz_ry * rx,
            d_roll: rz_ry * drx,
            d_pitch: rz * dry * rx,
            d_yaw: drz * ry * rx,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/models.md §0, entry by entry.
    fn rotation_from_table(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
        let (sf, cf) = (roll.sin(), roll.cos());
        let (st, ct) = (pitch.sin(), pitch.cos());
        let (sp, cp) = (yaw.sin(), yaw.cos());
        [
            [ct * cp, -cf * sp + sf * st * cp, sf * sp + cf * st * cp],
            [ct * sp, cf * cp + sf * st * sp, -sf * cp + cf * st * sp],
            [-st, sf * ct, cf * ct],
        ]
    }

    #[test]
    fn rotation_matches_the_models_table() {
        let (roll, pitch, yaw) = (0.3, -0.2, 0.7);
        let attitude = Attitude::new(roll, pitch, yaw);
        let table = rotation_from_table(roll, pitch, yaw);
        for (row, table_row) in table.iter().enumerate() {
            for (col, value) in table_row.iter().enumerate() {
                assert!((attitude.rotation[(row, col)] - value).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn derivatives_match_central_differences_of_the_table() {
        let (roll, pitch, yaw) = (0.3, -0.2, 0.7);
        let attitude = Attitude::new(roll, pitch, yaw);
        let h = 1e-6;
        let diff = |f: &dyn Fn(f64) -> [[f64; 3]; 3], row: usize, col: usize| {
            (f(h)[row][col] - f(-h)[row][col]) / (2.0 * h)
        };
        for row in 0..3 {
            for col in 0..3 {
                let d_roll = diff(&|e| rotation_from_table(roll + e, pitch, yaw), row, col);
                let d_pitch = diff(&|e| rotation_from_table(roll, pitch + e, yaw), row, col);
                let d_yaw = diff(&|e| rotation_from_table(roll, pitch, yaw + e), row, col);
                assert!((attitude.d_roll[(row, col)] - d_roll).abs() < 1e-9);
                assert!((attitude.d_pitch[(row, col)] - d_pitch).abs() < 1e-9);
                assert!((attitude.d_yaw[(row, col)] - d_yaw).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn positive_roll_lowers_the_right_side_and_positive_pitch_the_nose() {
        let roll = Attitude::new(0.1, 0.0, 0.0).rotation * nalgebra::Vector3::new(0.0, -1.0, 0.0);
        assert!(roll.z < 0.0);
        let pitch = Attitude::new(0.0, 0.1, 0.0).rotation * nalgebra::Vector3::new(1.0, 0.0, 0.0);
        assert!(pitch.z < 0.0);
    }
}
