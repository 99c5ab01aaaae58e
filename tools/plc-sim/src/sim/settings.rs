//! What the simulator is told about the rig and the link.

use super::*;

/// The datagram format the simulator listens for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireFormat {
    /// Protocol v1.
    V1,
    /// The dissertation's bare strokes.
    Bare,
}

impl WireFormat {
    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            WireFormat::V1 => "v1",
            WireFormat::Bare => "bare",
        }
    }
}

/// Everything the simulator needs to know about the rig and the link.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// The datagram format.
    pub format: WireFormat,
    /// The rig's actuators, 1..=6.
    pub actuator_count: usize,
    /// Stroke at the retracted end, m.
    pub stroke_min_m: f64,
    /// Stroke at the extended end, m.
    pub stroke_max_m: f64,
    /// The host's nominal datagram period, ns.
    pub nominal_period_ns: u64,
    /// The simulator's own parameters.
    pub params: PlcSimParams,
    /// The rig's geometry (for the judge's own attitude of the strokes).
    pub platform: PlatformParams,
}

impl SimSettings {
    /// From a validated config: `[plc].format`, `[platform]`, `pipeline.tick_period_us`,
    /// `[plc_sim]`.
    pub fn from_config(config: &Config) -> Self {
        Self {
            format: match config.plc.format {
                PlcFormat::V1 => WireFormat::V1,
                PlcFormat::Bare => WireFormat::Bare,
            },
            actuator_count: config.platform.actuator_count(),
            stroke_min_m: config.platform.stroke_min_m,
            stroke_max_m: config.platform.stroke_max_m,
            nominal_period_ns: u64::from(config.pipeline.tick_period_us) * 1_000,
            params: config.plc_sim.clone(),
            platform: config.platform.clone(),
        }
    }
}

/// Settings the simulator cannot run with.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// Not 1..=6 actuators.
    #[error("actuator count {0} is outside 1..=6")]
    ActuatorCount(usize),
    /// The stroke range is empty or not finite.
    #[error("stroke range {min_m}..{max_m} m is not a finite, non-empty range")]
    StrokeRange {
        /// Retracted end, m.
        min_m: f64,
        /// Extended end, m.
        max_m: f64,
    },
    /// post4: the simulated posts are the ZXH63/28-250's four with 250 mm of stroke.
    #[error(
        "a post4 rig has 4 posts of {post_stroke_m} m stroke; this one has {actuator_count} actuators of {stroke_m} m (platform.stroke_min_m..stroke_max_m)"
    )]
    Posts {
        /// The configured actuators.
        actuator_count: usize,
        /// The configured stroke range, m.
        stroke_m: f64,
        /// The simulated posts' stroke, m.
        post_stroke_m: f64,
    },
    /// A zero nominal period.
    #[error("nominal datagram period must be positive")]
    NominalPeriod,
    /// `[plc_sim]` is out of range.
    #[error(transparent)]
    Params(#[from] ConfigError),
}
