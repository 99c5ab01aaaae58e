//! The scripted driver's pedals: a PI speed controller on a ramped speed reference.
//!
//! The controller's output `u = kp·e + ki·∫e dt` (e = reference − speed, both m/s) is one
//! pedal signal in [−1, 1]: `u > 0` is throttle, `u < 0` is brake, so the two pedals are
//! never pressed together. The integrator stops while the output is saturated in the
//! direction the error pushes (conditional integration), so a long ramp does not wind it
//! up. The reference moves to a new set speed at `reference_acceleration_m_s2`, the way a
//! driver accelerates briskly but not flat out; while it moves, the integrator holds too:
//! the lag behind a ramp is the proportional part's to answer, and integrating it would
//! store an integral that makes the speed overshoot when the ramp ends (with the test
//! vehicle of the closed-loop tests: 5 % overshoot at 60 km/h with integration, 0.4 %
//! without).

/// Throttle and brake, each 0…1; at most one of them is above 0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pedals {
    /// Throttle pedal, 0…1.
    pub throttle_ratio: f64,
    /// Brake pedal, 0…1.
    pub brake_ratio: f64,
}

impl Pedals {
    /// Both pedals released.
    pub const RELEASED: Pedals = Pedals {
        throttle_ratio: 0.0,
        brake_ratio: 0.0,
    };

    /// Only the brake, at `brake_ratio` (clamped to 0…1).
    pub fn brake(brake_ratio: f64) -> Self {
        Self {
            throttle_ratio: 0.0,
            brake_ratio: brake_ratio.clamp(0.0, 1.0),
        }
    }

    /// The pedals for one signed pedal signal in [−1, 1].
    fn from_signal(signal: f64) -> Self {
        let signal = if signal.is_finite() {
            signal.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        if signal >= 0.0 {
            Self {
                throttle_ratio: signal,
                brake_ratio: 0.0,
            }
        } else {
            Self {
                throttle_ratio: 0.0,
                brake_ratio: -signal,
            }
        }
    }
}

/// PI speed control on a ramped reference.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedController {
    kp_s_per_m: f64,
    ki_per_m: f64,
    reference_acceleration_m_s2: f64,
    /// The ramped reference, m/s; `None` until the first measured speed (it starts there).
    reference_m_s: Option<f64>,
    /// ∫(reference − speed) dt, m.
    integral_m: f64,
}

impl SpeedController {
    /// A controller with gains `kp` (pedal per m/s, s/m) and `ki` (pedal per m, 1/m).
    pub fn new(kp_s_per_m: f64, ki_per_m: f64, reference_acceleration_m_s2: f64) -> Self {
        Self {
            kp_s_per_m,
            ki_per_m,
            reference_acceleration_m_s2,
            reference_m_s: None,
            integral_m: 0.0,
        }
    }

    /// Forget the reference and the integral: the next update starts from the speed it sees.
    pub fn reset(&mut self) {
        self.reference_m_s = None;
        self.integral_m = 0.0;
    }

    /// The current (ramped) speed reference, m/s, if started.
    pub fn reference_m_s(&self) -> Option<f64> {
        self.reference_m_s
    }

    /// One controller step of `dt_s` towards `set_speed_m_s` with the measured
    /// `speed_m_s` (both m/s).
    pub fn update(&mut self, set_speed_m_s: f64, speed_m_s: f64, dt_s: f64) -> Pedals {
        let dt_s = dt_s.max(0.0);
        let previous_m_s = self.reference_m_s.unwrap_or(speed_m_s);
        let max_change_m_s = self.reference_acceleration_m_s2 * dt_s;
        // Arrive exactly at the set speed (a + (b − a) need not equal b in floating point).
        let reference_m_s = if (set_speed_m_s - previous_m_s).abs() <= max_change_m_s {
            set_speed_m_s
        } else {
            previous_m_s + (set_speed_m_s - previous_m_s).clamp(-max_change_m_s, max_change_m_s)
        };
        self.reference_m_s = Some(reference_m_s);

        let error_m_s = reference_m_s - speed_m_s;
        let ramping = reference_m_s != set_speed_m_s;
        let candidate_integral_m = self.integral_m + error_m_s * dt_s;
        let signal = self.kp_s_per_m * error_m_s + self.ki_per_m * candidate_integral_m;
        let pushing_further =
            (signal > 1.0 && error_m_s > 0.0) || (signal < -1.0 && error_m_s < 0.0);
        if !ramping && !pushing_further && candidate_integral_m.is_finite() {
            self.integral_m = candidate_integral_m;
        }
        Pedals::from_signal(self.kp_s_per_m * error_m_s + self.ki_per_m * self.integral_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_part_and_pedal_split() {
        // kp 0.3 s/m, no integral: 1 m/s below → throttle 0.3; 2 m/s above → brake 0.6.
        let mut controller = SpeedController::new(0.3, 0.0, 100.0);
        let pedals = controller.update(11.0, 10.0, 0.0);
        // dt = 0: the reference starts at the measured speed and cannot move yet.
        assert_eq!(pedals, Pedals::RELEASED);
        let pedals = controller.update(11.0, 10.0, 0.02);
        assert!((pedals.throttle_ratio - 0.3).abs() < 1e-12 && pedals.brake_ratio == 0.0);
        let pedals = controller.update(11.0, 13.0, 0.02);
        assert!((pedals.brake_ratio - 0.6).abs() < 1e-12 && pedals.throttle_ratio == 0.0);
    }

    #[test]
    fn reference_ramps_at_the_configured_acceleration() {
        // 2 m/s² for 50 steps of 20 ms: 2 m/s.
        let mut controller = SpeedController::new(0.3, 0.1, 2.0);
        controller.update(20.0, 0.0, 0.0);
        for _ in 0..50 {
            controller.update(20.0, 0.0, 0.02);
        }
        let reference_m_s = controller.reference_m_s().unwrap_or(f64::NAN);
        assert!((reference_m_s - 2.0).abs() < 1e-12, "{reference_m_s}");
    }

    #[test]
    fn integrator_does_not_wind_up_while_saturated() {
        // A speed stuck 10 m/s low for 100 s saturates the throttle; once the speed is at the
        // reference the integral must be what it was before saturation (0), not 1000 m.
        let mut controller = SpeedController::new(0.3, 0.1, 1000.0);
        controller.update(10.0, 0.0, 0.0);
        for _ in 0..5000 {
            let pedals = controller.update(10.0, 0.0, 0.02);
            assert_eq!(pedals.throttle_ratio, 1.0);
        }
        let pedals = controller.update(10.0, 10.0, 0.02);
        assert!(pedals.throttle_ratio < 0.05, "{pedals:?}");
    }
}
