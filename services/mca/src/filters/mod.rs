//! Discrete filters for motion cueing: first- and second-order sections obtained by the
//! bilinear (Tustin) transform of their continuous transfer functions, a cascade of
//! them, a rate limiter and trapezoidal integrators.
//!
//! Every section is a direct form II transposed realisation, normalised so that the
//! leading denominator coefficient is 1:
//!
//! ```text
//! H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)
//! y = b0·x + s1;   s1 ← b1·x − a1·y + s2;   s2 ← b2·x − a2·y
//! ```
//!
//! The bilinear transform substitutes `s = K·(1 − z⁻¹)/(1 + z⁻¹)` with `K = 2/T`, or,
//! prewarped at ω_p, `K = ω_p / tan(ω_p·T/2)` so that the discrete and continuous
//! responses agree exactly at ω_p. Nothing here allocates after construction except
//! [`Cascade::new`], which takes its sections by value once.
//!
//! - this module: the errors, the transform ([`Tustin`]) and which band a section passes;
//! - [`sections`]: first- and second-order sections, either as one [`Section`], and a
//!   [`Cascade`] of them;
//! - [`rate_limiter`]: the [`RateLimiter`];
//! - [`integrators`]: the trapezoidal [`Integrator`] and [`DoubleIntegrator`].

pub mod integrators;
pub mod rate_limiter;
pub mod sections;

pub use integrators::{DoubleIntegrator, Integrator};
pub use rate_limiter::RateLimiter;
pub use sections::{Cascade, FirstOrder, SecondOrder, Section};

/// A filter that could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The step is not a finite positive number of seconds.
    #[error("filter step {step_s} s is not a finite number greater than 0")]
    InvalidStep {
        /// The step, s.
        step_s: f64,
    },
    /// A continuous parameter is out of its range.
    #[error("filter parameter {name} = {value} is not allowed: expected {allowed}")]
    InvalidParameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The prewarp frequency is at or above the Nyquist frequency π/T.
    #[error("prewarp frequency {prewarp_rad_s} rad/s is not below the Nyquist frequency {nyquist_rad_s} rad/s")]
    PrewarpAboveNyquist {
        /// The prewarp frequency, rad/s.
        prewarp_rad_s: f64,
        /// π/T, rad/s.
        nyquist_rad_s: f64,
    },
    /// The leading denominator coefficient (after the transform) is zero or not finite.
    #[error("the filter's denominator is degenerate (leading coefficient {leading})")]
    DegenerateDenominator {
        /// The leading coefficient found.
        leading: f64,
    },
}

fn require_step(step_s: f64) -> Result<(), FilterError> {
    if step_s.is_finite() && step_s > 0.0 {
        Ok(())
    } else {
        Err(FilterError::InvalidStep { step_s })
    }
}

fn require_positive(name: &'static str, value: f64) -> Result<(), FilterError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FilterError::InvalidParameter {
            name,
            value,
            allowed: "a finite number greater than 0",
        })
    }
}

fn require_finite(name: &'static str, values: &[f64]) -> Result<(), FilterError> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(value) => Err(FilterError::InvalidParameter {
            name,
            value: *value,
            allowed: "finite coefficients",
        }),
    }
}

/// The bilinear (Tustin) substitution `s = K·(1 − z⁻¹)/(1 + z⁻¹)` at a step T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tustin {
    step_s: f64,
    k_per_s: f64,
}

impl Tustin {
    /// Plain Tustin, `K = 2/T`. `step_s`: the sample period T, s, > 0.
    pub fn new(step_s: f64) -> Result<Self, FilterError> {
        require_step(step_s)?;
        Ok(Self {
            step_s,
            k_per_s: 2.0 / step_s,
        })
    }

    /// Tustin prewarped at `prewarp_rad_s` (0 < ω_p < π/T): `K = ω_p / tan(ω_p·T/2)`, so
    /// the discrete response at ω_p equals the continuous one at ω_p.
    pub fn prewarped(step_s: f64, prewarp_rad_s: f64) -> Result<Self, FilterError> {
        require_step(step_s)?;
        require_positive("prewarp_rad_s", prewarp_rad_s)?;
        let nyquist_rad_s = std::f64::consts::PI / step_s;
        if prewarp_rad_s >= nyquist_rad_s {
            return Err(FilterError::PrewarpAboveNyquist {
                prewarp_rad_s,
                nyquist_rad_s,
            });
        }
        Ok(Self {
            step_s,
            k_per_s: prewarp_rad_s / (0.5 * prewarp_rad_s * step_s).tan(),
        })
    }

    /// The sample period T, s.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The substitution constant K, 1/s.
    pub fn k_per_s(&self) -> f64 {
        self.k_per_s
    }
}

/// Which band a standard section passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// Passes DC (gain 1), blocks high frequencies.
    LowPass,
    /// Blocks DC, passes high frequencies (gain 1).
    HighPass,
}

/// |H(e^{jωT})| of `(Σ b_i z⁻ⁱ)/(Σ a_i z⁻ⁱ)`.
fn gain_of(b: &[f64], a: &[f64], omega_rad_s: f64, step_s: f64) -> f64 {
    let phase = omega_rad_s * step_s;
    let eval = |c: &[f64]| {
        c.iter()
            .enumerate()
            .fold((0.0_f64, 0.0_f64), |(re, im), (i, coefficient)| {
                // The index is at most 2, exactly representable.
                let angle = -(i as f64) * phase;
                (
                    re + coefficient * angle.cos(),
                    im + coefficient * angle.sin(),
                )
            })
    };
    let (num_re, num_im) = eval(b);
    let (den_re, den_im) = eval(a);
    num_re.hypot(num_im) / den_re.hypot(den_im)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
