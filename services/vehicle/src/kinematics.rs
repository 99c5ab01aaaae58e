//! Body rates and the specific force at the driver's head.
//!
//! The body frame is the yaw frame of the single track (x along the heading in the road
//! plane, z up) rolled by φ and pitched by θ: `R = Rz(ψ)·Ry(θ)·Rx(φ)` (docs/models.md §0).

/// Euler angles, their rates and accelerations of the body.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct BodyAngles {
    /// Roll φ, rad, positive right side down.
    pub(crate) roll_rad: f64,
    /// Pitch θ, rad, positive nose down.
    pub(crate) pitch_rad: f64,
    /// φ̇, rad/s.
    pub(crate) roll_rate_rad_s: f64,
    /// θ̇, rad/s.
    pub(crate) pitch_rate_rad_s: f64,
    /// ψ̇, rad/s.
    pub(crate) yaw_rate_rad_s: f64,
    /// φ̈, rad/s².
    pub(crate) roll_acceleration_rad_s2: f64,
    /// θ̈, rad/s².
    pub(crate) pitch_acceleration_rad_s2: f64,
    /// ψ̈, rad/s².
    pub(crate) yaw_acceleration_rad_s2: f64,
}

/// Angular velocity (p, q, r) and angular acceleration of the body in body axes, from the
/// Cardan rates: `ω = T_ω·(ψ̇, θ̇, φ̇)` (docs/models.md §4.4) and its time derivative.
pub(crate) fn body_rates(angles: &BodyAngles) -> ([f64; 3], [f64; 3]) {
    let (sin_roll, cos_roll) = angles.roll_rad.sin_cos();
    let (sin_pitch, cos_pitch) = angles.pitch_rad.sin_cos();
    let roll_rate = angles.roll_rate_rad_s;
    let pitch_rate = angles.pitch_rate_rad_s;
    let yaw_rate = angles.yaw_rate_rad_s;
    let roll_acc = angles.roll_acceleration_rad_s2;
    let pitch_acc = angles.pitch_acceleration_rad_s2;
    let yaw_acc = angles.yaw_acceleration_rad_s2;

    let omega = [
        roll_rate - sin_pitch * yaw_rate,
        cos_roll * pitch_rate + sin_roll * cos_pitch * yaw_rate,
        cos_roll * cos_pitch * yaw_rate - sin_roll * pitch_rate,
    ];
    let omega_dot = [
        roll_acc - cos_pitch * pitch_rate * yaw_rate - sin_pitch * yaw_acc,
        -sin_roll * roll_rate * pitch_rate
            + cos_roll * pitch_acc
            + cos_roll * cos_pitch * roll_rate * yaw_rate
            - sin_roll * sin_pitch * pitch_rate * yaw_rate
            + sin_roll * cos_pitch * yaw_acc,
        -sin_roll * cos_pitch * roll_rate * yaw_rate - cos_roll * sin_pitch * pitch_rate * yaw_rate
            + cos_roll * cos_pitch * yaw_acc
            - cos_roll * roll_rate * pitch_rate
            - sin_roll * pitch_acc,
    ];
    (omega, omega_dot)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Specific force `f = a − g_vec` at the head in body axes, m/s².
///
/// `cg_acceleration_m_s2` is the CG's acceleration in the yaw frame (the road plane:
/// (u̇ − v·r, v̇ + u·r)); the flat road has no vertical part. Gravity and that acceleration
/// are turned into body axes through pitch and roll (`Rx(φ)ᵀ·Ry(θ)ᵀ`), then the head's lever
/// arm `head_m` (body axes, relative to the CG) adds `ω̇×r + ω×(ω×r)`.
pub(crate) fn specific_force_at_head(
    cg_acceleration_m_s2: [f64; 2],
    gravity_m_s2: f64,
    roll_rad: f64,
    pitch_rad: f64,
    omega_rad_s: [f64; 3],
    omega_dot_rad_s2: [f64; 3],
    head_m: [f64; 3],
) -> [f64; 3] {
    let (sin_roll, cos_roll) = roll_rad.sin_cos();
    let (sin_pitch, cos_pitch) = pitch_rad.sin_cos();
    let [a_x, a_y] = cg_acceleration_m_s2;
    // Ry(θ)ᵀ·(a_x, a_y, g), then Rx(φ)ᵀ.
    let pitched_x = cos_pitch * a_x - sin_pitch * gravity_m_s2;
    let pitched_z = sin_pitch * a_x + cos_pitch * gravity_m_s2;
    let at_cg = [
        pitched_x,
        cos_roll * a_y + sin_roll * pitched_z,
        -sin_roll * a_y + cos_roll * pitched_z,
    ];
    let tangential = cross(omega_dot_rad_s2, head_m);
    let centripetal = cross(omega_rad_s, cross(omega_rad_s, head_m));
    [
        at_cg[0] + tangential[0] + centripetal[0],
        at_cg[1] + tangential[1] + centripetal[1],
        at_cg[2] + tangential[2] + centripetal[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// R = Rz(ψ)·Ry(θ)·Rx(φ) written out as docs/models.md §0 prints it.
    fn rotation(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
        let (sf, cf) = roll.sin_cos();
        let (st, ct) = pitch.sin_cos();
        let (sp, cp) = yaw.sin_cos();
        [
            [ct * cp, -cf * sp + sf * st * cp, sf * sp + cf * st * cp],
            [ct * sp, cf * cp + sf * st * sp, -sf * cp + cf * st * sp],
            [-st, sf * ct, cf * ct],
        ]
    }

    fn angles_at(t: f64) -> (f64, f64, f64) {
        (
            0.1 * (2.0 * t).sin(),
            0.05 * (3.0 * t).cos(),
            0.7 * t + 0.2 * t * t,
        )
    }

    #[test]
    fn body_rates_match_the_derivative_of_the_rotation() {
        // Independent: ω̃ = Rᵀ·Ṙ by central differences of the printed matrix.
        let t = 0.37;
        let h = 1e-5;
        let r_at = |t: f64| {
            let (f, p, y) = angles_at(t);
            rotation(f, p, y)
        };
        let omega_at = |t: f64| {
            let (r0, rp, rm) = (r_at(t), r_at(t + h), r_at(t - h));
            let mut skew = [[0.0; 3]; 3];
            for (i, row) in skew.iter_mut().enumerate() {
                for (j, cell) in row.iter_mut().enumerate() {
                    *cell = (0..3)
                        .map(|k| r0[k][i] * (rp[k][j] - rm[k][j]) / (2.0 * h))
                        .sum();
                }
            }
            [skew[2][1], skew[0][2], skew[1][0]]
        };
        let d = 1e-4;
        let body_at = |t: f64| {
            let (f, p, y) = angles_at(t);
            let (fp, pp, yp) = angles_at(t + d);
            let (fm, pm, ym) = angles_at(t - d);
            BodyAngles {
                roll_rad: f,
                pitch_rad: p,
                roll_rate_rad_s: (fp - fm) / (2.0 * d),
                pitch_rate_rad_s: (pp - pm) / (2.0 * d),
                yaw_rate_rad_s: (yp - ym) / (2.0 * d),
                roll_acceleration_rad_s2: (fp - 2.0 * f + fm) / (d * d),
                pitch_acceleration_rad_s2: (pp - 2.0 * p + pm) / (d * d),
                yaw_acceleration_rad_s2: (yp - 2.0 * y + ym) / (d * d),
            }
        };
        let (omega, omega_dot) = body_rates(&body_at(t));
        let expected = omega_at(t);
        for i in 0..3 {
            assert!(
                (omega[i] - expected[i]).abs() < 1e-6,
                "{omega:?} {expected:?}"
            );
        }
        let dt = 1e-3;
        let (plus, _) = body_rates(&body_at(t + dt));
        let (minus, _) = body_rates(&body_at(t - dt));
        for i in 0..3 {
            let numeric = (plus[i] - minus[i]) / (2.0 * dt);
            assert!(
                (omega_dot[i] - numeric).abs() < 1e-4,
                "{i}: {omega_dot:?} {numeric}"
            );
        }
    }

    #[test]
    fn gravity_is_seen_through_roll_and_pitch() {
        // Rᵀ·(0, 0, g) is g times the last row of R.
        let (roll, pitch) = (0.08, -0.05);
        let f = specific_force_at_head([0.0, 0.0], 9.81, roll, pitch, [0.0; 3], [0.0; 3], [1.0; 3]);
        let r = rotation(roll, pitch, 0.3);
        for i in 0..3 {
            assert!((f[i] - 9.81 * r[2][i]).abs() < 1e-12);
        }
        let level = specific_force_at_head([0.0; 2], 9.81, 0.0, 0.0, [0.0; 3], [0.0; 3], [1.0; 3]);
        assert_eq!(level, [0.0, 0.0, 9.81]);
    }

    #[test]
    fn a_yaw_rate_adds_the_centripetal_term_of_the_lever_arm() {
        // Head 0.5 m ahead of the CG, pure yaw rate r: the head sees −r²·0.5 along x.
        let f = specific_force_at_head(
            [0.0; 2],
            9.81,
            0.0,
            0.0,
            [0.0, 0.0, 2.0],
            [0.0, 0.0, 3.0],
            [0.5, 0.0, 0.0],
        );
        assert!((f[0] + 2.0).abs() < 1e-12);
        assert!((f[1] - 1.5).abs() < 1e-12);
        assert!((f[2] - 9.81).abs() < 1e-12);
    }
}
