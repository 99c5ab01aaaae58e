//! A rate limiter.

use super::{require_positive, require_step, FilterError};

/// Limits how fast its output follows its input: per step the output moves towards the
/// input by at most `max_rate_per_s · T`.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLimiter {
    max_rate_per_s: f64,
    max_delta: f64,
    step_s: f64,
    output: f64,
    rate_per_s: f64,
    limited: bool,
}

impl RateLimiter {
    /// `max_rate_per_s` > 0 in units of the signal per second; `step_s` the period T, s.
    /// Starts at 0.
    pub fn new(max_rate_per_s: f64, step_s: f64) -> Result<Self, FilterError> {
        require_step(step_s)?;
        require_positive("max_rate_per_s", max_rate_per_s)?;
        Ok(Self {
            max_rate_per_s,
            max_delta: max_rate_per_s * step_s,
            step_s,
            output: 0.0,
            rate_per_s: 0.0,
            limited: false,
        })
    }

    /// Move towards `x` by at most the rate limit; returns the new output.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let wanted = x - self.output;
        let delta = wanted.clamp(-self.max_delta, self.max_delta);
        self.limited = delta != wanted;
        let previous = self.output;
        self.output = previous + delta;
        self.rate_per_s = (self.output - previous) / self.step_s;
        self.output
    }

    /// Back to 0.
    pub fn reset(&mut self) {
        self.reset_to(0.0);
    }

    /// Restart at `value`.
    pub fn reset_to(&mut self, value: f64) {
        self.output = value;
        self.rate_per_s = 0.0;
        self.limited = false;
    }

    /// The current output.
    pub fn output(&self) -> f64 {
        self.output
    }

    /// The slope of the last step, (y_k − y_{k−1})/T, per second.
    pub fn rate_per_s(&self) -> f64 {
        self.rate_per_s
    }

    /// True when the last step was limited.
    pub fn is_limited(&self) -> bool {
        self.limited
    }

    /// The rate limit, per second.
    pub fn max_rate_per_s(&self) -> f64 {
        self.max_rate_per_s
    }
}
