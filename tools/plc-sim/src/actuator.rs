//! One simulated linear actuator under its PLC's position loop.
//!
//! The loop is modelled as a first-order lag behind the setpoint (time constant τ),
//! discretised exactly (the lag's own step, `x + (target − x)(1 − e^(−Δt/τ))`, not a
//! forward-Euler step, so that samples lie on `1 − e^(−t/τ)`), whose velocity is then
//! limited to the speed bound and whose change of velocity is limited to the
//! acceleration bound: a motor cannot follow a lag demand faster than its drive allows.

/// The model's parameters, fixed for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorModel {
    /// Simulation step, s.
    step_s: f64,
    /// `e^(−step/τ)`: the share of the setpoint error left after one step.
    decay_per_step: f64,
    /// Speed bound, m/s.
    max_speed_m_s: f64,
    /// Largest change of speed in one step (acceleration bound × step), m/s.
    max_speed_change_m_s: f64,
}

/// The motion state of one actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorState {
    /// Stroke from the retracted end, m.
    pub stroke_m: f64,
    /// Stroke velocity, m/s.
    pub velocity_m_s: f64,
}

impl ActuatorState {
    /// At rest at `stroke_m`.
    pub fn at_rest(stroke_m: f64) -> Self {
        Self {
            stroke_m,
            velocity_m_s: 0.0,
        }
    }
}

impl ActuatorModel {
    /// A model with lag time constant `time_constant_s`, the given speed and acceleration
    /// bounds, stepped every `step_s` seconds (all > 0, checked by the config).
    pub fn new(
        time_constant_s: f64,
        max_speed_m_s: f64,
        max_acceleration_m_s2: f64,
        step_s: f64,
    ) -> Self {
        Self {
            step_s,
            decay_per_step: (-step_s / time_constant_s).exp(),
            max_speed_m_s,
            max_speed_change_m_s: max_acceleration_m_s2 * step_s,
        }
    }

    /// The step, s.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Advance one step towards `target_m`, no faster than `speed_limit_m_s` (itself
    /// capped at the model's speed bound; parking uses a lower one).
    pub fn step(&self, state: &mut ActuatorState, target_m: f64, speed_limit_m_s: f64) {
        let lag_stroke_m = target_m + (state.stroke_m - target_m) * self.decay_per_step;
        let speed_limit_m_s = speed_limit_m_s.min(self.max_speed_m_s);
        let wanted_m_s = ((lag_stroke_m - state.stroke_m) / self.step_s)
            .clamp(-speed_limit_m_s, speed_limit_m_s);
        let velocity_m_s = wanted_m_s.clamp(
            state.velocity_m_s - self.max_speed_change_m_s,
            state.velocity_m_s + self.max_speed_change_m_s,
        );
        state.velocity_m_s = velocity_m_s;
        state.stroke_m += velocity_m_s * self.step_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP_S: f64 = 0.001;
    const TAU_S: f64 = 0.02;

    #[test]
    fn small_step_follows_the_first_order_closed_form() {
        // 5 mm: the lag's first-step demand 5 mm × (1 − e^(−0.05)) / 1 ms = 0.244 m/s
        // stays below 1 m/s; a huge acceleration bound keeps that limit out too.
        let model = ActuatorModel::new(TAU_S, 1.0, 1.0e9, STEP_S);
        let mut state = ActuatorState::at_rest(0.175);
        let step_m = 0.005;
        for k in 1..=200 {
            model.step(&mut state, 0.175 + step_m, 1.0);
            let t_s = f64::from(k) * STEP_S;
            let expected_m = 0.175 + step_m * (1.0 - (-t_s / TAU_S).exp());
            assert!(
                (state.stroke_m - expected_m).abs() < 1e-12,
                "t = {t_s}: {} vs {expected_m}",
                state.stroke_m
            );
            assert!(state.velocity_m_s <= 1.0);
        }
        // One time constant: 63.2 % of the step.
        let mut at_tau = ActuatorState::at_rest(0.0);
        for _ in 0..20 {
            model.step(&mut at_tau, 1.0e-3, 1.0);
        }
        assert!((at_tau.stroke_m - 0.632_120_558_8e-3).abs() < 1e-12);
    }

    #[test]
    fn large_step_runs_at_the_speed_limit_then_lags() {
        // 100 mm: the lag demands more than 1 m/s while the error exceeds
        // 1 mm / (1 − e^(−0.05)) = 20.50 mm, i.e. for 80 steps of 1 mm (the 80th starts
        // at 21 mm); then the remaining 20 mm decay as e^(−t/τ).
        let model = ActuatorModel::new(TAU_S, 1.0, 1.0e9, STEP_S);
        let mut state = ActuatorState::at_rest(0.1);
        let target_m = 0.2;
        for k in 1..=80 {
            model.step(&mut state, target_m, 1.0);
            let expected_m = 0.1 + f64::from(k) * 1.0 * STEP_S;
            assert!((state.stroke_m - expected_m).abs() < 1e-12, "k = {k}");
            assert_eq!(state.velocity_m_s, 1.0);
        }
        for k in 1..=40 {
            model.step(&mut state, target_m, 1.0);
            let expected_m = 0.020 * (-f64::from(k) * STEP_S / TAU_S).exp();
            assert!(
                ((target_m - state.stroke_m) - expected_m).abs() < 1e-12,
                "k = {k}"
            );
            assert!(state.velocity_m_s < 1.0);
        }
    }

    #[test]
    fn start_from_rest_is_acceleration_limited() {
        // 19.6 m/s² from rest: after k steps v = k·a·Δt and x = a·Δt²·k(k+1)/2, which is
        // ½·a·t² plus at most ½·a·t·Δt (the discretisation).
        let acceleration_m_s2 = 19.6;
        let model = ActuatorModel::new(TAU_S, 1.0, acceleration_m_s2, STEP_S);
        let mut state = ActuatorState::at_rest(0.0);
        for k in 1..=20 {
            model.step(&mut state, 0.1, 1.0);
            let t_s = f64::from(k) * STEP_S;
            assert!((state.velocity_m_s - acceleration_m_s2 * t_s).abs() < 1e-12);
            let continuous_m = 0.5 * acceleration_m_s2 * t_s * t_s;
            let excess_m = state.stroke_m - continuous_m;
            assert!(
                excess_m >= -1e-15 && excess_m <= 0.5 * acceleration_m_s2 * t_s * STEP_S + 1e-15,
                "k = {k}: {excess_m}"
            );
        }
    }

    #[test]
    fn a_lower_speed_limit_caps_the_motion() {
        let model = ActuatorModel::new(TAU_S, 1.0, 1.0e9, STEP_S);
        let mut state = ActuatorState::at_rest(0.2);
        for k in 1..=100 {
            model.step(&mut state, 0.175, 0.05);
            assert!((state.stroke_m - (0.2 - 0.05 * f64::from(k) * STEP_S)).abs() < 1e-12);
        }
    }
}
