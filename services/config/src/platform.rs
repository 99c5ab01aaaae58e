//! `[platform]`: the mechanism, its joints and stroke limits.
//!
//! The default is the dissertation's rig (docs/models.md §1): three SEW linear actuators in a
//! 3-RPS topology, actuator 1 rear, 2 front left, 3 front right, stroke 0–350 mm, middle
//! 175 mm. The dissertation gives no joint coordinates; the geometry below fits its
//! footprint (2.2 m × 1.35 m × 0.77 m) and reaches ±7° of roll and pitch within the
//! stroke: platform joints B1 = (−1.0, 0, 0), B2 = (0.5, 0.6, 0), B3 = (0.5, −0.6, 0) m,
//! base joints straight below them at neutral, R axis of actuator 1 along y, of
//! actuators 2 and 3 along x. The platform frame's origin is 0.6 m above the base frame's
//! at neutral, where every leg is at mid-stroke (0.425 m + 0.175 m).
//!
//! The other mechanisms (psu3, spu3, spu4, stewart6, post4) ship as example geometry files in
//! `config/rigs/`, whose `[platform]` table can replace this one.

use serde::Deserialize;

use crate::section::config_section;
use crate::{check, ConfigError};

/// The mechanism of the platform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mechanism {
    /// 3-RPS: three prismatic legs, revolute at the base, spherical at the platform (the rig).
    Rps3,
    /// 3-PSU with a passive central chain (Table 3.2).
    Psu3,
    /// 3-SPU with a passive central chain (Table 3.3).
    Spu3,
    /// 4-SPU with a passive central chain (Table 3.5).
    Spu4,
    /// A 6-SPS Stewart hexapod.
    Stewart6,
    /// The full-vehicle rig: a car standing with each wheel on a vertical hydraulic post
    /// (1 front left, 2 rear left, 3 front right, 4 rear right; docs/four-post-rig.md).
    Post4,
}

impl Mechanism {
    /// Every mechanism, in config-name order.
    pub const ALL: [Mechanism; 6] = [
        Mechanism::Rps3,
        Mechanism::Psu3,
        Mechanism::Spu3,
        Mechanism::Spu4,
        Mechanism::Stewart6,
        Mechanism::Post4,
    ];

    /// The config name.
    pub fn as_str(self) -> &'static str {
        match self {
            Mechanism::Rps3 => "rps3",
            Mechanism::Psu3 => "psu3",
            Mechanism::Spu3 => "spu3",
            Mechanism::Spu4 => "spu4",
            Mechanism::Stewart6 => "stewart6",
            Mechanism::Post4 => "post4",
        }
    }

    /// Number of actuators.
    pub fn actuator_count(self) -> usize {
        match self {
            Mechanism::Rps3 | Mechanism::Psu3 | Mechanism::Spu3 => 3,
            Mechanism::Spu4 | Mechanism::Post4 => 4,
            Mechanism::Stewart6 => 6,
        }
    }
}

config_section! {
/// `[platform]`.
pub struct PlatformParams in "platform" |s| {
    /// The mechanism (every one is implemented by the IK stage).
    mechanism: Mechanism = Mechanism::Rps3;
    /// Base joints A_i in the base frame, m.
    base_joints_m: Vec<[f64; 3]> = vec![[-1.0, 0.0, 0.0], [0.5, 0.6, 0.0], [0.5, -0.6, 0.0]];
    /// Platform joints B_i in the platform frame at the neutral pose, m.
    platform_joints_m: Vec<[f64; 3]> = vec![[-1.0, 0.0, 0.0], [0.5, 0.6, 0.0], [0.5, -0.6, 0.0]];
    /// rps3 only: the revolute joint axis u_i at A_i (normalised on use).
    revolute_axes: Vec<[f64; 3]> = vec![[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    /// Leg length when the stroke is zero (prismatic legs), m, per leg.
    leg_length_at_zero_stroke_m: Vec<f64> = vec![0.425, 0.425, 0.425];
    /// psu3 only: the fixed link length, m.
    link_length_m: f64 = 0.35, above(0.0, 10.0);
    /// psu3/spu3/spu4: the central passive joint in the platform frame, m.
    passive_centre_m: [f64; 3] = [0.0, 0.0, -0.13];
    /// Stroke at the retracted end, m.
    stroke_min_m: f64 = 0.0, in_range(0.0, 5.0);
    /// Stroke at the extended end, m.
    stroke_max_m: f64 = 0.35, above(s.stroke_min_m, 5.0);
    /// Height of the platform frame's origin above the base frame's origin at the
    /// neutral pose (heave = 0), m.
    neutral_height_m: f64 = 0.6, above(0.0, 10.0);
    /// post4 only: the corner frequency of the critically damped fourth-order low-pass
    /// through which the wanted body motion passes before the inverse comfort model (whose
    /// posts depend on the motion's fourth derivative), Hz: a step of the wanted tilt rate
    /// is an impulse of torque, which the posts neither can nor should make.
    post4_motion_filter_hz: f64 = 5.0, in_range(0.1, 100.0);
}
}

impl PlatformParams {
    /// Number of actuators of the configured mechanism.
    pub fn actuator_count(&self) -> usize {
        self.mechanism.actuator_count()
    }

    /// The middle of the stroke, m (where the PLC parks).
    pub fn stroke_middle_m(&self) -> f64 {
        0.5 * (self.stroke_min_m + self.stroke_max_m)
    }

    /// Check every value and that the vectors fit the mechanism.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        let n = self.actuator_count();
        let mechanism = self.mechanism.as_str();
        let per_mechanism = |key: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(ConfigError::invalid(
                    key,
                    format!("{len} entries"),
                    format!("exactly {n} entries for mechanism {mechanism:?}"),
                ))
            }
        };
        per_mechanism("platform.base_joints_m", self.base_joints_m.len())?;
        per_mechanism("platform.platform_joints_m", self.platform_joints_m.len())?;
        if self.mechanism == Mechanism::Rps3 {
            per_mechanism("platform.revolute_axes", self.revolute_axes.len())?;
        } else if !self.revolute_axes.is_empty() {
            return Err(ConfigError::invalid(
                "platform.revolute_axes",
                format!("{} entries", self.revolute_axes.len()),
                format!("an empty list for mechanism {mechanism:?} (revolute axes are rps3 only)"),
            ));
        }
        per_mechanism(
            "platform.leg_length_at_zero_stroke_m",
            self.leg_length_at_zero_stroke_m.len(),
        )?;
        for (key, rows) in [
            ("platform.base_joints_m", &self.base_joints_m),
            ("platform.platform_joints_m", &self.platform_joints_m),
            ("platform.revolute_axes", &self.revolute_axes),
        ] {
            for (index, row) in rows.iter().enumerate() {
                check::all_finite(&format!("{key}[{index}]"), row)?;
            }
        }
        for (index, axis) in self.revolute_axes.iter().enumerate() {
            let norm = axis.iter().map(|c| c * c).sum::<f64>().sqrt();
            if norm < 1e-9 {
                return Err(ConfigError::invalid(
                    format!("platform.revolute_axes[{index}]"),
                    format!("{axis:?}"),
                    "a non-zero axis vector",
                ));
            }
        }
        for (index, length) in self.leg_length_at_zero_stroke_m.iter().enumerate() {
            check::above(
                &format!("platform.leg_length_at_zero_stroke_m[{index}]"),
                *length,
                0.0,
                10.0,
            )?;
        }
        check::all_finite("platform.passive_centre_m", &self.passive_centre_m)?;
        if self.mechanism == Mechanism::Post4 {
            self.check_posts_vertical()?;
        }
        Ok(())
    }

    /// post4: every post stands straight below its wheel's contact point at neutral (the
    /// same x and y), which is what makes it a vertical post.
    fn check_posts_vertical(&self) -> Result<(), ConfigError> {
        for (index, (a, b)) in self
            .base_joints_m
            .iter()
            .zip(&self.platform_joints_m)
            .enumerate()
        {
            if (a[0] - b[0]).abs() > POST_ALIGNMENT_M || (a[1] - b[1]).abs() > POST_ALIGNMENT_M {
                return Err(ConfigError::invalid(
                    format!("platform.base_joints_m[{index}]"),
                    format!("{a:?}"),
                    format!(
                        "the x and y of platform.platform_joints_m[{index}] = {b:?} (a post4 post stands straight below its wheel)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// post4: how far (m) a post's x or y may differ from its wheel's.
const POST_ALIGNMENT_M: f64 = 1e-6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_rig_is_at_mid_stroke_at_neutral() {
        let params = PlatformParams::default();
        for i in 0..3 {
            let a = params.base_joints_m[i];
            let b = params.platform_joints_m[i];
            let leg = ((b[0] - a[0]).powi(2)
                + (b[1] - a[1]).powi(2)
                + (b[2] + params.neutral_height_m - a[2]).powi(2))
            .sqrt();
            let stroke = leg - params.leg_length_at_zero_stroke_m[i];
            assert!((stroke - 0.175).abs() < 1e-12, "leg {i}: {stroke}");
        }
        assert!((params.stroke_middle_m() - 0.175).abs() < 1e-15);
    }

    #[test]
    fn a_post4_post_must_stand_below_its_wheel() {
        let wheels = vec![
            [1.11, 0.325, 0.0],
            [-1.23, 0.325, 0.0],
            [1.11, -0.325, 0.0],
            [-1.23, -0.325, 0.0],
        ];
        let params = PlatformParams {
            mechanism: Mechanism::Post4,
            base_joints_m: wheels.iter().map(|w| [w[0], w[1], -0.4]).collect(),
            platform_joints_m: wheels,
            revolute_axes: Vec::new(),
            leg_length_at_zero_stroke_m: vec![0.275; 4],
            stroke_max_m: 0.25,
            ..PlatformParams::default()
        };
        assert_eq!(params.validate().map_err(|e| e.to_string()), Ok(()));
        let mut leaning = params.clone();
        leaning.base_joints_m[2][1] = -0.33;
        let err = leaning.validate().unwrap_err().to_string();
        assert!(
            err.contains("platform.base_joints_m[2]") && err.contains("straight below"),
            "{err}"
        );
    }

    #[test]
    fn every_mechanism_is_accepted_with_its_joint_count() {
        for (mechanism, n) in [
            (Mechanism::Psu3, 3),
            (Mechanism::Spu3, 3),
            (Mechanism::Spu4, 4),
            (Mechanism::Stewart6, 6),
            (Mechanism::Post4, 4),
        ] {
            let params = PlatformParams {
                mechanism,
                base_joints_m: vec![[0.0; 3]; n],
                platform_joints_m: vec![[0.0; 3]; n],
                revolute_axes: Vec::new(),
                leg_length_at_zero_stroke_m: vec![0.5; n],
                ..PlatformParams::default()
            };
            assert_eq!(params.validate().map_err(|e| e.to_string()), Ok(()));
            assert_eq!(params.actuator_count(), n);
            let mut short = params.clone();
            short.platform_joints_m.pop();
            let err = short.validate().unwrap_err().to_string();
            assert!(
                err.contains("platform.platform_joints_m") && err.contains(&format!("exactly {n}")),
                "{err}"
            );
            let axes = PlatformParams {
                revolute_axes: vec![[1.0, 0.0, 0.0]; n],
                ..params
            };
            let err = axes.validate().unwrap_err().to_string();
            assert!(err.contains("platform.revolute_axes"), "{err}");
        }
    }

    #[test]
    fn wrong_joint_count_is_named() {
        let mut params = PlatformParams::default();
        params.base_joints_m.pop();
        let err = params.validate().unwrap_err().to_string();
        assert!(
            err.contains("platform.base_joints_m") && err.contains("exactly 3"),
            "{err}"
        );
    }
}
