//! # EFDS motion cueing
//!
//! The pure core of the `mca` stage: [`Mca`] turns the vehicle's motion at the driver's
//! head ([`VehicleMotion`]) into the wanted pose of the 3-DOF platform (roll, pitch,
//! heave) every tick, by the classical washout of docs/models.md §6 with the parameters of
//! `[mca]` ([`McaParams`]). The filters are the continuous ones of the config, discretised
//! by the bilinear transform at the tick period ([`filters`]).
//!
//! Per angle axis (roll from f_y and p, pitch from −f_x and q):
//!
//! ```text
//! tilt   = ratelimit( cap_tilt( asin( clamp( LP(scale·f)/g, ±tilt_max_specific_force_g ) ) ) )
//! onset  = ∫ HP(rate_scale · body rate) dt
//! hf     = LP1_s( ratelimit( HP2(hf_scale·f)/g ) )             (MCA 2 only)
//! angle  = cap_tilt( tilt + onset + hf )
//! ```
//!
//! and heave = cap_heave( ∬ washout( HP2( heave_scale·(f_z − g) ) ) ).
//!
//! Signs (docs/models.md §0): a platform standing still, tilted by (φ, θ), makes the driver
//! feel `f = g·(−sin θ, sin φ·cos θ, cos φ·cos θ)`. Braking (f_x < 0) must be felt as
//! f_x < 0, so pitch = asin(−f_x/g) > 0 (nose down); a left turn (f_y > 0) must be felt as
//! f_y > 0, so roll = asin(f_y/g) > 0 (right side down). Body rates p, q map to roll and
//! pitch rates with the same sign.
//!
//! Output rates are the time derivatives of the output: the slope of each rate limiter
//! over the last tick, plus the integrator inputs (the exact derivatives of the
//! trapezoidal integrals at the sample). An axis held at its cap reports rate 0.

pub mod filters;
pub mod mpc;
pub mod vestibular;

use efds_config::mca::McaAlgorithm;
use efds_config::{ConfigError, McaParams};
use shared_types::{mca_flags, PlatformPose, Pose6, PoseRate6, VehicleMotion, GRAVITY_M_S2};

use filters::{
    Cascade, DoubleIntegrator, FilterError, FirstOrder, Integrator, Pass, RateLimiter, SecondOrder,
    Section, Tustin,
};

/// Why an [`Mca`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum McaError {
    /// A parameter of `[mca]` is out of range (the message names the key).
    #[error("invalid motion-cueing parameters: {0}")]
    Params(#[from] ConfigError),
    /// The tick period is not usable.
    #[error("tick period {tick_period_s} s is not a finite number greater than 0 and at most 1")]
    TickPeriod {
        /// The period given, s.
        tick_period_s: f64,
    },
    /// The model-predictive tilt could not be set up (`[mca.mpc]`).
    #[error("cannot set up the model-predictive tilt ([mca.mpc]): {0}")]
    Predictive(#[from] mpc::MpcError),
    /// A filter could not be built from its parameters.
    #[error("cannot build the {channel} filter: {source}")]
    Filter {
        /// Which channel.
        channel: &'static str,
        /// Why.
        #[source]
        source: FilterError,
    },
}

fn filter_error(channel: &'static str) -> impl FnOnce(FilterError) -> McaError {
    move |source| McaError::Filter { channel, source }
}

/// MCA 2's coupling of the high-passed specific force into an angle.
#[derive(Debug, Clone)]
struct HighFrequencyCoupling {
    scale: f64,
    high_pass: SecondOrder,
    limiter: RateLimiter,
    /// Smooths the rate-limited angle: its rate is continuous, its acceleration bounded
    /// by ω_s·2·(rate limit), so the strokes' acceleration stays within the watchdog's.
    smoothing: FirstOrder,
    last_angle_rad: f64,
    inverse_step_per_s: f64,
}

/// One angle axis (roll or pitch): tilt coordination, onset cue and, for MCA 2, the
/// high-frequency coupling.
#[derive(Debug, Clone)]
struct AngleAxis {
    tilt_scale: f64,
    tilt_low_pass: Section,
    tilt_limiter: RateLimiter,
    rate_scale: f64,
    rate_high_pass: Section,
    onset_integrator: Integrator,
    high_frequency: Option<HighFrequencyCoupling>,
    max_argument: f64,
    max_tilt_rad: f64,
}

/// What an axis produced this tick.
#[derive(Debug, Clone, Copy, Default)]
struct AxisOutput {
    angle_rad: f64,
    rate_rad_s: f64,
    tilt_rad: f64,
}

impl AngleAxis {
    /// `along_m_s2`: the specific force whose sign the tilt must reproduce (f_y for roll,
    /// −f_x for pitch); `body_rate_rad_s`: p for roll, q for pitch.
    #[inline]
    fn step(&mut self, along_m_s2: f64, body_rate_rad_s: f64, flags: &mut u32) -> AxisOutput {
        let filtered_m_s2 = self.tilt_low_pass.step(self.tilt_scale * along_m_s2);
        let argument = filtered_m_s2 / GRAVITY_M_S2;
        let clamped = argument.clamp(-self.max_argument, self.max_argument);
        if clamped != argument {
            *flags |= mca_flags::ASIN_SATURATED;
        }
        let target_rad = clamped.asin();
        let capped_rad = target_rad.clamp(-self.max_tilt_rad, self.max_tilt_rad);
        if capped_rad != target_rad {
            *flags |= mca_flags::TILT_CAPPED;
        }
        let tilt_rad = self.tilt_limiter.step(capped_rad);
        if self.tilt_limiter.is_limited() {
            *flags |= mca_flags::TILT_RATE_LIMITED;
        }

        let onset_rate_rad_s = self.rate_high_pass.step(self.rate_scale * body_rate_rad_s);
        let onset_rad = self.onset_integrator.step(onset_rate_rad_s);

        let (coupled_rad, coupled_rate_rad_s) = match &mut self.high_frequency {
            Some(coupling) => {
                let high_passed_m_s2 = coupling.high_pass.step(coupling.scale * along_m_s2);
                // Small-angle coupling: the onset of a specific force felt as a tilt.
                let limited_rad = coupling.limiter.step(high_passed_m_s2 / GRAVITY_M_S2);
                if coupling.limiter.is_limited() {
                    *flags |= mca_flags::TILT_RATE_LIMITED;
                }
                let angle_rad = coupling.smoothing.step(limited_rad);
                let rate_rad_s =
                    (angle_rad - coupling.last_angle_rad) * coupling.inverse_step_per_s;
                coupling.last_angle_rad = angle_rad;
                (angle_rad, rate_rad_s)
            }
            None => (0.0, 0.0),
        };

        let angle_rad = tilt_rad + onset_rad + coupled_rad;
        let rate_rad_s = self.tilt_limiter.rate_per_s() + onset_rate_rad_s + coupled_rate_rad_s;
        if angle_rad.abs() > self.max_tilt_rad {
            *flags |= mca_flags::TILT_CAPPED;
            AxisOutput {
                angle_rad: angle_rad.clamp(-self.max_tilt_rad, self.max_tilt_rad),
                rate_rad_s: 0.0,
                tilt_rad,
            }
        } else {
            AxisOutput {
                angle_rad,
                rate_rad_s,
                tilt_rad,
            }
        }
    }

    fn reset(&mut self) {
        self.tilt_low_pass.reset();
        self.tilt_limiter.reset();
        self.rate_high_pass.reset();
        self.onset_integrator.reset();
        if let Some(coupling) = &mut self.high_frequency {
            coupling.high_pass.reset();
            coupling.limiter.reset();
            coupling.smoothing.reset();
            coupling.last_angle_rad = 0.0;
        }
    }
}

/// The heave channel.
#[derive(Debug, Clone)]
struct HeaveAxis {
    scale: f64,
    high_pass: Cascade,
    integrator: DoubleIntegrator,
    limit_m: f64,
}

impl HeaveAxis {
    /// `vertical_m_s2`: f_z − g. Returns (heave, heave rate).
    #[inline]
    fn step(&mut self, vertical_m_s2: f64, flags: &mut u32) -> (f64, f64) {
        let washed_out_m_s2 = self.high_pass.step(self.scale * vertical_m_s2);
        let heave_m = self.integrator.step(washed_out_m_s2);
        if heave_m.abs() > self.limit_m {
            *flags |= mca_flags::HEAVE_LIMITED;
            (heave_m.clamp(-self.limit_m, self.limit_m), 0.0)
        } else {
            (heave_m, self.integrator.velocity())
        }
    }

    fn reset(&mut self) {
        self.high_pass.reset();
        self.integrator.reset();
    }
}

/// The motion-cueing core: one [`VehicleMotion`] in, one [`PlatformPose`] out per tick.
#[derive(Debug, Clone)]
pub struct Mca {
    algorithm: McaAlgorithm,
    tick_period_s: f64,
    roll: AngleAxis,
    pitch: AngleAxis,
    heave: HeaveAxis,
    /// `algorithm = "mpc"`: the predictive tilt in place of roll's and pitch's washout.
    predictive: Option<mpc::PredictiveTilt>,
    last_pose: PlatformPose,
    non_finite_inputs: u64,
}

impl Mca {
    /// Build the filters of `params` discretised at `tick_period_s` (s, in (0, 1]).
    /// Validates `params` first; every error names what is wrong.
    pub fn new(params: &McaParams, tick_period_s: f64) -> Result<Self, McaError> {
        params.validate()?;
        if !(tick_period_s.is_finite() && tick_period_s > 0.0 && tick_period_s <= 1.0) {
            return Err(McaError::TickPeriod { tick_period_s });
        }
        let tustin = Tustin::new(tick_period_s).map_err(filter_error("tick"))?;
        let max_tilt_rad = params.max_tilt_rad();
        let mca2 = params.algorithm == McaAlgorithm::Mca2;
        let coupling = |scale: f64,
                        omega_rad_s: f64,
                        damping: f64,
                        channel: &'static str|
         -> Result<Option<HighFrequencyCoupling>, McaError> {
            if !mca2 {
                return Ok(None);
            }
            Ok(Some(HighFrequencyCoupling {
                scale,
                high_pass: SecondOrder::new(Pass::HighPass, omega_rad_s, damping, tustin)
                    .map_err(filter_error(channel))?,
                limiter: RateLimiter::new(params.hf_rate_limit_deg_s.to_radians(), tick_period_s)
                    .map_err(filter_error(channel))?,
                smoothing: FirstOrder::new(Pass::LowPass, params.hf_smoothing_omega_rad_s, tustin)
                    .map_err(filter_error(channel))?,
                last_angle_rad: 0.0,
                inverse_step_per_s: 1.0 / tick_period_s,
            }))
        };

        let roll = AngleAxis {
            tilt_scale: params.tilt_lateral_scale,
            tilt_low_pass: Section::standard(
                Pass::LowPass,
                params.tilt_lateral_lp_order,
                params.tilt_lateral_lp_omega_rad_s,
                params.tilt_lateral_lp_damping,
                tustin,
            )
            .map_err(filter_error("lateral tilt low-pass"))?,
            tilt_limiter: RateLimiter::new(
                params.tilt_roll_rate_limit_deg_s.to_radians(),
                tick_period_s,
            )
            .map_err(filter_error("roll tilt rate limiter"))?,
            rate_scale: params.roll_rate_scale,
            rate_high_pass: Section::standard(
                Pass::HighPass,
                params.roll_rate_hp_order,
                params.roll_rate_hp_omega_rad_s,
                params.roll_rate_hp_damping,
                tustin,
            )
            .map_err(filter_error("roll-rate high-pass"))?,
            onset_integrator: Integrator::new(tick_period_s)
                .map_err(filter_error("roll onset integrator"))?,
            high_frequency: coupling(
                params.hf_lateral_scale,
                params.hf_lateral_hp_omega_rad_s,
                params.hf_lateral_hp_damping,
                "lateral high-frequency high-pass",
            )?,
            max_argument: params.tilt_max_specific_force_g,
            max_tilt_rad,
        };
        let pitch = AngleAxis {
            tilt_scale: params.tilt_longitudinal_scale,
            tilt_low_pass: Section::standard(
                Pass::LowPass,
                params.tilt_longitudinal_lp_order,
                params.tilt_longitudinal_lp_omega_rad_s,
                params.tilt_longitudinal_lp_damping,
                tustin,
            )
            .map_err(filter_error("longitudinal tilt low-pass"))?,
            tilt_limiter: RateLimiter::new(
                params.tilt_pitch_rate_limit_deg_s.to_radians(),
                tick_period_s,
            )
            .map_err(filter_error("pitch tilt rate limiter"))?,
            rate_scale: params.pitch_rate_scale,
            rate_high_pass: Section::standard(
                Pass::HighPass,
                params.pitch_rate_hp_order,
                params.pitch_rate_hp_omega_rad_s,
                params.pitch_rate_hp_damping,
                tustin,
            )
            .map_err(filter_error("pitch-rate high-pass"))?,
            onset_integrator: Integrator::new(tick_period_s)
                .map_err(filter_error("pitch onset integrator"))?,
            high_frequency: coupling(
                params.hf_longitudinal_scale,
                params.hf_longitudinal_hp_omega_rad_s,
                params.hf_longitudinal_hp_damping,
                "longitudinal high-frequency high-pass",
            )?,
            max_argument: params.tilt_max_specific_force_g,
            max_tilt_rad,
        };
        let heave = HeaveAxis {
            scale: params.heave_scale,
            high_pass: Cascade::new(vec![
                Section::Second(
                    SecondOrder::new(
                        Pass::HighPass,
                        params.heave_hp_omega_rad_s,
                        params.heave_hp_damping,
                        tustin,
                    )
                    .map_err(filter_error("heave high-pass"))?,
                ),
                Section::standard(
                    Pass::HighPass,
                    1,
                    params.heave_washout_omega_rad_s,
                    1.0,
                    tustin,
                )
                .map_err(filter_error("heave washout"))?,
            ]),
            integrator: DoubleIntegrator::new(tick_period_s)
                .map_err(filter_error("heave integrator"))?,
            limit_m: params.heave_limit_m,
        };
        let predictive = if params.algorithm == McaAlgorithm::Mpc {
            let m = &params.mpc;
            let roll_settings = mpc::MpcSettings {
                step_s: f64::from(m.step_ms) * 1e-3,
                horizon: m.horizon_steps as usize,
                weight_specific_force: m.weight_lateral_specific_force,
                weight_angular_velocity: m.weight_angular_velocity,
                weight_tilt: m.weight_tilt,
                weight_tilt_rate: m.weight_tilt_rate,
                weight_acceleration: m.weight_tilt_acceleration,
                max_tilt_rad: (params.max_tilt_deg - m.tilt_margin_deg)
                    .max(0.0)
                    .to_radians(),
                max_tilt_rate_rad_s: params.tilt_roll_rate_limit_deg_s.to_radians(),
                max_tilt_acceleration_rad_s2: m.max_tilt_acceleration_deg_s2.to_radians(),
            };
            let pitch_settings = mpc::MpcSettings {
                weight_specific_force: m.weight_longitudinal_specific_force,
                max_tilt_rate_rad_s: params.tilt_pitch_rate_limit_deg_s.to_radians(),
                ..roll_settings
            };
            Some(mpc::PredictiveTilt::new(
                [roll_settings, pitch_settings],
                tick_period_s,
            )?)
        } else {
            None
        };
        Ok(Self {
            algorithm: params.algorithm,
            tick_period_s,
            roll,
            pitch,
            heave,
            predictive,
            last_pose: PlatformPose::default(),
            non_finite_inputs: 0,
        })
    }

    /// One tick. The returned pose's `header` is left default (the shell fills it).
    ///
    /// A sample whose specific force or roll/pitch rate is not finite does not enter the
    /// filters (it would poison them for good): the previous pose is held with zero rates
    /// and the sample is counted in [`Mca::non_finite_inputs`].
    pub fn step(&mut self, motion: &VehicleMotion) -> PlatformPose {
        let [f_x, f_y, f_z] = motion.specific_force_head_m_s2;
        let [p, q, _] = motion.angular_velocity_rad_s;
        if ![f_x, f_y, f_z, p, q].iter().all(|v| v.is_finite()) {
            self.non_finite_inputs = self.non_finite_inputs.saturating_add(1);
            return PlatformPose {
                rate: PoseRate6::default(),
                limit_flags: 0,
                ..self.last_pose
            };
        }
        let mut flags = 0;
        let (roll, pitch) = match self.predictive.as_mut() {
            Some(predictive) => {
                let [roll, pitch] = predictive.step(f_x, f_y, p, q);
                let axis = |[angle_rad, rate_rad_s]: [f64; 2]| AxisOutput {
                    angle_rad,
                    rate_rad_s,
                    tilt_rad: angle_rad,
                };
                (axis(roll), axis(pitch))
            }
            None => (
                self.roll.step(f_y, p, &mut flags),
                self.pitch.step(-f_x, q, &mut flags),
            ),
        };
        let (heave_m, heave_rate_m_s) = self.heave.step(f_z - GRAVITY_M_S2, &mut flags);
        let pose = PlatformPose {
            pose: Pose6 {
                heave_m,
                roll_rad: roll.angle_rad,
                pitch_rad: pitch.angle_rad,
                ..Pose6::default()
            },
            rate: PoseRate6 {
                heave_m_s: heave_rate_m_s,
                roll_rad_s: roll.rate_rad_s,
                pitch_rad_s: pitch.rate_rad_s,
                ..PoseRate6::default()
            },
            tilt_coordination_rad: [roll.tilt_rad, pitch.tilt_rad],
            limit_flags: flags,
            ..PlatformPose::default()
        };
        self.last_pose = pose;
        pose
    }

    /// Back to the neutral pose with every filter at rest.
    pub fn reset(&mut self) {
        self.roll.reset();
        self.pitch.reset();
        self.heave.reset();
        if let Some(predictive) = self.predictive.as_mut() {
            predictive.reset();
        }
        self.last_pose = PlatformPose::default();
    }

    /// The algorithm running.
    pub fn algorithm(&self) -> McaAlgorithm {
        self.algorithm
    }

    /// The tick period the filters were discretised at, s.
    pub fn tick_period_s(&self) -> f64 {
        self.tick_period_s
    }

    /// `algorithm = "mpc"`: the plans made and those that failed (and stopped the tilt
    /// rate instead), both axes; `None` for the washout algorithms.
    pub fn predictive_counts(&self) -> Option<(u64, u64)> {
        self.predictive
            .as_ref()
            .map(|p| (p.solves(), p.fallbacks()))
    }

    /// Samples refused so far because of a non-finite input (not cleared by `reset`).
    pub fn non_finite_inputs(&self) -> u64 {
        self.non_finite_inputs
    }
}

#[cfg(test)]
mod tests;
