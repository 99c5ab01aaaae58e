//! Trapezoidal integrators.

use super::{require_step, FilterError};

/// A trapezoidal integrator: `y_k = y_{k−1} + T/2·(x_k + x_{k−1})` (Tustin of 1/s).
/// Its output is the exact integral of the input interpolated linearly between samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Integrator {
    half_step_s: f64,
    previous_input: f64,
    output: f64,
}

impl Integrator {
    /// `step_s`: the period T, s. Starts at 0 with a previous input of 0.
    pub fn new(step_s: f64) -> Result<Self, FilterError> {
        require_step(step_s)?;
        Ok(Self {
            half_step_s: 0.5 * step_s,
            previous_input: 0.0,
            output: 0.0,
        })
    }

    /// Integrate one sample; returns the new output.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        self.output += self.half_step_s * (x + self.previous_input);
        self.previous_input = x;
        self.output
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.previous_input = 0.0;
        self.output = 0.0;
    }

    /// The current output.
    pub fn output(&self) -> f64 {
        self.output
    }

    /// The last input (the derivative of the output at the last sample).
    pub fn previous_input(&self) -> f64 {
        self.previous_input
    }
}

/// Two trapezoidal integrators in series: acceleration → velocity → position.
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleIntegrator {
    velocity: Integrator,
    position: Integrator,
}

impl DoubleIntegrator {
    /// `step_s`: the period T, s. Starts at rest.
    pub fn new(step_s: f64) -> Result<Self, FilterError> {
        Ok(Self {
            velocity: Integrator::new(step_s)?,
            position: Integrator::new(step_s)?,
        })
    }

    /// Integrate one acceleration sample; returns the new position.
    #[inline]
    pub fn step(&mut self, acceleration: f64) -> f64 {
        let velocity = self.velocity.step(acceleration);
        self.position.step(velocity)
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.velocity.reset();
        self.position.reset();
    }

    /// The current velocity (first integral).
    pub fn velocity(&self) -> f64 {
        self.velocity.output()
    }

    /// The current position (second integral).
    pub fn position(&self) -> f64 {
        self.position.output()
    }
}
