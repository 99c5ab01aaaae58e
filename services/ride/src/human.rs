//! The seated human of ISO 5982 (eq. 3.53–3.56, Table 3.11, docs/models.md §4.5): four masses
//! in a chain on the seat base, driven by its vertical displacement u_v.
//!
//! ```text
//! m0·ẍ0 = c1(ẋ1 − ẋ0) + c3(ẋ3 − ẋ0) − c0(ẋ0 − u̇_v) + k1(x1 − x0) + k3(x3 − x0) − k0(x0 − u_v)
//! m1·ẍ1 = c2(ẋ2 − ẋ1) − c1(ẋ1 − ẋ0) + k2(x2 − x1) − k1(x1 − x0)
//! m2·ẍ2 = −c2(ẋ2 − ẋ1) − k2(x2 − x1)
//! m3·ẍ3 = −c3(ẋ3 − ẋ0) − k3(x3 − x0)
//! ```
//!
//! x0 is the seat cushion (with the pelvis contact), x1 the thorax, x2 the head, x3 the
//! rest of the seated body; all from the static equilibrium (the model is linear, gravity
//! cancels with the preloads). The stiff, light cushion (k0/m0 with the damping
//! (c0 + c1 + c3)/m0 ≈ 1000 1/s) is the fastest mode: RK4 at 1 ms would sit at λ·dt ≈ 1,
//! inside the stability region but inaccurate, so the model takes [`HUMAN_SUBSTEPS`] RK4
//! substeps per step, with the seat motion interpolated linearly in between.

/// RK4 substeps per step.
pub const HUMAN_SUBSTEPS: usize = 4;

/// Table 3.11 (a 90 kg driver).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanParams {
    /// Masses m0 (cushion), m1 (thorax), m2 (head), m3 (seated body), kg.
    pub mass_kg: [f64; 4],
    /// Stiffnesses k0 (seat), k1 (thorax), k2 (head), k3 (seated body), N/m.
    pub stiffness_n_m: [f64; 4],
    /// Dampers c0 … c3, N·s/m.
    pub damping_n_s_m: [f64; 4],
}

impl Default for HumanParams {
    fn default() -> Self {
        Self {
            mass_kg: [2.0, 6.0, 2.0, 56.0],
            stiffness_n_m: [54_600.0, 9_990.0, 34_400.0, 36_200.0],
            damping_n_s_m: [278.0, 387.0, 234.0, 1_390.0],
        }
    }
}

/// Seat-base motion at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SeatMotion {
    /// Vertical displacement u_v, m (up).
    pub displacement_m: f64,
    /// Vertical velocity u̇_v, m/s.
    pub velocity_m_s: f64,
}

/// The seated human.
#[derive(Debug, Clone, PartialEq)]
pub struct SeatedHuman {
    params: HumanParams,
    position_m: [f64; 4],
    velocity_m_s: [f64; 4],
    acceleration_m_s2: [f64; 4],
}

impl SeatedHuman {
    /// At rest.
    pub fn new(params: HumanParams) -> Self {
        Self {
            params,
            position_m: [0.0; 4],
            velocity_m_s: [0.0; 4],
            acceleration_m_s2: [0.0; 4],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &HumanParams {
        &self.params
    }

    /// Head vertical acceleration ẍ2, m/s².
    pub fn head_acceleration_m_s2(&self) -> f64 {
        self.acceleration_m_s2[2]
    }

    /// Cushion vertical acceleration ẍ0, m/s².
    pub fn cushion_acceleration_m_s2(&self) -> f64 {
        self.acceleration_m_s2[0]
    }

    /// Displacements x0 … x3, m.
    pub fn position_m(&self) -> [f64; 4] {
        self.position_m
    }

    /// Velocities ẋ0 … ẋ3, m/s.
    pub fn velocity_m_s(&self) -> [f64; 4] {
        self.velocity_m_s
    }

    #[inline]
    fn accelerations(&self, x: &[f64; 4], v: &[f64; 4], seat: SeatMotion) -> [f64; 4] {
        let [m0, m1, m2, m3] = self.params.mass_kg;
        let [k0, k1, k2, k3] = self.params.stiffness_n_m;
        let [c0, c1, c2, c3] = self.params.damping_n_s_m;
        let thorax_n = c1 * (v[1] - v[0]) + k1 * (x[1] - x[0]);
        let head_n = c2 * (v[2] - v[1]) + k2 * (x[2] - x[1]);
        let body_n = c3 * (v[3] - v[0]) + k3 * (x[3] - x[0]);
        let seat_n = c0 * (v[0] - seat.velocity_m_s) + k0 * (x[0] - seat.displacement_m);
        [
            (thorax_n + body_n - seat_n) / m0,
            (head_n - thorax_n) / m1,
            -head_n / m2,
            -body_n / m3,
        ]
    }

    /// Advance by `dt_s` while the seat base moves linearly from `start` to `end`.
    pub fn step(&mut self, start: SeatMotion, end: SeatMotion, dt_s: f64) {
        let h = dt_s / HUMAN_SUBSTEPS as f64;
        let seat_at = |fraction: f64| SeatMotion {
            displacement_m: start.displacement_m
                + fraction * (end.displacement_m - start.displacement_m),
            velocity_m_s: start.velocity_m_s + fraction * (end.velocity_m_s - start.velocity_m_s),
        };
        let axpy = |x: &[f64; 4], d: &[f64; 4], s: f64| {
            [
                x[0] + s * d[0],
                x[1] + s * d[1],
                x[2] + s * d[2],
                x[3] + s * d[3],
            ]
        };
        for sub in 0..HUMAN_SUBSTEPS {
            let f0 = sub as f64 / HUMAN_SUBSTEPS as f64;
            let f_mid = (sub as f64 + 0.5) / HUMAN_SUBSTEPS as f64;
            let f1 = (sub as f64 + 1.0) / HUMAN_SUBSTEPS as f64;
            let (x, v) = (self.position_m, self.velocity_m_s);
            let a1 = self.accelerations(&x, &v, seat_at(f0));
            let (x2, v2) = (axpy(&x, &v, 0.5 * h), axpy(&v, &a1, 0.5 * h));
            let a2 = self.accelerations(&x2, &v2, seat_at(f_mid));
            let (x3, v3) = (axpy(&x, &v2, 0.5 * h), axpy(&v, &a2, 0.5 * h));
            let a3 = self.accelerations(&x3, &v3, seat_at(f_mid));
            let (x4, v4) = (axpy(&x, &v3, h), axpy(&v, &a3, h));
            let a4 = self.accelerations(&x4, &v4, seat_at(f1));
            for i in 0..4 {
                self.position_m[i] = x[i] + h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                self.velocity_m_s[i] = v[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
            }
        }
        self.acceleration_m_s2 = self.accelerations(&self.position_m, &self.velocity_m_s, end);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use nalgebra::{Complex, Matrix4, Vector4};

    /// The transmissibility |X2/U| by the complex frequency response of the equations
    /// (an independent solution: (−ω²M + iωC + K)·X = (k0 + iωc0)·U·e1).
    fn analytic_transmissibility(params: &HumanParams, frequency_hz: f64) -> f64 {
        let [m0, m1, m2, m3] = params.mass_kg;
        let [k0, k1, k2, k3] = params.stiffness_n_m;
        let [c0, c1, c2, c3] = params.damping_n_s_m;
        let w = 2.0 * std::f64::consts::PI * frequency_hz;
        let z = |k: f64, c: f64| Complex::new(k, w * c);
        let mass = |m: f64| Complex::new(-w * w * m, 0.0);
        let zero = Complex::new(0.0, 0.0);
        let matrix = Matrix4::new(
            mass(m0) + z(k0 + k1 + k3, c0 + c1 + c3),
            -z(k1, c1),
            zero,
            -z(k3, c3),
            -z(k1, c1),
            mass(m1) + z(k1 + k2, c1 + c2),
            -z(k2, c2),
            zero,
            zero,
            -z(k2, c2),
            mass(m2) + z(k2, c2),
            zero,
            -z(k3, c3),
            zero,
            zero,
            mass(m3) + z(k3, c3),
        );
        let rhs = Vector4::new(z(k0, c0), zero, zero, zero);
        let x = matrix.lu().solve(&rhs).unwrap();
        x[2].norm()
    }

    /// The steady-state head/seat amplitude ratio of the time-stepped model under a
    /// sinusoidal seat displacement (the in-phase and quadrature parts over whole periods).
    fn simulated_transmissibility(frequency_hz: f64) -> f64 {
        let mut human = SeatedHuman::new(HumanParams::default());
        let dt_s = 0.001;
        let w = 2.0 * std::f64::consts::PI * frequency_hz;
        let amplitude_m = 0.001;
        let seat = |t: f64| SeatMotion {
            displacement_m: amplitude_m * (w * t).sin(),
            velocity_m_s: amplitude_m * w * (w * t).cos(),
        };
        // Settle for 6 s (the slowest mode decays in well under 1 s), then measure over
        // whole periods (at least 2 s).
        let settle_steps = 6000;
        let periods = (2.0 * frequency_hz).ceil().max(1.0);
        let measure_steps = (periods / frequency_hz / dt_s).round() as usize;
        let (mut in_phase, mut quadrature) = (0.0, 0.0);
        for k in 0..settle_steps + measure_steps {
            let (t0, t1) = (k as f64 * dt_s, (k + 1) as f64 * dt_s);
            human.step(seat(t0), seat(t1), dt_s);
            if k >= settle_steps {
                let head_m = human.position_m()[2];
                in_phase += head_m * (w * t1).sin();
                quadrature += head_m * (w * t1).cos();
            }
        }
        let scale = 2.0 / measure_steps as f64;
        (in_phase * scale).hypot(quadrature * scale) / amplitude_m
    }

    #[test]
    fn transmissibility_seat_to_head_peaks_between_0_2_and_5_hz_and_matches_the_analytic() {
        let params = HumanParams::default();
        let frequencies: Vec<f64> = (0..=40)
            .map(|i| 0.1 * 10f64.powf(i as f64 / 16.0))
            .collect();
        let mut peak = (0.0, 0.0);
        for &f in &frequencies {
            let simulated = simulated_transmissibility(f);
            let analytic = analytic_transmissibility(&params, f);
            assert!(
                (simulated / analytic - 1.0).abs() < 0.01,
                "{f} Hz: simulated {simulated}, analytic {analytic}"
            );
            if simulated > peak.1 {
                peak = (f, simulated);
            }
        }
        // The analytic peak, on a fine grid.
        let fine_peak = (0..=4000)
            .map(|i| 0.1 * 10f64.powf(i as f64 / 1600.0))
            .map(|f| (f, analytic_transmissibility(&params, f)))
            .fold(
                (0.0, 0.0),
                |best, point| if point.1 > best.1 { point } else { best },
            );
        println!(
            "simulated peak {:.3} at {:.3} Hz; analytic peak {:.3} at {:.3} Hz; at 0.1 Hz {:.4}",
            peak.1,
            peak.0,
            fine_peak.1,
            fine_peak.0,
            analytic_transmissibility(&params, 0.1)
        );
        assert!(peak.0 > 0.2 && peak.0 < 5.0, "{peak:?}");
        assert!(fine_peak.0 > 0.2 && fine_peak.0 < 5.0, "{fine_peak:?}");
        // Resonant: more than 1 at the peak; 1 (rigid) towards 0 Hz.
        assert!(peak.1 > 1.2, "{peak:?}");
        assert!((analytic_transmissibility(&params, 0.01) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_seat_held_up_by_1_cm_lifts_every_mass_by_1_cm() {
        // Statics: with the seat base at u, every spring relaxes at x_i = u.
        let mut human = SeatedHuman::new(HumanParams::default());
        let up = SeatMotion {
            displacement_m: 0.01,
            velocity_m_s: 0.0,
        };
        for _ in 0..5000 {
            human.step(up, up, 0.001);
        }
        for x in human.position_m() {
            assert!((x - 0.01).abs() < 1e-7, "{x}");
        }
        assert!(human.head_acceleration_m_s2().abs() < 1e-6);
    }
}
