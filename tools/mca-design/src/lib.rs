//! Design of the motion-cueing parameters by simulation (docs/models.md §6: the printed
//! inequalities of eq. 3.79–3.81 are garbled, so every candidate is verified by running
//! the real [`Mca`] core on a worst-case step and measuring).
//!
//! Filter orders, corner frequencies of the tilt and rate channels and every damping
//! ratio come from the base parameters (the dissertation's Table 3.18); the tool chooses
//! the gains and the heave corner, on fixed grids, in this order:
//!
//! 1. `tilt_longitudinal_scale`, `tilt_lateral_scale`: the largest k (grid 0.05) for which
//!    a step of `horizontal_step_g` gives a tilt inside `max_tilt_deg` without capping, whose
//!    rate — with the tilt rate limiter opened to 30 °/s, i.e. the low-pass alone — stays
//!    below the perception threshold (`tilt_*_rate_limit_deg_s`), and for which a sustained
//!    `sustained_m_s2` settles at `asin(k·a/g)`.
//! 2. `heave_hp_omega_rad_s`: the smallest ω (grid 0.5 rad/s, the longest-lasting heave
//!    cue) for which a ±`vertical_step_g` step peaks below `heave_margin`·`heave_limit_m`
//!    and washes out.
//! 3. `hf_longitudinal_scale`, `hf_lateral_scale` (MCA 2): the largest k (grid 0.05) for
//!    which MCA 2 with the scales of 1. keeps the total angle of the horizontal step, and of
//!    a sine of `weave_g` at `weave_hz` (a lane change), inside
//!    `max_tilt_deg` without capping (a capped angle has a jump of rate the watchdog refuses).
//!
//! The roll- and pitch-rate channels are verified, not searched: a rate step of
//! `rate_step_deg_s` must keep the onset angle inside `max_tilt_deg`.

use efds_config::mca::McaAlgorithm;
use efds_config::McaParams;
use efds_mca::{Mca, McaError};
use shared_types::{mca_flags, VehicleMotion, GRAVITY_M_S2};

/// The worst-case inputs and margins of a design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorstCase {
    /// Step of longitudinal / lateral specific force, g.
    pub horizontal_step_g: f64,
    /// Sustained longitudinal / lateral acceleration, m/s².
    pub sustained_m_s2: f64,
    /// Step of vertical specific force, g.
    pub vertical_step_g: f64,
    /// Step of roll / pitch rate, °/s.
    pub rate_step_deg_s: f64,
    /// Heave may use this fraction of `heave_limit_m`.
    pub heave_margin: f64,
    /// Length of each simulated step response, s.
    pub duration_s: f64,
    /// Amplitude of the lateral / longitudinal weave MCA 2's coupling is sized for, g
    /// (the ISO 3888-1 double lane change at 80 km/h reaches 0.68 g in our vehicle model).
    pub weave_g: f64,
    /// Its frequency, Hz (that lane change swings at about 0.4 Hz).
    pub weave_hz: f64,
    /// Tick period, s.
    pub tick_period_s: f64,
}

impl Default for WorstCase {
    fn default() -> Self {
        Self {
            horizontal_step_g: 0.5,
            sustained_m_s2: 3.0,
            vertical_step_g: 0.5,
            rate_step_deg_s: 10.0,
            heave_margin: 0.85,
            duration_s: 30.0,
            weave_g: 0.7,
            weave_hz: 0.4,
            tick_period_s: 1e-3,
        }
    }
}

/// Why a design failed.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A candidate could not be built.
    #[error("cannot build a candidate: {0}")]
    Mca(#[from] McaError),
    /// The worst case is not usable.
    #[error("invalid worst case: {0}")]
    WorstCase(String),
    /// No grid value met the constraints.
    #[error("no value of {key} on its grid meets the constraints ({why})")]
    Infeasible {
        /// The parameter searched.
        key: &'static str,
        /// The last candidate's failure.
        why: String,
    },
    /// A verified channel fails.
    #[error("{what} fails: {why}")]
    Verification {
        /// The channel.
        what: &'static str,
        /// Why.
        why: String,
    },
}

/// What one simulated step response showed.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepResponse {
    /// Largest |roll|, rad.
    pub max_roll_rad: f64,
    /// Largest |pitch|, rad.
    pub max_pitch_rad: f64,
    /// Largest |heave|, m.
    pub max_heave_m: f64,
    /// Largest |slope| of the roll and pitch tilt-coordination angles, rad/s.
    pub max_tilt_rate_rad_s: [f64; 2],
    /// Final tilt-coordination angles (roll, pitch), rad.
    pub final_tilt_rad: [f64; 2],
    /// Final heave, m.
    pub final_heave_m: f64,
    /// Union of the MCA's limit flags.
    pub flags: u32,
}

/// Simulate `params` for `worst.duration_s` on a constant input (applied from the first
/// tick, the MCA at rest before).
pub fn simulate(
    params: &McaParams,
    worst: &WorstCase,
    specific_force_m_s2: [f64; 3],
    angular_velocity_rad_s: [f64; 3],
) -> Result<StepResponse, DesignError> {
    simulate_with(params, worst, |_| {
        (specific_force_m_s2, angular_velocity_rad_s)
    })
}

/// Simulate `params` for `worst.duration_s` on `input(t)` → (specific force, angular
/// velocity), t = k·T from the first tick.
pub fn simulate_with(
    params: &McaParams,
    worst: &WorstCase,
    input: impl Fn(f64) -> ([f64; 3], [f64; 3]),
) -> Result<StepResponse, DesignError> {
    let mut mca = Mca::new(params, worst.tick_period_s)?;
    let ticks = (worst.duration_s / worst.tick_period_s).round() as usize;
    let mut out = StepResponse::default();
    let mut last_tilt = [0.0; 2];
    for k in 1..=ticks {
        let (specific_force_head_m_s2, angular_velocity_rad_s) =
            input(k as f64 * worst.tick_period_s);
        let motion = VehicleMotion {
            specific_force_head_m_s2,
            angular_velocity_rad_s,
            ..VehicleMotion::default()
        };
        let pose = mca.step(&motion);
        out.max_roll_rad = out.max_roll_rad.max(pose.pose.roll_rad.abs());
        out.max_pitch_rad = out.max_pitch_rad.max(pose.pose.pitch_rad.abs());
        out.max_heave_m = out.max_heave_m.max(pose.pose.heave_m.abs());
        for axis in 0..2 {
            let slope = (pose.tilt_coordination_rad[axis] - last_tilt[axis]) / worst.tick_period_s;
            out.max_tilt_rate_rad_s[axis] = out.max_tilt_rate_rad_s[axis].max(slope.abs());
        }
        last_tilt = pose.tilt_coordination_rad;
        out.flags |= pose.limit_flags;
        out.final_tilt_rad = pose.tilt_coordination_rad;
        out.final_heave_m = pose.pose.heave_m;
    }
    Ok(out)
}

/// One line of the design report.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The key chosen or verified.
    pub key: &'static str,
    /// Its value.
    pub value: f64,
    /// What the simulation showed.
    pub note: String,
}

/// A finished design.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The designed parameters.
    pub params: McaParams,
    /// What was chosen or verified, and why.
    pub findings: Vec<Finding>,
}

/// Grid of gains: 0.05, 0.10, …, 1.00 (exact decimal values).
fn gain_grid() -> impl DoubleEndedIterator<Item = f64> {
    (1..=20).map(|i| f64::from(i) / 20.0)
}

const SETTLE_TOLERANCE: f64 = 0.01;

/// Axis 0 = roll (lateral), 1 = pitch (longitudinal): the input of a horizontal step and
/// the sign the tilt takes (braking: f_x < 0 → pitch > 0; left turn: f_y > 0 → roll > 0).
fn horizontal_input(axis: usize, magnitude_m_s2: f64) -> [f64; 3] {
    if axis == 0 {
        [0.0, magnitude_m_s2, GRAVITY_M_S2]
    } else {
        [-magnitude_m_s2, 0.0, GRAVITY_M_S2]
    }
}

fn check_tilt(
    candidate: &McaParams,
    axis: usize,
    scale: f64,
    threshold_rad_s: f64,
    worst: &WorstCase,
) -> Result<String, String> {
    let max_tilt = candidate.max_tilt_rad();
    let step = simulate(
        candidate,
        worst,
        horizontal_input(axis, worst.horizontal_step_g * GRAVITY_M_S2),
        [0.0; 3],
    )
    .map_err(|e| e.to_string())?;
    let peak = [step.max_roll_rad, step.max_pitch_rad][axis];
    if step.flags & (mca_flags::TILT_CAPPED | mca_flags::ASIN_SATURATED) != 0 || peak > max_tilt {
        return Err(format!(
            "the {} g step tilts {:.2}° (capped at {:.1}°)",
            worst.horizontal_step_g,
            peak.to_degrees(),
            candidate.max_tilt_deg
        ));
    }
    let rate = step.max_tilt_rate_rad_s[axis];
    if rate > threshold_rad_s {
        return Err(format!(
            "the low-pass alone tilts at {:.3}°/s > threshold {:.3}°/s",
            rate.to_degrees(),
            threshold_rad_s.to_degrees()
        ));
    }
    let sustained = simulate(
        candidate,
        worst,
        horizontal_input(axis, worst.sustained_m_s2),
        [0.0; 3],
    )
    .map_err(|e| e.to_string())?;
    let expected = (scale * worst.sustained_m_s2 / GRAVITY_M_S2).asin();
    let settled = sustained.final_tilt_rad[axis];
    if (settled - expected).abs() > SETTLE_TOLERANCE * expected {
        return Err(format!(
            "a sustained {} m/s² settles at {:.4}° instead of asin(k·a/g) = {:.4}°",
            worst.sustained_m_s2,
            settled.to_degrees(),
            expected.to_degrees()
        ));
    }
    Ok(format!(
        "{} g step: peak {:.2}° ≤ {:.1}°, low-pass tilt rate {:.3}°/s ≤ {:.3}°/s; {} m/s² settles at {:.3}°",
        worst.horizontal_step_g,
        peak.to_degrees(),
        candidate.max_tilt_deg,
        rate.to_degrees(),
        threshold_rad_s.to_degrees(),
        worst.sustained_m_s2,
        settled.to_degrees()
    ))
}

fn check_heave(candidate: &McaParams, worst: &WorstCase) -> Result<String, String> {
    let bound = worst.heave_margin * candidate.heave_limit_m;
    let mut peaks = [0.0; 2];
    for (i, sign) in [1.0, -1.0].into_iter().enumerate() {
        let step = simulate(
            candidate,
            worst,
            [
                0.0,
                0.0,
                GRAVITY_M_S2 * (1.0 + sign * worst.vertical_step_g),
            ],
            [0.0; 3],
        )
        .map_err(|e| e.to_string())?;
        if step.flags & mca_flags::HEAVE_LIMITED != 0 || step.max_heave_m > bound {
            return Err(format!(
                "the {:+} g vertical step peaks at {:.2} mm > {:.2} mm",
                sign * worst.vertical_step_g,
                step.max_heave_m * 1e3,
                bound * 1e3
            ));
        }
        if step.final_heave_m.abs() > 1e-3 * step.max_heave_m {
            return Err(format!(
                "heave does not wash out: {:.4} mm after {} s",
                step.final_heave_m * 1e3,
                worst.duration_s
            ));
        }
        peaks[i] = step.max_heave_m;
    }
    Ok(format!(
        "±{} g vertical step peaks at {:.2} mm ≤ {:.2} mm and washes out",
        worst.vertical_step_g,
        peaks[0].max(peaks[1]) * 1e3,
        bound * 1e3
    ))
}

fn check_coupling(candidate: &McaParams, axis: usize, worst: &WorstCase) -> Result<String, String> {
    let max_tilt = candidate.max_tilt_rad();
    let mut peaks = [0.0_f64; 2];
    let step_m_s2 = worst.horizontal_step_g * GRAVITY_M_S2;
    let weave_m_s2 = worst.weave_g * GRAVITY_M_S2;
    let omega = 2.0 * std::f64::consts::PI * worst.weave_hz;
    for (i, weave) in [false, true].into_iter().enumerate() {
        let response = simulate_with(candidate, worst, |t| {
            let a = if weave {
                weave_m_s2 * (omega * t).sin()
            } else {
                step_m_s2
            };
            (horizontal_input(axis, a), [0.0; 3])
        })
        .map_err(|e| e.to_string())?;
        let peak = [response.max_roll_rad, response.max_pitch_rad][axis];
        if response.flags & mca_flags::TILT_CAPPED != 0 || peak > max_tilt {
            return Err(format!(
                "MCA 2's {} g {} reaches {:.2}° (cap {:.1}°)",
                if weave {
                    worst.weave_g
                } else {
                    worst.horizontal_step_g
                },
                if weave { "weave" } else { "step" },
                peak.to_degrees(),
                candidate.max_tilt_deg
            ));
        }
        peaks[i] = peak;
    }
    Ok(format!(
        "MCA 2's {} g step peaks at {:.2}°, a {} g {} Hz weave at {:.2}°, ≤ {:.1}°",
        worst.horizontal_step_g,
        peaks[0].to_degrees(),
        worst.weave_g,
        worst.weave_hz,
        peaks[1].to_degrees(),
        candidate.max_tilt_deg
    ))
}

fn search<F>(
    key: &'static str,
    grid: impl Iterator<Item = f64>,
    mut check: F,
) -> Result<(f64, String), DesignError>
where
    F: FnMut(f64) -> Result<String, String>,
{
    let mut last_why = String::from("empty grid");
    for value in grid {
        match check(value) {
            Ok(note) => return Ok((value, note)),
            Err(why) => last_why = why,
        }
    }
    Err(DesignError::Infeasible { key, why: last_why })
}

/// Design from `base` (orders, corners, dampings, limits and thresholds) for `worst`.
pub fn design(base: &McaParams, worst: &WorstCase) -> Result<Design, DesignError> {
    let valid = |v: f64| v.is_finite() && v > 0.0;
    if !(valid(worst.horizontal_step_g)
        && worst.horizontal_step_g <= 1.0
        && valid(worst.sustained_m_s2)
        && valid(worst.vertical_step_g)
        && worst.vertical_step_g < 1.0
        && valid(worst.rate_step_deg_s)
        && valid(worst.heave_margin)
        && worst.heave_margin <= 1.0
        && valid(worst.duration_s)
        && valid(worst.weave_hz)
        && valid(worst.weave_g)
        && worst.weave_g <= 1.0
        && valid(worst.tick_period_s)
        && worst.tick_period_s <= 0.1)
    {
        return Err(DesignError::WorstCase(format!(
            "{worst:?}: steps > 0 (horizontal ≤ 1 g, vertical < 1 g), margin in (0, 1], duration > 0, tick in (0, 0.1] s"
        )));
    }
    base.validate().map_err(McaError::from)?;
    let mut params = McaParams {
        algorithm: McaAlgorithm::Mca1,
        ..base.clone()
    };
    let mut findings = Vec::new();

    // 1. Tilt gains, the low-pass judged alone (rate limiter opened).
    let opened = |p: &McaParams| McaParams {
        tilt_roll_rate_limit_deg_s: 30.0,
        tilt_pitch_rate_limit_deg_s: 30.0,
        ..p.clone()
    };
    let thresholds = [
        base.tilt_roll_rate_limit_deg_s.to_radians(),
        base.tilt_pitch_rate_limit_deg_s.to_radians(),
    ];
    let (lateral, note) = search("mca.tilt_lateral_scale", gain_grid().rev(), |k| {
        let candidate = McaParams {
            tilt_lateral_scale: k,
            ..opened(&params)
        };
        check_tilt(&candidate, 0, k, thresholds[0], worst)
    })?;
    params.tilt_lateral_scale = lateral;
    findings.push(Finding {
        key: "tilt_lateral_scale",
        value: lateral,
        note,
    });
    let (longitudinal, note) = search("mca.tilt_longitudinal_scale", gain_grid().rev(), |k| {
        let candidate = McaParams {
            tilt_longitudinal_scale: k,
            ..opened(&params)
        };
        check_tilt(&candidate, 1, k, thresholds[1], worst)
    })?;
    params.tilt_longitudinal_scale = longitudinal;
    findings.push(Finding {
        key: "tilt_longitudinal_scale",
        value: longitudinal,
        note,
    });

    // 2. Heave corner: the smallest that fits.
    let (omega, note) = search(
        "mca.heave_hp_omega_rad_s",
        (2..=40).map(|i| f64::from(i) / 2.0),
        |omega| {
            let candidate = McaParams {
                heave_hp_omega_rad_s: omega,
                ..params.clone()
            };
            check_heave(&candidate, worst)
        },
    )?;
    params.heave_hp_omega_rad_s = omega;
    findings.push(Finding {
        key: "heave_hp_omega_rad_s",
        value: omega,
        note,
    });

    // 3. MCA 2's coupling gains, with the real rate limiters.
    let mca2 = |p: &McaParams| McaParams {
        algorithm: McaAlgorithm::Mca2,
        ..p.clone()
    };
    let (lateral_hf, note) = search("mca.hf_lateral_scale", gain_grid().rev(), |k| {
        let candidate = McaParams {
            hf_lateral_scale: k,
            ..mca2(&params)
        };
        check_coupling(&candidate, 0, worst)
    })?;
    params.hf_lateral_scale = lateral_hf;
    findings.push(Finding {
        key: "hf_lateral_scale",
        value: lateral_hf,
        note,
    });
    let (longitudinal_hf, note) = search("mca.hf_longitudinal_scale", gain_grid().rev(), |k| {
        let candidate = McaParams {
            hf_longitudinal_scale: k,
            ..mca2(&params)
        };
        check_coupling(&candidate, 1, worst)
    })?;
    params.hf_longitudinal_scale = longitudinal_hf;
    findings.push(Finding {
        key: "hf_longitudinal_scale",
        value: longitudinal_hf,
        note,
    });

    // Verified: the onset channels.
    let rate_rad_s = worst.rate_step_deg_s.to_radians();
    for (axis, key, value) in [
        (0, "roll_rate_scale", params.roll_rate_scale),
        (1, "pitch_rate_scale", params.pitch_rate_scale),
    ] {
        let mut rates = [0.0; 3];
        rates[axis] = rate_rad_s;
        let step = simulate(&params, worst, [0.0, 0.0, GRAVITY_M_S2], rates)?;
        let peak = [step.max_roll_rad, step.max_pitch_rad][axis];
        if step.flags & mca_flags::TILT_CAPPED != 0 {
            return Err(DesignError::Verification {
                what: key,
                why: format!(
                    "a {} °/s rate step reaches the {:.1}° cap",
                    worst.rate_step_deg_s, params.max_tilt_deg
                ),
            });
        }
        findings.push(Finding {
            key,
            value,
            note: format!(
                "verified: a {} °/s rate step gives an onset angle of {:.2}° ≤ {:.1}°",
                worst.rate_step_deg_s,
                peak.to_degrees(),
                params.max_tilt_deg
            ),
        });
    }
    params.algorithm = base.algorithm;
    Ok(Design { params, findings })
}

/// The `[mca]` keys the design chooses, as TOML lines.
pub fn toml_lines(design: &Design) -> String {
    let p = &design.params;
    [
        ("tilt_longitudinal_scale", p.tilt_longitudinal_scale),
        ("tilt_lateral_scale", p.tilt_lateral_scale),
        ("heave_hp_omega_rad_s", p.heave_hp_omega_rad_s),
        ("hf_longitudinal_scale", p.hf_longitudinal_scale),
        ("hf_lateral_scale", p.hf_lateral_scale),
    ]
    .iter()
    .map(|(key, value)| format!("{key} = {value:?}\n"))
    .collect()
}
