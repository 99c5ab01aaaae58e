//! Vestibular models (docs/models.md §5): what a driver perceives of an angular velocity
//! (semicircular canals) and of a specific force (otoliths), in the vehicle and on the
//! platform. Each transfer function is discretised by the bilinear (Tustin) transform at
//! the step, like the washout filters.
//!
//! - Meiry (eq. 3.64, Table 3.16, the default): canals
//!   `τ_L·τ_a·s² / ((τ_L·s + 1)(τ_a·s + 1))`, τ_L roll 6.1 s, pitch 5.3 s (yaw: pitch's),
//!   τ_a 30 s; otolith `k·(τ1·s + 1)/((τ2·s + 1)(τs·s + 1))`, k 0.4, τ1 13.2 s,
//!   τ2 5.33 s, τs 0.66 s.
//! - Reid & Nahon canals (eq. 3.62, Table 3.14):
//!   `τ_L·τ_a·s² / ((1 + τ_L·s)(1 + τ_s·s)(1 + τ_a·s))`, τ_L pitch 6.1 s, roll 5.3 s,
//!   τ_a 30 s, τ_s 0.1 s; with the Meiry otolith.
//! - Zacharias otolith (eq. 3.63, Table 3.15): `k·(1 + τ_a·s)/((1 + τ_L·s)(1 + τ_s·s))`,
//!   τ_L 5.33 s, τ_a 13.2 s, τ_s 0.66 s (printed 0.6; 0.66 as in Table 3.16), k 0.4;
//!   with the Meiry canals. (The same transfer function as Meiry's otolith.)
//!
//! The platform's own specific force and angular velocity follow from its pose
//! (roll φ, pitch θ, heave h, no yaw, R = Ry(θ)·Rx(φ), docs/models.md §0), the driver's head
//! taken at the platform's centre of rotation:
//!
//! ```text
//! f = Rᵀ·(0, 0, g + ḧ) = (g + ḧ)·(−sin θ, sin φ·cos θ, cos φ·cos θ)
//! ω = (φ̇, θ̇·cos φ, −θ̇·sin φ)          (body rates from the Euler rates, ψ̇ = 0)
//! ```

use shared_types::GRAVITY_M_S2;

use crate::filters::{Cascade, FilterError, FirstOrder, SecondOrder, Section, Tustin};

/// Which vestibular model to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VestibularModel {
    /// Meiry canals and otolith (the dissertation's choice, the default).
    #[default]
    Meiry,
    /// Reid & Nahon canals (third order), Meiry otolith.
    ReidNahon,
    /// Meiry canals, Zacharias otolith.
    Zacharias,
}

impl VestibularModel {
    /// Every model, by name.
    pub const ALL: [VestibularModel; 3] = [
        VestibularModel::Meiry,
        VestibularModel::ReidNahon,
        VestibularModel::Zacharias,
    ];

    /// The name used on command lines: `meiry`, `reid-nahon`, `zacharias`.
    pub fn as_str(self) -> &'static str {
        match self {
            VestibularModel::Meiry => "meiry",
            VestibularModel::ReidNahon => "reid-nahon",
            VestibularModel::Zacharias => "zacharias",
        }
    }

    /// Parse [`VestibularModel::as_str`]'s names.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.as_str() == name)
    }
}

/// Meiry's canal long time constant about x (roll), s.
pub const MEIRY_TAU_L_ROLL_S: f64 = 6.1;
/// Meiry's canal long time constant about y (pitch) and z, s.
pub const MEIRY_TAU_L_PITCH_S: f64 = 5.3;
/// Adaptation time constant of the canals, s.
pub const CANAL_TAU_A_S: f64 = 30.0;
/// Reid & Nahon's canal long time constant about x (roll), s.
pub const REID_NAHON_TAU_L_ROLL_S: f64 = 5.3;
/// Reid & Nahon's canal long time constant about y (pitch) and z, s.
pub const REID_NAHON_TAU_L_PITCH_S: f64 = 6.1;
/// Reid & Nahon's canal short time constant, s.
pub const REID_NAHON_TAU_S_S: f64 = 0.1;
/// Otolith gain (Meiry, Zacharias).
pub const OTOLITH_GAIN: f64 = 0.4;
/// Otolith lead time constant, s.
pub const OTOLITH_TAU_LEAD_S: f64 = 13.2;
/// Otolith long lag time constant, s.
pub const OTOLITH_TAU_LONG_S: f64 = 5.33;
/// Otolith short lag time constant, s.
pub const OTOLITH_TAU_SHORT_S: f64 = 0.66;

/// What is perceived: angular velocity (rad/s) and specific force (m/s²), body axes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Perceived {
    /// Perceived angular velocity (p, q, r), rad/s.
    pub angular_velocity_rad_s: [f64; 3],
    /// Perceived specific force (f_x, f_y, f_z), m/s².
    pub specific_force_m_s2: [f64; 3],
}

/// Canals (3 axes) and otoliths (3 axes) of one observer.
#[derive(Debug, Clone)]
pub struct Vestibular {
    model: VestibularModel,
    canals: [Cascade; 3],
    otoliths: [SecondOrder; 3],
}

fn canal(model: VestibularModel, tau_l_s: f64, tustin: Tustin) -> Result<Cascade, FilterError> {
    let tau_a_s = CANAL_TAU_A_S;
    // τ_L·τ_a·s² / ((τ_L·s + 1)(τ_a·s + 1))
    let core = SecondOrder::from_continuous(
        [tau_l_s * tau_a_s, 0.0, 0.0],
        [tau_l_s * tau_a_s, tau_l_s + tau_a_s, 1.0],
        tustin,
    )?;
    let mut sections = vec![Section::Second(core)];
    if model == VestibularModel::ReidNahon {
        sections.push(Section::First(FirstOrder::from_continuous(
            [0.0, 1.0],
            [REID_NAHON_TAU_S_S, 1.0],
            tustin,
        )?));
    }
    Ok(Cascade::new(sections))
}

fn otolith(tustin: Tustin) -> Result<SecondOrder, FilterError> {
    // k·(τ1·s + 1)/((τ2·s + 1)(τs·s + 1))
    let (k, t1, t2, ts) = (
        OTOLITH_GAIN,
        OTOLITH_TAU_LEAD_S,
        OTOLITH_TAU_LONG_S,
        OTOLITH_TAU_SHORT_S,
    );
    SecondOrder::from_continuous([0.0, k * t1, k], [t2 * ts, t2 + ts, 1.0], tustin)
}

impl Vestibular {
    /// The model's filters discretised at `step_s` (s, > 0).
    pub fn new(model: VestibularModel, step_s: f64) -> Result<Self, FilterError> {
        let tustin = Tustin::new(step_s)?;
        let (roll_s, pitch_s) = match model {
            VestibularModel::ReidNahon => (REID_NAHON_TAU_L_ROLL_S, REID_NAHON_TAU_L_PITCH_S),
            VestibularModel::Meiry | VestibularModel::Zacharias => {
                (MEIRY_TAU_L_ROLL_S, MEIRY_TAU_L_PITCH_S)
            }
        };
        Ok(Self {
            model,
            canals: [
                canal(model, roll_s, tustin)?,
                canal(model, pitch_s, tustin)?,
                canal(model, pitch_s, tustin)?,
            ],
            otoliths: [otolith(tustin)?, otolith(tustin)?, otolith(tustin)?],
        })
    }

    /// The model evaluated.
    pub fn model(&self) -> VestibularModel {
        self.model
    }

    /// One step: the sensed angular velocity (rad/s) and specific force (m/s²) in, the
    /// perceived ones out. The vertical otolith sees `f_z − g` (the deviation from
    /// standing still) and reports it the same way.
    pub fn step(
        &mut self,
        angular_velocity_rad_s: [f64; 3],
        specific_force_m_s2: [f64; 3],
    ) -> Perceived {
        let mut out = Perceived::default();
        for i in 0..3 {
            out.angular_velocity_rad_s[i] = self.canals[i].step(angular_velocity_rad_s[i]);
        }
        let deviation = [
            specific_force_m_s2[0],
            specific_force_m_s2[1],
            specific_force_m_s2[2] - GRAVITY_M_S2,
        ];
        for i in 0..3 {
            out.specific_force_m_s2[i] = self.otoliths[i].step(deviation[i]);
        }
        out
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.canals.iter_mut().for_each(Cascade::reset);
        self.otoliths.iter_mut().for_each(SecondOrder::reset);
    }

    /// The x-axis canal (for frequency-response checks).
    pub fn roll_canal(&self) -> &Cascade {
        &self.canals[0]
    }

    /// The x-axis otolith (for frequency-response checks).
    pub fn otolith(&self) -> &SecondOrder {
        &self.otoliths[0]
    }
}

/// The specific force felt at the platform's centre of rotation, body axes, m/s²:
/// `Rᵀ·(0, 0, g + ḧ)` for roll φ, pitch θ and heave acceleration ḧ (no yaw).
pub fn platform_specific_force(
    roll_rad: f64,
    pitch_rad: f64,
    heave_acceleration_m_s2: f64,
) -> [f64; 3] {
    let vertical = GRAVITY_M_S2 + heave_acceleration_m_s2;
    let (sin_roll, cos_roll) = roll_rad.sin_cos();
    let (sin_pitch, cos_pitch) = pitch_rad.sin_cos();
    [
        -vertical * sin_pitch,
        vertical * sin_roll * cos_pitch,
        vertical * cos_roll * cos_pitch,
    ]
}

/// The platform's angular velocity in body axes, rad/s, from its Euler rates (ψ̇ = 0):
/// `(φ̇, θ̇·cos φ, −θ̇·sin φ)`.
pub fn platform_angular_velocity(
    roll_rad: f64,
    roll_rate_rad_s: f64,
    pitch_rate_rad_s: f64,
) -> [f64; 3] {
    let (sin_roll, cos_roll) = roll_rad.sin_cos();
    [
        roll_rate_rad_s,
        pitch_rate_rad_s * cos_roll,
        -pitch_rate_rad_s * sin_roll,
    ]
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const T_S: f64 = 1e-3;

    /// |H(jω)| of a continuous rational function, coefficients highest power first.
    fn continuous_gain(numerator: &[f64], denominator: &[f64], omega: f64) -> f64 {
        let eval = |c: &[f64]| {
            let n = c.len();
            let (mut re, mut im) = (0.0_f64, 0.0_f64);
            for (i, coefficient) in c.iter().enumerate() {
                let power = (n - 1 - i) as i32;
                // (jω)^power
                let magnitude = omega.powi(power);
                let (p_re, p_im) = match power % 4 {
                    0 => (magnitude, 0.0),
                    1 => (0.0, magnitude),
                    2 => (-magnitude, 0.0),
                    _ => (0.0, -magnitude),
                };
                re += coefficient * p_re;
                im += coefficient * p_im;
            }
            re.hypot(im)
        };
        eval(numerator) / eval(denominator)
    }

    /// The frequency the bilinear transform maps ω to: (2/T)·tan(ωT/2).
    fn warped(omega: f64) -> f64 {
        2.0 / T_S * (omega * T_S / 2.0).tan()
    }

    #[test]
    fn otolith_dc_gain_is_0_4_and_its_mid_band_and_high_band_match_the_closed_form() {
        let v = Vestibular::new(VestibularModel::Meiry, T_S).unwrap();
        let oto = v.otolith();
        assert!((oto.dc_gain() - 0.4).abs() < 1e-8, "{}", oto.dc_gain());
        // Mid band (1/τ2 ≪ ω ≪ 1/τs): gain ≈ k·τ1/τ2 = 0.4·13.2/5.33 = 0.9906.
        let num = [0.0, 0.4 * 13.2, 0.4];
        let den = [5.33 * 0.66, 5.33 + 0.66, 1.0];
        for omega in [0.01, 0.1, 0.5, 1.0, 3.0, 10.0] {
            let discrete = oto.gain_at(omega, T_S);
            let exact = continuous_gain(&num, &den, warped(omega));
            assert!(
                (discrete - exact).abs() < 1e-7 * exact,
                "ω {omega}: {discrete} vs {exact}"
            );
            let unwarped = continuous_gain(&num, &den, omega);
            assert!((discrete - unwarped).abs() < 1e-4, "ω {omega}");
        }
        // 0.4·13.2/5.33 = 0.99062; the mid-band value at ω = 0.5 rad/s (between the
        // corners 0.19 and 1.52 rad/s) is within 25 % of it.
        let mid = oto.gain_at(0.5, T_S);
        assert!((mid - 0.990_619).abs() < 0.25, "{mid}");
    }

    #[test]
    fn otolith_step_response_follows_the_two_time_constants() {
        // Step of 1 m/s² on f_x: y(t) = k·[1 + A·e^(−t/τ2) + B·e^(−t/τs)], the residues of
        // (τ1 s + 1)/(s (τ2 s + 1)(τs s + 1)) at s = −1/τ2 and −1/τs.
        let (k, t1, t2, ts) = (0.4, 13.2, 5.33, 0.66);
        let residue_long = (1.0 - t1 / t2) / ((-1.0 / t2) * (1.0 - ts / t2) * t2);
        let residue_short = (1.0 - t1 / ts) / ((-1.0 / ts) * (1.0 - t2 / ts) * ts);
        let mut v = Vestibular::new(VestibularModel::Meiry, T_S).unwrap();
        let mut worst: f64 = 0.0;
        for i in 1..=30_000 {
            let t = i as f64 * T_S;
            let out = v.step([0.0; 3], [1.0, 0.0, GRAVITY_M_S2]);
            let exact =
                k * (1.0 + residue_long * (-t / t2).exp() + residue_short * (-t / ts).exp());
            worst = worst.max((out.specific_force_m_s2[0] - exact).abs());
            assert_eq!(out.specific_force_m_s2[2], 0.0);
        }
        assert!(worst < 2e-3, "{worst}");
        // The closed form itself: starts at 0, overshoots k (to ≈ 0.77 at 3 s), settles at k.
        let at =
            |t: f64| k * (1.0 + residue_long * (-t / t2).exp() + residue_short * (-t / ts).exp());
        assert!(at(0.0).abs() < 1e-12);
        assert!(at(3.0) > 0.7);
        assert!((at(200.0) - 0.4).abs() < 1e-9);
    }

    #[test]
    fn canals_block_dc_pass_the_mid_band_and_match_their_transfer_functions() {
        for model in VestibularModel::ALL {
            let v = Vestibular::new(model, T_S).unwrap();
            let canal = v.roll_canal();
            assert!(canal.dc_gain().abs() < 1e-9, "{model:?}");
            let tau_l = if model == VestibularModel::ReidNahon {
                5.3
            } else {
                6.1
            };
            let (num, den): (Vec<f64>, Vec<f64>) = if model == VestibularModel::ReidNahon {
                // τLτa s² / ((τL s + 1)(τa s + 1)(τs s + 1)) expanded
                let (l, a, s) = (tau_l, 30.0, 0.1);
                (
                    vec![0.0, l * a, 0.0, 0.0],
                    vec![l * a * s, l * a + l * s + a * s, l + a + s, 1.0],
                )
            } else {
                (
                    vec![tau_l * 30.0, 0.0, 0.0],
                    vec![tau_l * 30.0, tau_l + 30.0, 1.0],
                )
            };
            for omega in [0.01, 0.1, 1.0, 5.0, 20.0] {
                let discrete = canal.gain_at(omega, T_S);
                let exact = continuous_gain(&num, &den, warped(omega));
                assert!(
                    (discrete - exact).abs() < 1e-5 * exact,
                    "{model:?} ω {omega}: {discrete} vs {exact}"
                );
            }
            // Mid band (1/τL ≪ ω ≪ 1/τs): gain ≈ 1 (0.986 Meiry, 0.977 Reid & Nahon at 1 rad/s).
            let mid = canal.gain_at(1.0, T_S);
            assert!((mid - 1.0).abs() < 0.03, "{model:?} {mid}");
        }
        // Reid & Nahon's short time constant: −3 dB near 1/τs = 10 rad/s.
        let rn = Vestibular::new(VestibularModel::ReidNahon, T_S).unwrap();
        let g = rn.roll_canal().gain_at(10.0, T_S);
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01, "{g}");
    }

    #[test]
    fn canal_step_response_decays_with_the_long_time_constant() {
        // A step of angular velocity Ω = 1: ŷ(t) = (τa·e^(−t/τL) − τL·e^(−t/τa))/(τa − τL),
        // the residues of s/((s + 1/τL)(s + 1/τa)).
        let (l, a) = (6.1, 30.0);
        let mut v = Vestibular::new(VestibularModel::Meiry, T_S).unwrap();
        let mut worst: f64 = 0.0;
        for i in 1..=20_000 {
            let t = i as f64 * T_S;
            let out = v.step([1.0, 0.0, 0.0], [0.0, 0.0, GRAVITY_M_S2]);
            let exact = (a * (-t / l).exp() - l * (-t / a).exp()) / (a - l);
            worst = worst.max((out.angular_velocity_rad_s[0] - exact).abs());
        }
        assert!(worst < 1e-3, "{worst}");
    }

    fn rotation(roll: f64, pitch: f64) -> [[f64; 3]; 3] {
        // R = Ry(θ)·Rx(φ), docs/models.md §0 with ψ = 0.
        let (sf, cf) = roll.sin_cos();
        let (st, ct) = pitch.sin_cos();
        [
            [ct, sf * st, cf * st],
            [0.0, cf, -sf],
            [-st, sf * ct, cf * ct],
        ]
    }

    #[test]
    fn platform_specific_force_is_r_transposed_times_gravity_plus_heave() {
        for (roll, pitch, heave_acc) in [(0.1, -0.05, 0.0), (-0.12, 0.12, 1.5), (0.0, 0.0, -2.0)] {
            let r = rotation(roll, pitch);
            let up = GRAVITY_M_S2 + heave_acc;
            // Rᵀ·(0,0,up): the third row of R, times up.
            let expected = [r[2][0] * up, r[2][1] * up, r[2][2] * up];
            let got = platform_specific_force(roll, pitch, heave_acc);
            for i in 0..3 {
                assert!((got[i] - expected[i]).abs() < 1e-12, "{got:?} {expected:?}");
            }
        }
        // Nose down: felt as a push forward-down, f_x < 0 (braking).
        assert!(platform_specific_force(0.0, 0.1, 0.0)[0] < 0.0);
    }

    #[test]
    fn platform_angular_velocity_is_skew_of_r_transposed_r_dot() {
        // φ(t), θ(t) moving; ω× = Rᵀ·Ṙ by central differences.
        let (roll0, pitch0, roll_rate, pitch_rate) = (0.08, -0.1, 0.3, -0.2);
        let h = 1e-6;
        let r = rotation(roll0, pitch0);
        let rp = rotation(roll0 + roll_rate * h, pitch0 + pitch_rate * h);
        let rm = rotation(roll0 - roll_rate * h, pitch0 - pitch_rate * h);
        let mut w = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    w[i][j] += r[k][i] * (rp[k][j] - rm[k][j]) / (2.0 * h);
                }
            }
        }
        let expected = [w[2][1], w[0][2], w[1][0]];
        let got = platform_angular_velocity(roll0, roll_rate, pitch_rate);
        for i in 0..3 {
            assert!((got[i] - expected[i]).abs() < 1e-8, "{got:?} {expected:?}");
        }
    }

    #[test]
    fn names_round_trip() {
        for m in VestibularModel::ALL {
            assert_eq!(VestibularModel::from_name(m.as_str()), Some(m));
        }
        assert_eq!(VestibularModel::from_name("tno"), None);
        assert_eq!(VestibularModel::default(), VestibularModel::Meiry);
    }
}
