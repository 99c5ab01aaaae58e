//! Steering feel: the torque the steering system puts on the driver's hands, from the
//! front tyres' aligning moments, and the steering wheel's own motion when the driver lets go.
//!
//! ## Aligning moment of one front tyre
//!
//! The tyre's lateral force `F_y` acts behind the wheel centre by the pneumatic trail `t_p`
//! and behind the steer axis by the mechanical (caster) trail `t_m` as well; the moment
//! about the steer axis is `M = −(t_p + t_m)·F_y` (positive counter-clockwise seen from
//! above, like the steer angle: a tyre pushed to the left turns the wheel back to the right).
//!
//! The pneumatic trail is the brush model's with a parabolic pressure distribution
//! (Pacejka, *Tyre and Vehicle Dynamics*, 3rd ed., §3.2.2):
//!
//! ```text
//! t_p(α) = (a/3)·(1 − x)³ / (1 − x + x²/3),   x = θ·|tan α| < 1;   t_p = 0 for x ≥ 1
//! θ = C_α / (3·F_peak)
//! ```
//!
//! with `C_α` the tyre's cornering stiffness and `F_peak` its friction-limited peak force,
//! both those of the vehicle model's own Magic Formula tyre at the wheel's load, so the
//! trail vanishes where the brush tyre slides over its whole contact patch. `a` is half the
//! contact length, the chord of the tyre's circle at its deflection `δ = F_z/k_z`:
//! `a = √(2·R·δ − δ²)`. At small slip `t_p → a/3` and `M → −(a/3 + t_m)·C_α·α`: the closed
//! form the tests check. The slip angle alone sets the trail (combined slip changes `F_y`,
//! through the Magic Formula, not the trail's shape).
//!
//! ## The steering system
//!
//! A rigid column and rack with overall ratio `i` (steering-wheel angle / road-wheel angle,
//! ideal efficiency): the tyres load the steering wheel with `T_tyres = (M_left + M_right)/i`.
//! Rack and column have viscous damping `c` and dry friction `F` (smoothed over a small rate
//! `ω_F`: `F·tanh(θ̇/ω_F)`) and the whole system an inertia `J`, all referred to the steering
//! wheel. The power assist adds `G(v)` times the driver's torque (a boost curve of the
//! speed: `G` falls linearly from `assist_gain_parking` at standstill to
//! `assist_gain_high_speed` at `assist_fade_speed_m_s` and stays there).
//!
//! - **Held** (the driver sets the angle, as every EFDS input source does): the torque the
//!   driver's hands must apply is `T_hand = (c·θ̇ + F(θ̇) − T_tyres)/(1 + G)` (the
//!   driver's own wheel's inertia is the real wheel's, not modelled); what the wheel exerts on
//!   the hands, and what a force-feedback motor must produce, is its opposite:
//!
//!   ```text
//!   T_feel = (T_tyres − c·θ̇ − F(θ̇)) / (1 + G(v))       positive counter-clockwise
//!   ```
//!
//!   Steering left at speed, `T_feel` is negative: the wheel pulls back to the centre.
//! - **Hands off**: the assist has no driver's torque to multiply, and the wheel moves on
//!   its own: `J·θ̈ = T_tyres − c·θ̇ − F(θ̇)`, integrated semi-implicitly (rate first) at the
//!   vehicle's sub-step, with the rack's end stop. The felt torque is 0.
//!
//! Left out: the kingpin inclination's jacking torque (the car's weight lifting the body as
//! the wheels steer, which dominates at parking speeds), the torsion bar's compliance between
//! the steering wheel and the rack, and the assist motor's own dynamics.

use efds_config::SteeringParams;

/// The state of one front tyre that its aligning moment depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontTyre {
    /// Lateral force in the wheel frame, N, positive to the left.
    pub lateral_force_n: f64,
    /// Slip angle, rad (positive: force to the left).
    pub slip_angle_rad: f64,
    /// Normal load, N, ≥ 0.
    pub normal_load_n: f64,
    /// Cornering stiffness `∂F_y/∂α` at zero slip, N/rad.
    pub cornering_stiffness_n_rad: f64,
    /// Friction-limited peak of the lateral force, N.
    pub peak_force_n: f64,
}

/// Constants of the steering feel, from `[vehicle.steering]` and the tyre and car of
/// `[vehicle]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeringConstants {
    /// Tyre radius R, m.
    pub wheel_radius_m: f64,
    /// Tyre vertical stiffness k_z, N/m.
    pub tyre_vertical_stiffness_n_m: f64,
    /// Mechanical (caster) trail t_m, m.
    pub mechanical_trail_m: f64,
    /// Steering-wheel angle / road-wheel angle.
    pub steering_ratio: f64,
    /// Largest road-wheel angle (the rack's end stop), rad.
    pub steer_limit_rad: f64,
    /// Inertia J of the whole steering system at the steering wheel, kg·m².
    pub inertia_kg_m2: f64,
    /// Viscous damping c at the steering wheel, N·m·s/rad.
    pub damping_nms_rad: f64,
    /// Dry friction F at the steering wheel, N·m.
    pub friction_nm: f64,
    /// Rate ω_F over which the friction builds up, rad/s.
    pub friction_rate_rad_s: f64,
    /// Assist gain G at standstill.
    pub assist_gain_parking: f64,
    /// Assist gain G from `assist_fade_speed_m_s` up.
    pub assist_gain_high_speed: f64,
    /// Speed at which the assist gain reaches its high-speed value, m/s.
    pub assist_fade_speed_m_s: f64,
}

impl SteeringConstants {
    /// The constants of `params` for a car with `wheel_radius_m`, `tyre_vertical_stiffness_n_m`,
    /// `steering_ratio` and `steer_limit_rad`.
    pub fn new(
        params: &SteeringParams,
        wheel_radius_m: f64,
        tyre_vertical_stiffness_n_m: f64,
        steering_ratio: f64,
        steer_limit_rad: f64,
    ) -> Self {
        Self {
            wheel_radius_m,
            tyre_vertical_stiffness_n_m,
            mechanical_trail_m: params.mechanical_trail_m,
            steering_ratio,
            steer_limit_rad,
            inertia_kg_m2: params.inertia_kg_m2,
            damping_nms_rad: params.damping_nms_rad,
            friction_nm: params.friction_nm,
            friction_rate_rad_s: params.friction_rate_rad_s,
            assist_gain_parking: params.assist_gain_parking,
            assist_gain_high_speed: params.assist_gain_high_speed,
            assist_fade_speed_m_s: params.assist_fade_speed_m_s,
        }
    }

    /// Half the contact length a of a tyre carrying `normal_load_n`, m: the chord of the
    /// tyre's circle at its deflection (0 without load; at most the radius).
    pub fn contact_half_length_m(&self, normal_load_n: f64) -> f64 {
        let deflection_m =
            (normal_load_n.max(0.0) / self.tyre_vertical_stiffness_n_m).min(self.wheel_radius_m);
        (2.0 * self.wheel_radius_m * deflection_m - deflection_m * deflection_m)
            .max(0.0)
            .sqrt()
    }

    /// The pneumatic trail t_p of `tyre`, m (brush model, parabolic pressure).
    pub fn pneumatic_trail_m(&self, tyre: &FrontTyre) -> f64 {
        if tyre.peak_force_n <= 0.0 || tyre.cornering_stiffness_n_rad <= 0.0 {
            return 0.0;
        }
        let theta = tyre.cornering_stiffness_n_rad / (3.0 * tyre.peak_force_n);
        let x = theta * tyre.slip_angle_rad.tan().abs();
        if x.is_nan() || x >= 1.0 {
            return 0.0;
        }
        let a = self.contact_half_length_m(tyre.normal_load_n);
        a / 3.0 * (1.0 - x).powi(3) / (1.0 - x + x * x / 3.0)
    }

    /// The moment of `tyre` about its steer axis, N·m, positive counter-clockwise seen from
    /// above: `−(t_p + t_m)·F_y`.
    pub fn steer_axis_moment_nm(&self, tyre: &FrontTyre) -> f64 {
        -(self.pneumatic_trail_m(tyre) + self.mechanical_trail_m) * tyre.lateral_force_n
    }

    /// The assist gain G at `speed_m_s`.
    pub fn assist_gain(&self, speed_m_s: f64) -> f64 {
        let share = if self.assist_fade_speed_m_s > 0.0 {
            (speed_m_s.abs() / self.assist_fade_speed_m_s).min(1.0)
        } else {
            1.0
        };
        self.assist_gain_parking + (self.assist_gain_high_speed - self.assist_gain_parking) * share
    }

    /// Rack and column losses at the steering wheel at rate `rate_rad_s`, N·m (they oppose
    /// the motion): `c·θ̇ + F·tanh(θ̇/ω_F)`.
    pub fn losses_nm(&self, rate_rad_s: f64) -> f64 {
        // The config keeps ω_F > 0.
        let friction = self.friction_nm * (rate_rad_s / self.friction_rate_rad_s).tanh();
        self.damping_nms_rad * rate_rad_s + friction
    }
}

/// The steering column: its angle and rate, and the torque felt at the wheel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SteeringColumn {
    /// Steering-wheel angle, rad, positive counter-clockwise (left).
    pub angle_rad: f64,
    /// Its rate, rad/s.
    pub rate_rad_s: f64,
    /// Whether the driver has let go of the wheel.
    pub hands_off: bool,
    /// The torque the steering wheel exerts on the driver's hands, N·m, positive
    /// counter-clockwise (0 with hands off).
    pub torque_nm: f64,
    /// The tyres' load on the steering wheel `(M_left + M_right)/i`, N·m, of the last step.
    pub tyre_torque_nm: f64,
    /// The driver has just taken the wheel again: the next held step starts at rest from the
    /// driver's angle (no rate from the jump between the column's angle and the driver's).
    pub regrip: bool,
}

impl SteeringColumn {
    /// The steering-wheel angle the tyres see in a sub-step of `step_s` whose driver angle
    /// (the filtered input) is `driver_angle_rad`: the driver's while held (its rate taken
    /// from the previous sub-step's), the column's own with hands off.
    pub fn angle_for_substep(&mut self, driver_angle_rad: f64, step_s: f64) -> f64 {
        if !self.hands_off {
            self.rate_rad_s = if self.regrip {
                0.0
            } else {
                (driver_angle_rad - self.angle_rad) / step_s
            };
            self.regrip = false;
            self.angle_rad = driver_angle_rad;
        }
        self.angle_rad
    }

    /// After the sub-step's tyre forces: the felt torque (held) or the column's own motion
    /// over the next `step_s` (hands off), from the two front tyres' steer-axis moments
    /// `moments_nm` and the speed.
    pub fn finish_substep(
        &mut self,
        k: &SteeringConstants,
        moments_nm: [f64; 2],
        speed_m_s: f64,
        step_s: f64,
    ) {
        self.tyre_torque_nm = (moments_nm[0] + moments_nm[1]) / k.steering_ratio;
        if self.hands_off {
            let acceleration =
                (self.tyre_torque_nm - k.losses_nm(self.rate_rad_s)) / k.inertia_kg_m2;
            self.rate_rad_s += step_s * acceleration;
            self.angle_rad += step_s * self.rate_rad_s;
            let stop_rad = k.steer_limit_rad * k.steering_ratio;
            if self.angle_rad.abs() > stop_rad {
                self.angle_rad = self.angle_rad.clamp(-stop_rad, stop_rad);
                self.rate_rad_s = 0.0;
            }
            self.torque_nm = 0.0;
        } else {
            self.torque_nm = (self.tyre_torque_nm - k.losses_nm(self.rate_rad_s))
                / (1.0 + k.assist_gain(speed_m_s));
        }
    }

    /// Let go of the wheel (`true`: it moves on its own from where it is) or take it again
    /// (`false`: the driver's angle from the next sub-step, starting at rest).
    pub fn set_hands_off(&mut self, hands_off: bool) {
        if self.hands_off && !hands_off {
            self.regrip = true;
        }
        self.hands_off = hands_off;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn constants() -> SteeringConstants {
        SteeringConstants::new(
            &SteeringParams::default(),
            0.31,
            190_000.0,
            16.0,
            35.0_f64.to_radians(),
        )
    }

    fn tyre(slip_angle_rad: f64) -> FrontTyre {
        // 1·8·1.9·3300 N/rad and 1·3300 N: the default car's front tyre at its static load.
        let c_alpha = 8.0 * 1.9 * 3300.0;
        FrontTyre {
            lateral_force_n: c_alpha * slip_angle_rad,
            slip_angle_rad,
            normal_load_n: 3300.0,
            cornering_stiffness_n_rad: c_alpha,
            peak_force_n: 3300.0,
        }
    }

    #[test]
    fn contact_half_length_is_the_chord_at_the_deflection() {
        let k = constants();
        // δ = 3300/190 000 = 17.37 mm; a = √(2·0.31·δ − δ²), written out.
        let d: f64 = 3300.0 / 190_000.0;
        let expected = (0.62 * d - d * d).sqrt();
        assert!((k.contact_half_length_m(3300.0) - expected).abs() < 1e-12);
        assert!((expected - 0.1023).abs() < 1e-3, "{expected}");
        assert_eq!(k.contact_half_length_m(0.0), 0.0);
        assert_eq!(k.contact_half_length_m(-5.0), 0.0);
    }

    #[test]
    fn small_slip_aligning_moment_is_minus_trail_times_cornering_stiffness() {
        let k = constants();
        let a = k.contact_half_length_m(3300.0);
        // The trail falls as 1 − 2x for small x = θ·|tan α| (θ ≈ 5 here): at α ≤ 5e-5 the
        // moment is within 5e-4 of its limit.
        for alpha in [1e-5, -2e-5, 5e-5] {
            let t = tyre(alpha);
            let moment = k.steer_axis_moment_nm(&t);
            let closed = -(a / 3.0 + k.mechanical_trail_m) * t.cornering_stiffness_n_rad * alpha;
            assert!(
                (moment - closed).abs() < 5e-4 * closed.abs(),
                "α {alpha}: {moment} vs {closed}"
            );
        }
    }

    #[test]
    fn trail_is_the_brush_formula_and_vanishes_at_full_sliding() {
        let k = constants();
        let a = k.contact_half_length_m(3300.0);
        // θ = 8·1.9/3 = 5.0667: full sliding at tan α = 1/θ.
        let theta: f64 = 8.0 * 1.9 / 3.0;
        let sliding = (1.0 / theta).atan();
        for fraction in [0.1, 0.5, 0.9] {
            let alpha = (fraction / theta).atan();
            let x: f64 = fraction;
            // The brush model's M_z / F_y, from its printed polynomials.
            let fy = 3.0 * x * (1.0 - x + x * x / 3.0);
            let mz = -a * x * (1.0 - 3.0 * x + 3.0 * x * x - x * x * x);
            assert!((k.pneumatic_trail_m(&tyre(alpha)) - (-mz / fy)).abs() < 1e-12);
        }
        assert_eq!(k.pneumatic_trail_m(&tyre(sliding * 1.0001)), 0.0);
        assert_eq!(k.pneumatic_trail_m(&tyre(-0.5)), 0.0);
        // The trail falls monotonically with the slip.
        let mut last = f64::INFINITY;
        for i in 0..100 {
            let trail = k.pneumatic_trail_m(&tyre(sliding * f64::from(i) / 100.0));
            assert!(trail < last || trail == 0.0);
            last = trail;
        }
        // No load, no trail.
        let unloaded = FrontTyre {
            normal_load_n: 0.0,
            peak_force_n: 0.0,
            ..tyre(0.01)
        };
        assert_eq!(k.pneumatic_trail_m(&unloaded), 0.0);
    }

    #[test]
    fn a_left_steer_at_speed_pulls_the_wheel_back_to_the_right() {
        let k = constants();
        let mut column = SteeringColumn::default();
        let h = 5e-4;
        column.angle_for_substep(0.0, h);
        column.angle_for_substep(0.8, h);
        // Both front tyres pushed to the left (positive slip angle, positive force).
        let m = k.steer_axis_moment_nm(&tyre(0.02));
        column.rate_rad_s = 0.0;
        column.finish_substep(&k, [m, m], 20.0, h);
        assert!(m < 0.0);
        assert!(column.torque_nm < 0.0, "{column:?}");
        // The assist shares the load: (T_tyres)/(1 + G) with no motion.
        let expected = 2.0 * m / 16.0 / (1.0 + k.assist_gain(20.0));
        assert!((column.torque_nm - expected).abs() < 1e-12);
    }

    #[test]
    fn the_assist_falls_from_parking_to_high_speed() {
        let k = constants();
        assert_eq!(k.assist_gain(0.0), k.assist_gain_parking);
        assert_eq!(
            k.assist_gain(k.assist_fade_speed_m_s),
            k.assist_gain_high_speed
        );
        assert_eq!(
            k.assist_gain(2.0 * k.assist_fade_speed_m_s),
            k.assist_gain_high_speed
        );
        let middle = k.assist_gain(0.5 * k.assist_fade_speed_m_s);
        assert!((middle - 0.5 * (k.assist_gain_parking + k.assist_gain_high_speed)).abs() < 1e-12);
    }

    #[test]
    fn steering_faster_is_felt_as_damping_and_friction() {
        let k = constants();
        let mut column = SteeringColumn::default();
        let h = 5e-4;
        column.angle_for_substep(0.0, h);
        // 1 rad/s to the left with no tyre load: the wheel resists (clockwise torque).
        column.angle_for_substep(h, h);
        column.finish_substep(&k, [0.0, 0.0], 0.0, h);
        let expected = -(k.damping_nms_rad + k.friction_nm * (1.0 / k.friction_rate_rad_s).tanh())
            / (1.0 + k.assist_gain_parking);
        assert!((column.rate_rad_s - 1.0).abs() < 1e-9);
        assert!((column.torque_nm - expected).abs() < 1e-9, "{column:?}");
    }

    #[test]
    fn released_against_a_linear_spring_rings_down_with_its_damping_ratio() {
        // The column alone, hands off, loaded by a linear aligning stiffness K (the tyres'
        // moment at a fixed car): J·θ̈ + c·θ̇ + K·θ = 0 has ζ = c / (2·√(K·J)).
        let k = SteeringConstants {
            friction_nm: 0.0,
            ..constants()
        };
        let stiffness_nm_rad = 20.0;
        let zeta = k.damping_nms_rad / (2.0 * (stiffness_nm_rad * k.inertia_kg_m2).sqrt());
        let omega_n = (stiffness_nm_rad / k.inertia_kg_m2).sqrt();
        let mut column = SteeringColumn {
            angle_rad: 0.5,
            hands_off: true,
            ..SteeringColumn::default()
        };
        let h = 1e-5;
        let mut peaks = Vec::new();
        let mut last = (column.angle_rad, column.rate_rad_s);
        for _ in 0..200_000 {
            // Both tyres together give −K·θ at the steering wheel.
            let moment = -0.5 * stiffness_nm_rad * column.angle_rad * k.steering_ratio;
            column.finish_substep(&k, [moment, moment], 20.0, h);
            if last.1 > 0.0 && column.rate_rad_s <= 0.0 {
                peaks.push(column.angle_rad);
            }
            last = (column.angle_rad, column.rate_rad_s);
        }
        assert_eq!(column.torque_nm, 0.0);
        assert!(peaks.len() >= 2, "{peaks:?}");
        // Logarithmic decrement between successive positive peaks: 2πζ/√(1−ζ²).
        let decrement = (peaks[0] / peaks[1]).ln();
        let zeta_measured =
            decrement / (4.0 * std::f64::consts::PI.powi(2) + decrement.powi(2)).sqrt();
        assert!(
            (zeta_measured - zeta).abs() < 0.01 * zeta,
            "ζ {zeta_measured} vs {zeta} (ω_n {omega_n} rad/s)"
        );
    }

    #[test]
    fn hands_off_stops_at_the_rack_end() {
        let k = SteeringConstants {
            friction_nm: 0.0,
            damping_nms_rad: 0.0,
            ..constants()
        };
        let mut column = SteeringColumn {
            hands_off: true,
            ..SteeringColumn::default()
        };
        // A large constant push to the left.
        for _ in 0..100_000 {
            column.finish_substep(&k, [50.0, 50.0], 0.0, 1e-4);
        }
        let stop = k.steer_limit_rad * k.steering_ratio;
        assert!((column.angle_rad - stop).abs() < 1e-12, "{column:?}");
        assert_eq!(column.rate_rad_s, 0.0);
        // Taking the wheel again: the driver's angle at once, starting at rest (the jump from
        // the rack end to the driver's angle is no steering rate), and the tyres' load felt.
        column.set_hands_off(false);
        assert_eq!(column.angle_for_substep(1.0, 1e-4), 1.0);
        assert_eq!(column.rate_rad_s, 0.0);
        column.finish_substep(&k, [50.0, 50.0], 0.0, 1e-4);
        assert_eq!(
            column.torque_nm,
            100.0 / 16.0 / (1.0 + k.assist_gain_parking)
        );
        // The next step's rate is the driver's own again.
        column.angle_for_substep(1.0 + 1e-4, 1e-4);
        assert!((column.rate_rad_s - 1.0).abs() < 1e-9);
    }
}
