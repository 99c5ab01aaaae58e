//! `[mca]`: the motion-cueing algorithm (docs/models.md §5, §6).
//!
//! Every gain, corner frequency, damping ratio, scale and limit of the classical
//! washout of the 3-DOF rig (roll, pitch, heave) is a continuous-time parameter here;
//! the MCA discretises the filters itself by the bilinear (Tustin) transform at the
//! tick period.
//!
//! Two parameter sets are documented:
//!
//! - [`McaParams::default`] (what `config/default.toml` holds), chosen for this rig
//!   with `mca-design` (tools/mca-design: the gains and the heave corner by simulated
//!   worst-case step responses; it prints exactly these values for the default rig):
//!   the second-order filters of the dissertation's Table 3.18 (k_f, ω_n, ζ) for the
//!   tilt-coordination low-passes and the roll/pitch-rate high-passes; a heave channel
//!   of our own (Table 3.18's vertical filter, ω_n = 0.72 rad/s, would need about 0.9 m
//!   of heave for a 0.5 g vertical step, the rig has ±0.175 m of stroke shared with
//!   roll and pitch), sized so that a 0.5 g vertical step peaks at about 25 mm inside
//!   the 30 mm heave limit.
//! - [`McaParams::dissertation`], the discrete filters printed as eq. 3.83–3.89 read back
//!   into their continuous parameters (docs/models.md §6): first-order tilt low-passes
//!   ω = 1/0.7 rad/s (longitudinal) and 0.2 rad/s (lateral), a first-order pitch-rate
//!   high-pass ω = 2/0.3 rad/s, second-order high-passes ω = 1 rad/s, ζ = 1 for the
//!   accelerations (MCA 2). Where the print is garbled (roll rate eq. 3.88, vertical
//!   eq. 3.89) the legible part is used, see the function's doc.
//!
//! The signal flow (MCA 1, Fig. 3.58): the longitudinal and lateral specific force are
//! scaled and low-passed, turned into tilt angles by `asin(f/g)` (argument capped at
//! `tilt_max_specific_force_g`, angle capped at `max_tilt_deg`), and rate-limited to the
//! perception thresholds; the vehicle roll and pitch rates are scaled, high-passed and
//! integrated into onset angles added to the tilt; the vertical specific force minus g is
//! scaled, high-passed (second order), washed out (first-order high-pass) and integrated
//! twice into heave, limited to `heave_limit_m`. MCA 2 (Fig. 3.59) adds the high-passed
//! longitudinal and lateral specific force to pitch and roll as `f_hp/g` radians.

use serde::Deserialize;

use crate::section::config_section;
use crate::ConfigError;

/// Which classical motion-cueing algorithm runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum McaAlgorithm {
    /// MCA 1 (Fig. 3.58): tilt coordination + high-passed roll/pitch rates + heave.
    Mca1,
    /// MCA 2 (Fig. 3.59): MCA 1 plus the high-frequency longitudinal and lateral specific
    /// force coupled into pitch and roll.
    Mca2,
    /// Model-predictive tilt (`[mca.mpc]`) with MCA 1's heave: offline only (replay) until
    /// the solver has a thread of its own; the live stage refuses it.
    Mpc,
}

impl McaAlgorithm {
    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            McaAlgorithm::Mca1 => "mca1",
            McaAlgorithm::Mca2 => "mca2",
            McaAlgorithm::Mpc => "mpc",
        }
    }
}

/// The largest corner frequency a filter key takes, rad/s.
const MAX_OMEGA_RAD_S: f64 = 1000.0;
/// The largest damping ratio a filter key takes.
const MAX_DAMPING: f64 = 10.0;
/// The largest scale (gain before a filter) a key takes.
const MAX_SCALE: f64 = 2.0;

config_section! {
/// `[mca]`. Filter orders are 1 or 2; a first-order section ignores its `_damping`.
/// Scales are dimensionless gains applied before the filter of their channel.
pub struct McaParams in "mca" |s| {
    /// `"mca1"`, `"mca2"` or `"mpc"` (replay only, for now).
    algorithm: McaAlgorithm = McaAlgorithm::Mca1;
    // Table 3.18, longitudinal acceleration: k_f 0.2, ω_n 0.54, ζ 1.
    /// Gain on the longitudinal specific force f_x before its tilt low-pass.
    tilt_longitudinal_scale: f64 = 0.2, in_range(0.0, MAX_SCALE);
    /// Order (1 or 2) of the longitudinal tilt low-pass.
    tilt_longitudinal_lp_order: u32 = 2, int(1, 2);
    /// Corner (natural) frequency of the longitudinal tilt low-pass, rad/s.
    tilt_longitudinal_lp_omega_rad_s: f64 = 0.54, above(0.0, MAX_OMEGA_RAD_S);
    /// Damping ratio of the longitudinal tilt low-pass (order 2 only).
    tilt_longitudinal_lp_damping: f64 = 1.0, above(0.0, MAX_DAMPING);
    // Table 3.18, lateral acceleration: ω_n 0.63, ζ 1.5; k_f 0.2 (printed 0.25) by
    // `mca-design`: the largest gain that keeps a 0.5 g step inside ±7° uncapped.
    /// Gain on the lateral specific force f_y before its tilt low-pass.
    tilt_lateral_scale: f64 = 0.2, in_range(0.0, MAX_SCALE);
    /// Order (1 or 2) of the lateral tilt low-pass.
    tilt_lateral_lp_order: u32 = 2, int(1, 2);
    /// Corner (natural) frequency of the lateral tilt low-pass, rad/s.
    tilt_lateral_lp_omega_rad_s: f64 = 0.63, above(0.0, MAX_OMEGA_RAD_S);
    /// Damping ratio of the lateral tilt low-pass (order 2 only).
    tilt_lateral_lp_damping: f64 = 1.5, above(0.0, MAX_DAMPING);
    /// Cap on the `asin` argument of the tilt coordination, in g (the 0.5 g rule of
    /// ch. 3.3.2 against the Aubert effect).
    tilt_max_specific_force_g: f64 = 0.5, above(0.0, 0.5);
    /// Rate limit of the roll tilt, °/s (roll perception threshold, Table 3.17: 3 °/s).
    tilt_roll_rate_limit_deg_s: f64 = 3.0, above(0.0, 30.0);
    /// Rate limit of the pitch tilt, °/s (pitch perception threshold, Table 3.17: 3.6 °/s).
    tilt_pitch_rate_limit_deg_s: f64 = 3.6, above(0.0, 30.0);
    /// Cap on the tilt and on the total roll and pitch the MCA outputs, ° (the rig: ±7°).
    // 30°: beyond it the subjective vertical is distorted (ch. 3.3.2).
    max_tilt_deg: f64 = 7.0, above(0.0, 30.0);
    // Table 3.18, roll angle: k_f 0.2, ω_n 0.6, ζ 1.
    /// Gain on the vehicle roll rate p before its high-pass.
    roll_rate_scale: f64 = 0.2, in_range(0.0, MAX_SCALE);
    /// Order (1 or 2) of the roll-rate high-pass. Order 2 washes a sustained rate out to
    /// zero angle; order 1 leaves `scale·p/ω` behind.
    roll_rate_hp_order: u32 = 2, int(1, 2);
    /// Corner (natural) frequency of the roll-rate high-pass, rad/s.
    roll_rate_hp_omega_rad_s: f64 = 0.6, above(0.0, MAX_OMEGA_RAD_S);
    /// Damping ratio of the roll-rate high-pass (order 2 only).
    roll_rate_hp_damping: f64 = 1.0, above(0.0, MAX_DAMPING);
    // Table 3.18, pitch angle: k_f 0.2, ω_n 1, ζ 1.91.
    /// Gain on the vehicle pitch rate q before its high-pass.
    pitch_rate_scale: f64 = 0.2, in_range(0.0, MAX_SCALE);
    /// Order (1 or 2) of the pitch-rate high-pass.
    pitch_rate_hp_order: u32 = 2, int(1, 2);
    /// Corner (natural) frequency of the pitch-rate high-pass, rad/s.
    pitch_rate_hp_omega_rad_s: f64 = 1.0, above(0.0, MAX_OMEGA_RAD_S);
    /// Damping ratio of the pitch-rate high-pass (order 2 only).
    pitch_rate_hp_damping: f64 = 1.91, above(0.0, MAX_DAMPING);
    // k_f and ζ from Table 3.18's vertical acceleration (0.3, 1.1); ω_n and the
    // washout ours, for the heave workspace.
    /// Gain on the vertical specific force minus g before the heave high-pass.
    heave_scale: f64 = 0.3, in_range(0.0, MAX_SCALE);
    /// Natural frequency of the second-order heave high-pass, rad/s.
    heave_hp_omega_rad_s: f64 = 5.0, above(0.0, MAX_OMEGA_RAD_S);
    /// Damping ratio of the second-order heave high-pass.
    heave_hp_damping: f64 = 1.1, above(0.0, MAX_DAMPING);
    /// Corner frequency of the first-order washout after the heave high-pass, rad/s; it
    /// makes the doubly integrated heave return to zero under a sustained acceleration.
    heave_washout_omega_rad_s: f64 = 2.0, above(0.0, MAX_OMEGA_RAD_S);
    /// Heave limit about neutral, m (the rest of the ±0.175 m stroke is left for ±7° of
    /// roll and pitch: 1.1 m × sin 7° ≈ 0.134 m at the front actuators).
    heave_limit_m: f64 = 0.03, above(0.0, 1.0);
    // eq. 3.83 / 3.86: second-order high-pass ω = 1 rad/s, ζ = 1; the gains by
    // `mca-design` (a 0.5 g step and a 0.7 g, 0.4 Hz weave stay inside ±7°).
    /// MCA 2: gain of the high-passed longitudinal specific force coupled into pitch.
    hf_longitudinal_scale: f64 = 0.15, in_range(0.0, MAX_SCALE);
    /// MCA 2: natural frequency of the second-order longitudinal high-pass, rad/s.
    hf_longitudinal_hp_omega_rad_s: f64 = 1.0, above(0.0, MAX_OMEGA_RAD_S);
    /// MCA 2: damping ratio of the second-order longitudinal high-pass.
    hf_longitudinal_hp_damping: f64 = 1.0, above(0.0, MAX_DAMPING);
    /// MCA 2: gain of the high-passed lateral specific force coupled into roll.
    hf_lateral_scale: f64 = 0.2, in_range(0.0, MAX_SCALE);
    /// MCA 2: natural frequency of the second-order lateral high-pass, rad/s.
    hf_lateral_hp_omega_rad_s: f64 = 1.0, above(0.0, MAX_OMEGA_RAD_S);
    /// MCA 2: damping ratio of the second-order lateral high-pass.
    hf_lateral_hp_damping: f64 = 1.0, above(0.0, MAX_DAMPING);
    /// MCA 2: rate limit of the coupled high-frequency angle, °/s (below the watchdog's
    /// 30 °/s rate limit, so that an acceleration step does not make the platform jump).
    hf_rate_limit_deg_s: f64 = 15.0, above(0.0, 90.0);
    /// MCA 2: corner of the first-order low-pass after the coupled angle's rate limiter,
    /// rad/s. A sampled input reaches the high-pass as steps, which it passes as steps;
    /// the rate limiter turns them into ramps whose corners are jumps of angular rate
    /// (unbounded stroke acceleration, refused by the watchdog); this low-pass bounds the
    /// angular acceleration by ω_s·2·`hf_rate_limit_deg_s`.
    hf_smoothing_omega_rad_s: f64 = 10.0, above(0.0, MAX_OMEGA_RAD_S);
    /// `[mca.mpc]`: the model-predictive tilt (`algorithm = "mpc"`).
    mpc: MpcParams = MpcParams::default();
}
}

config_section! {
/// `[mca.mpc]`: the model-predictive tilt (services/mca/src/mpc.rs, docs/motion-cueing.md).
/// The tilt and tilt-rate limits are `[mca]`'s `max_tilt_deg` and
/// `tilt_roll_rate_limit_deg_s` / `tilt_pitch_rate_limit_deg_s`.
pub struct MpcParams in "mca.mpc" |s| {
    /// Step of the plan, ms (a whole number of ticks).
    step_ms: u32 = 20, int(1, 100);
    /// Steps in the horizon.
    horizon_steps: u32 = 50, int(2, 200);
    /// Weight on the perceived longitudinal specific-force difference, 1/(m/s²)².
    weight_longitudinal_specific_force: f64 = 1.0, in_range(0.0, 1e6);
    /// Weight on the perceived lateral specific-force difference, 1/(m/s²)² (drivers notice
    /// it most).
    weight_lateral_specific_force: f64 = 2.0, in_range(0.0, 1e6);
    /// Weight on the perceived roll- and pitch-rate differences, 1/(rad/s)².
    weight_angular_velocity: f64 = 10.0, in_range(0.0, 1e6);
    /// Pull of the tilt back to neutral, 1/rad².
    weight_tilt: f64 = 0.5, in_range(0.0, 1e6);
    /// Weight on the tilt rate, 1/(rad/s)².
    weight_tilt_rate: f64 = 0.0, in_range(0.0, 1e6);
    /// Effort: weight on the tilt acceleration, 1/(rad/s²)².
    weight_tilt_acceleration: f64 = 0.01, above(0.0, 1e6);
    /// Largest tilt acceleration, °/s².
    max_tilt_acceleration_deg_s2: f64 = 30.0, above(0.0, 1000.0);
    /// The plan keeps this far inside `max_tilt_deg`, °: it holds a sustained tilt at its
    /// limit, where the watchdog's own tilt limit (usually the same) must never clip it.
    tilt_margin_deg: f64 = 0.2, in_range(0.0, 5.0);
}
}

impl McaParams {
    /// The dissertation's printed discrete filters (eq. 3.83–3.89 at T = 1 ms) as
    /// continuous parameters, with Table 3.18's gains k_f as the scales:
    ///
    /// - tilt low-passes: first order, ω = 1/0.7 rad/s longitudinal (eq. 3.84), 0.2 rad/s
    ///   lateral (eq. 3.87);
    /// - pitch-rate high-pass: first order, ω = 2/0.3 rad/s (eq. 3.85); a sustained pitch
    ///   rate then leaves `0.2·q/ω` of pitch behind (real pitch rates are not sustained);
    /// - roll-rate high-pass (eq. 3.88, garbled): its legible numerator is that of the
    ///   second-order high-pass ω = 1 rad/s, ζ = 1 of eq. 3.83, taken whole;
    /// - heave high-pass (eq. 3.89, garbled): its legible poles z = 0.9934 and 0.9986 are
    ///   s = −2/0.3 and −1/0.7, taken as the second-order high-pass with those poles
    ///   (ω_n = √(2/0.3 · 1/0.7), ζ = (2/0.3 + 1/0.7)/(2ω_n)); the washout (not printed) and
    ///   the limits are the defaults';
    /// - MCA 2 high-passes: second order, ω = 1 rad/s, ζ = 1 (eq. 3.83, 3.86).
    pub fn dissertation() -> Self {
        let pitch_rate_corner_rad_s: f64 = 2.0 / 0.3;
        let longitudinal_corner_rad_s = 1.0 / 0.7;
        let heave_omega_rad_s = (pitch_rate_corner_rad_s * longitudinal_corner_rad_s).sqrt();
        Self {
            tilt_longitudinal_lp_order: 1,
            tilt_longitudinal_lp_omega_rad_s: longitudinal_corner_rad_s,
            tilt_lateral_lp_order: 1,
            tilt_lateral_lp_omega_rad_s: 0.2,
            roll_rate_hp_order: 2,
            roll_rate_hp_omega_rad_s: 1.0,
            roll_rate_hp_damping: 1.0,
            pitch_rate_hp_order: 1,
            pitch_rate_hp_omega_rad_s: pitch_rate_corner_rad_s,
            heave_hp_omega_rad_s: heave_omega_rad_s,
            heave_hp_damping: (pitch_rate_corner_rad_s + longitudinal_corner_rad_s)
                / (2.0 * heave_omega_rad_s),
            ..Self::default()
        }
    }

    /// The tilt cap in radians.
    pub fn max_tilt_rad(&self) -> f64 {
        self.max_tilt_deg.to_radians()
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        self.mpc.check_keys()?;
        Ok(())
    }

    /// What a live run (the supervisor, the mca stage) takes beyond [`Self::validate`]: not
    /// `"mpc"`, whose solver has no thread of its own yet (the 1 ms stage must never wait
    /// for it).
    pub fn check_live(&self) -> Result<(), ConfigError> {
        if self.algorithm == McaAlgorithm::Mpc {
            return Err(ConfigError::invalid(
                "mca.algorithm",
                "\"mpc\"",
                "\"mca1\" or \"mca2\" in a live run (\"mpc\" runs in replay only, for now: \
                 replay --mca mpc)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct SectionFile {
        mca: McaParams,
    }

    #[test]
    fn the_predictive_tilt_is_refused_for_a_live_run_by_name() {
        let params = McaParams {
            algorithm: McaAlgorithm::Mpc,
            ..McaParams::default()
        };
        params.validate().unwrap();
        let err = params.check_live().unwrap_err();
        assert_eq!(err.key(), Some("mca.algorithm"), "{err}");
        assert!(err.to_string().contains("replay --mca mpc"), "{err}");
        McaParams::default().check_live().unwrap();
        let bad = McaParams {
            mpc: MpcParams {
                step_ms: 0,
                ..MpcParams::default()
            },
            ..McaParams::default()
        };
        assert_eq!(bad.validate().unwrap_err().key(), Some("mca.mpc.step_ms"));
    }

    #[test]
    fn section_file_equals_the_defaults() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/default.toml");
        let text = std::fs::read_to_string(path).expect("config/default.toml is readable");
        let file: SectionFile = toml::from_str(&text).expect("the [mca] section parses");
        assert_eq!(file.mca, McaParams::default());
    }

    #[test]
    fn both_parameter_sets_are_valid() {
        McaParams::default().validate().expect("defaults are valid");
        McaParams::dissertation()
            .validate()
            .expect("dissertation set is valid");
    }

    #[test]
    fn dissertation_heave_poles_are_the_printed_ones() {
        // The poles of s² + 2ζω s + ω² must be −2/0.3 and −1/0.7 (eq. 3.89's denominator).
        let params = McaParams::dissertation();
        let (omega, zeta) = (params.heave_hp_omega_rad_s, params.heave_hp_damping);
        let root = (zeta * zeta - 1.0).sqrt();
        let fast = omega * (zeta + root);
        let slow = omega * (zeta - root);
        assert!((fast - 2.0 / 0.3).abs() < 1e-12, "{fast}");
        assert!((slow - 1.0 / 0.7).abs() < 1e-12, "{slow}");
    }

    #[test]
    fn wrong_order_is_named() {
        let params = McaParams {
            roll_rate_hp_order: 3,
            ..McaParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(
            err.contains("mca.roll_rate_hp_order") && err.contains('3'),
            "{err}"
        );
    }

    #[test]
    fn tilt_argument_above_half_g_is_rejected() {
        let params = McaParams {
            tilt_max_specific_force_g: 0.6,
            ..McaParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(err.contains("mca.tilt_max_specific_force_g"), "{err}");
    }

    #[test]
    fn algorithm_parses_and_unknown_key_is_named() {
        let file: SectionFile = toml::from_str("[mca]\nalgorithm = \"mca2\"\n").unwrap();
        assert_eq!(file.mca.algorithm, McaAlgorithm::Mca2);
        assert_eq!(file.mca.algorithm.as_str(), "mca2");
        let err = toml::from_str::<SectionFile>("[mca]\nheave_limit = 0.1\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("heave_limit"), "{err}");
    }
}
