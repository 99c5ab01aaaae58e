//! The quarter car (eq. 3.27–3.28, Table 3.8, docs/models.md §4.1):
//!
//! ```text
//! m_A·z̈_A = −c_A(ż_A − ż_R) − k_A(z_A − z_R)
//! m_R·z̈_R =  c_A(ż_A − ż_R) + k_A(z_A − z_R) − k_R(z_R − z_q)
//! F_wd = k_R(z_R − z_q)            (dynamic wheel load)
//! ```
//!
//! Displacements are measured from the static equilibrium, where gravity and the spring
//! preloads cancel. One addition to the printed model: the tyre cannot pull, so when the
//! dynamic load would exceed the static load `(m_A + m_R)·g` in tension the wheel lifts off
//! and the tyre force is zero. Integration: classical Runge–Kutta (RK4) with the road
//! height interpolated linearly over the step; at 1 ms the wheel mode (9.4 Hz) is resolved
//! with ω·dt = 0.06, far inside RK4's stability region.

use crate::GRAVITY_M_S2;

/// Table 3.8.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuarterCarParams {
    /// Body mass carried by the corner, m_A, kg.
    pub body_mass_kg: f64,
    /// Wheel (unsprung) mass, m_R, kg.
    pub wheel_mass_kg: f64,
    /// Suspension spring, k_A, N/m.
    pub spring_n_m: f64,
    /// Suspension damper, c_A, N·s/m.
    pub damper_n_s_m: f64,
    /// Tyre vertical stiffness, k_R, N/m.
    pub tyre_n_m: f64,
}

impl Default for QuarterCarParams {
    fn default() -> Self {
        Self {
            body_mass_kg: 290.0,
            wheel_mass_kg: 59.0,
            spring_n_m: 16_182.0,
            damper_n_s_m: 1000.0,
            tyre_n_m: 190_000.0,
        }
    }
}

impl QuarterCarParams {
    /// The undamped natural frequencies (body, wheel) in Hz: the roots of
    /// `m_A·m_R·ω⁴ − (k_A·m_R + (k_A + k_R)·m_A)·ω² + k_A·k_R = 0` (docs/models.md §4.1).
    pub fn undamped_natural_frequencies_hz(&self) -> [f64; 2] {
        let (ma, mr, ka, kr) = (
            self.body_mass_kg,
            self.wheel_mass_kg,
            self.spring_n_m,
            self.tyre_n_m,
        );
        let a = ma * mr;
        let b = -(ka * mr + (ka + kr) * ma);
        let c = ka * kr;
        let root = (b * b - 4.0 * a * c).max(0.0).sqrt();
        let low = (-b - root) / (2.0 * a);
        let high = (-b + root) / (2.0 * a);
        let hz = |omega2: f64| omega2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
        [hz(low), hz(high)]
    }

    fn static_tyre_load_n(&self) -> f64 {
        (self.body_mass_kg + self.wheel_mass_kg) * GRAVITY_M_S2
    }
}

/// State, from the static equilibrium.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct QuarterCarState {
    /// Body displacement z_A, m (up).
    pub body_m: f64,
    /// Body velocity, m/s.
    pub body_m_s: f64,
    /// Wheel displacement z_R, m (up).
    pub wheel_m: f64,
    /// Wheel velocity, m/s.
    pub wheel_m_s: f64,
}

/// The quarter car.
#[derive(Debug, Clone, PartialEq)]
pub struct QuarterCar {
    params: QuarterCarParams,
    state: QuarterCarState,
    body_acceleration_m_s2: f64,
    wheel_acceleration_m_s2: f64,
    road_m: f64,
}

impl QuarterCar {
    /// At rest in static equilibrium on a road at height 0.
    pub fn new(params: QuarterCarParams) -> Self {
        Self::with_state(params, QuarterCarState::default())
    }

    /// From a given state (e.g. a displaced body for a free-vibration test).
    pub fn with_state(params: QuarterCarParams, state: QuarterCarState) -> Self {
        let mut car = Self {
            params,
            state,
            body_acceleration_m_s2: 0.0,
            wheel_acceleration_m_s2: 0.0,
            road_m: 0.0,
        };
        let [body, wheel] = car.accelerations(&state, 0.0);
        car.body_acceleration_m_s2 = body;
        car.wheel_acceleration_m_s2 = wheel;
        car
    }

    /// The parameters.
    pub fn params(&self) -> &QuarterCarParams {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> QuarterCarState {
        self.state
    }

    /// Body acceleration at the end of the last step, m/s² (up).
    pub fn body_acceleration_m_s2(&self) -> f64 {
        self.body_acceleration_m_s2
    }

    /// Wheel acceleration at the end of the last step, m/s² (up).
    pub fn wheel_acceleration_m_s2(&self) -> f64 {
        self.wheel_acceleration_m_s2
    }

    /// Dynamic wheel load F_wd = k_R(z_R − z_q) at the end of the last step, N (positive:
    /// the tyre less loaded than at rest; during lift-off it is the static load).
    pub fn dynamic_wheel_load_n(&self) -> f64 {
        (self.params.tyre_n_m * (self.state.wheel_m - self.road_m))
            .min(self.params.static_tyre_load_n())
    }

    /// The tyre force change from the static load, N (up on the wheel), with lift-off.
    #[inline]
    fn tyre_force_n(&self, wheel_m: f64, road_m: f64) -> f64 {
        let dynamic = self.params.tyre_n_m * (road_m - wheel_m);
        dynamic.max(-self.params.static_tyre_load_n())
    }

    #[inline]
    fn accelerations(&self, state: &QuarterCarState, road_m: f64) -> [f64; 2] {
        let p = &self.params;
        let suspension_n = -p.damper_n_s_m * (state.body_m_s - state.wheel_m_s)
            - p.spring_n_m * (state.body_m - state.wheel_m);
        let tyre_n = self.tyre_force_n(state.wheel_m, road_m);
        [
            suspension_n / p.body_mass_kg,
            (-suspension_n + tyre_n) / p.wheel_mass_kg,
        ]
    }

    #[inline]
    fn derivative(&self, state: &QuarterCarState, road_m: f64) -> QuarterCarState {
        let [body, wheel] = self.accelerations(state, road_m);
        QuarterCarState {
            body_m: state.body_m_s,
            body_m_s: body,
            wheel_m: state.wheel_m_s,
            wheel_m_s: wheel,
        }
    }

    /// One RK4 step of `dt_s` with the road going linearly from `road_start_m` to
    /// `road_end_m` over it.
    pub fn step(&mut self, road_start_m: f64, road_end_m: f64, dt_s: f64) {
        let road_mid_m = 0.5 * (road_start_m + road_end_m);
        let s0 = self.state;
        let add = |s: &QuarterCarState, d: &QuarterCarState, h: f64| QuarterCarState {
            body_m: s.body_m + h * d.body_m,
            body_m_s: s.body_m_s + h * d.body_m_s,
            wheel_m: s.wheel_m + h * d.wheel_m,
            wheel_m_s: s.wheel_m_s + h * d.wheel_m_s,
        };
        let k1 = self.derivative(&s0, road_start_m);
        let k2 = self.derivative(&add(&s0, &k1, 0.5 * dt_s), road_mid_m);
        let k3 = self.derivative(&add(&s0, &k2, 0.5 * dt_s), road_mid_m);
        let k4 = self.derivative(&add(&s0, &k3, dt_s), road_end_m);
        let h6 = dt_s / 6.0;
        self.state = QuarterCarState {
            body_m: s0.body_m + h6 * (k1.body_m + 2.0 * k2.body_m + 2.0 * k3.body_m + k4.body_m),
            body_m_s: s0.body_m_s
                + h6 * (k1.body_m_s + 2.0 * k2.body_m_s + 2.0 * k3.body_m_s + k4.body_m_s),
            wheel_m: s0.wheel_m
                + h6 * (k1.wheel_m + 2.0 * k2.wheel_m + 2.0 * k3.wheel_m + k4.wheel_m),
            wheel_m_s: s0.wheel_m_s
                + h6 * (k1.wheel_m_s + 2.0 * k2.wheel_m_s + 2.0 * k3.wheel_m_s + k4.wheel_m_s),
        };
        self.road_m = road_end_m;
        let [body, wheel] = self.accelerations(&self.state, road_end_m);
        self.body_acceleration_m_s2 = body;
        self.wheel_acceleration_m_s2 = wheel;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::test_support::dominant_frequencies_hz;

    #[test]
    fn closed_form_natural_frequencies_are_those_of_models_md() {
        let [body, wheel] = QuarterCarParams::default().undamped_natural_frequencies_hz();
        println!("closed form: body {body:.4} Hz, wheel {wheel:.4} Hz");
        // docs/models.md prints three digits: agreement to one unit of the last one.
        assert!((body - 1.140).abs() < 0.001, "{body}");
        assert!((wheel - 9.41).abs() < 0.005, "{wheel}");
    }

    #[test]
    fn free_vibration_of_the_undamped_model_rings_at_the_closed_form_frequencies() {
        let params = QuarterCarParams {
            damper_n_s_m: 0.0,
            ..QuarterCarParams::default()
        };
        // A displaced body and wheel excite both modes; 1 mm keeps the tyre on the road.
        let mut car = QuarterCar::with_state(
            params,
            QuarterCarState {
                body_m: 0.01,
                wheel_m: -0.002,
                ..QuarterCarState::default()
            },
        );
        let dt_s = 0.001;
        let mut wheel = Vec::with_capacity(100_000);
        for _ in 0..100_000 {
            car.step(0.0, 0.0, dt_s);
            wheel.push(car.state().wheel_m);
        }
        let [low, high] = dominant_frequencies_hz(&wheel, dt_s, (0.3, 3.0), (5.0, 20.0));
        let [body, hop] = params.undamped_natural_frequencies_hz();
        println!("free vibration: {low:.4} Hz and {high:.4} Hz; closed form {body:.4}, {hop:.4}");
        assert!((low / body - 1.0).abs() < 0.002, "{low} vs {body}");
        assert!((high / hop - 1.0).abs() < 0.002, "{high} vs {hop}");
    }

    #[test]
    fn a_step_up_in_the_road_lifts_the_car_by_the_step_and_the_damper_settles_it() {
        let mut car = QuarterCar::new(QuarterCarParams::default());
        let mut peak_m: f64 = 0.0;
        for _ in 0..10_000 {
            car.step(0.02, 0.02, 0.001);
            peak_m = peak_m.max(car.state().body_m);
        }
        let state = car.state();
        assert!((state.body_m - 0.02).abs() < 1e-5, "{state:?}");
        assert!((state.wheel_m - 0.02).abs() < 1e-5, "{state:?}");
        // Damping ratio c/(2·sqrt(k·m)) ≈ 0.23: some overshoot, then rest.
        assert!(peak_m > 0.02 && peak_m < 0.04, "{peak_m}");
        assert!(car.dynamic_wheel_load_n().abs() < 1.0);
    }

    #[test]
    fn the_tyre_lifts_off_instead_of_pulling() {
        let mut car = QuarterCar::new(QuarterCarParams::default());
        // A 0.2 m drop: far more than the static tyre deflection (349·9.81/190000 = 18 mm).
        let mut minimum_tyre_force_n = f64::MAX;
        for _ in 0..200 {
            car.step(-0.2, -0.2, 0.001);
            let total =
                car.params().static_tyre_load_n() + car.tyre_force_n(car.state().wheel_m, -0.2);
            minimum_tyre_force_n = minimum_tyre_force_n.min(total);
        }
        assert!(minimum_tyre_force_n >= 0.0);
        // In free fall for the first instants the wheel accelerates at about −g and more.
        assert!(car.state().wheel_m < 0.0);
    }
}
