//! # EFDS configuration
//!
//! One TOML file (`config/default.toml` is the built-in default) parsed into typed
//! structs. Unknown keys are rejected by name; every value is range-checked by
//! [`Config::validate`] with a message naming the key, the value and what is allowed.
//! Units are in the key names. Every section may be left out, and then takes the
//! documented defaults of its `Default` implementation, which equal `config/default.toml`.

pub mod check;
pub mod input;
pub mod mca;
pub mod pipeline;
pub mod platform;
pub mod plc_sim;
pub mod recording;
pub mod road;
mod section;
pub mod telemetry;
pub mod vehicle;
pub mod watchdog;

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use input::{HapticsOutput, HapticsParams, InputParams, LaneDepartureParams};
pub use mca::McaParams;
pub use pipeline::{
    PipelineParams, PlacementParams, PlcFormat, PlcLinkParams, PolicyName, ProcessPlacement,
    SupervisorParams,
};
pub use platform::PlatformParams;
pub use plc_sim::PlcSimParams;
pub use recording::RecordingParams;
pub use road::{ObstacleParams, ObstacleTracks, RoadClassName, RoadParams};
pub use telemetry::{TelemetryFormat, TelemetryParams};
pub use vehicle::{SteeringParams, TwoTrackParams, VehicleModelKind, VehicleParams, VehicleSource};
pub use watchdog::WatchdogParams;

/// A config that could not be read, parsed or accepted.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("config file {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (names the key and the line).
        message: String,
    },
    /// A value is out of range or inconsistent with another.
    #[error("config key `{key}` = {value} is not allowed: expected {allowed}")]
    Invalid {
        /// The full key, e.g. `watchdog.max_speed_m_s`.
        key: String,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl ConfigError {
    /// The key an invalid value was found at (`None` for read and parse errors).
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigError::Invalid { key, .. } => Some(key),
            ConfigError::Read { .. } | ConfigError::Parse { .. } => None,
        }
    }

    /// An invalid value.
    pub fn invalid(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The whole configuration of a pipeline.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Rates, service names, memory locking.
    pub pipeline: PipelineParams,
    /// CPU, policy and priority of each process.
    pub placement: PlacementParams,
    /// The supervisor's own timing.
    pub supervisor: SupervisorParams,
    /// The driver input.
    pub input: InputParams,
    /// The vehicle model.
    pub vehicle: VehicleParams,
    /// The motion-cueing algorithm.
    pub mca: McaParams,
    /// The platform mechanism and its stroke limits.
    pub platform: PlatformParams,
    /// The watchdog's limits and ramps.
    pub watchdog: WatchdogParams,
    /// The UDP link to the PLC.
    pub plc: PlcLinkParams,
    /// The PLC simulator (used when `plc.simulated = true`, and by `plc-sim` itself).
    pub plc_sim: PlcSimParams,
    /// The road under the vehicle.
    pub road: RoadParams,
    /// The telemetry stream the vehicle stage follows with `vehicle.source = "telemetry"`.
    pub telemetry: TelemetryParams,
    /// The run's recording and live view.
    pub recording: RecordingParams,
}

impl Config {
    /// Parse a config from TOML text; `origin` names the source in messages.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, ConfigError> {
        let config: Config = toml::from_str(text).map_err(|err| ConfigError::Parse {
            path: origin.to_path_buf(),
            message: err.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Read, parse and validate a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Check every value and the consistency between sections.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.pipeline.validate()?;
        self.placement.validate()?;
        self.supervisor.validate()?;
        self.input.validate()?;
        self.vehicle.validate()?;
        self.mca.validate()?;
        self.platform.validate()?;
        self.watchdog.validate()?;
        self.plc.validate()?;
        self.plc_sim.validate()?;
        self.road.validate()?;
        self.telemetry.validate()?;
        self.recording.validate()?;
        self.validate_across_sections()
    }

    fn validate_across_sections(&self) -> Result<(), ConfigError> {
        let stroke_range_m = self.platform.stroke_max_m - self.platform.stroke_min_m;
        if 2.0 * self.watchdog.stroke_margin_m >= stroke_range_m {
            return Err(ConfigError::invalid(
                "watchdog.stroke_margin_m",
                self.watchdog.stroke_margin_m,
                format!(
                    "less than half the stroke range platform.stroke_max_m - platform.stroke_min_m = {stroke_range_m} m"
                ),
            ));
        }
        let input_period_ms = f64::from(self.pipeline.input_period_ms);
        if self.watchdog.driver_input_stale_ms < 3.0 * input_period_ms {
            return Err(ConfigError::invalid(
                "watchdog.driver_input_stale_ms",
                self.watchdog.driver_input_stale_ms,
                format!(
                    "at least 3 input periods, 3 × pipeline.input_period_ms = {} ms",
                    3.0 * input_period_ms
                ),
            ));
        }
        // With real hardware, motion starts only on an operator's start.
        if self.supervisor.auto_start && !self.plc.simulated {
            return Err(ConfigError::invalid(
                "supervisor.auto_start",
                true,
                "false when plc.simulated = false (with real hardware, motion starts only on an operator start: efds-operator start)",
            ));
        }
        // A second publisher on the model services is a test rig's, never a real one's.
        if self.pipeline.fault_injection_publishers && !self.plc.simulated {
            return Err(ConfigError::invalid(
                "pipeline.fault_injection_publishers",
                true,
                "false when plc.simulated = false (a real rig's model services admit one publisher each)",
            ));
        }
        if self.watchdog.max_tilt_rad() >= std::f64::consts::FRAC_PI_2 {
            return Err(ConfigError::invalid(
                "watchdog.max_tilt_deg",
                self.watchdog.max_tilt_deg,
                "less than 90",
            ));
        }
        Ok(())
    }

    /// The tick period in seconds.
    pub fn tick_period_s(&self) -> f64 {
        f64::from(self.pipeline.tick_period_us) * 1e-6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_toml() -> String {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/default.toml");
        std::fs::read_to_string(path).expect("config/default.toml is readable")
    }

    #[test]
    fn default_toml_parses_and_equals_the_built_in_defaults() {
        let config = Config::from_toml_str(&default_toml(), Path::new("default.toml"))
            .expect("default.toml is valid");
        assert_eq!(config, Config::default());
        Config::default()
            .validate()
            .expect("built-in defaults are valid");
    }

    #[test]
    fn auto_start_with_a_real_plc_is_refused() {
        let mut config = Config::default();
        config.plc.simulated = false;
        let err = config.validate().unwrap_err();
        assert_eq!(err.key(), Some("supervisor.auto_start"), "{err}");
        config.supervisor.auto_start = false;
        config
            .validate()
            .expect("an operator-started real rig is valid");
    }

    #[test]
    fn fault_injection_publishers_with_a_real_plc_are_refused() {
        let mut config = Config::default();
        config.supervisor.auto_start = false;
        config.plc.simulated = false;
        config.pipeline.fault_injection_publishers = true;
        let err = config.validate().unwrap_err();
        assert_eq!(
            err.key(),
            Some("pipeline.fault_injection_publishers"),
            "{err}"
        );
        config.plc.simulated = true;
        config
            .validate()
            .expect("a simulated test rig may have them");
    }

    #[test]
    fn unknown_key_is_named() {
        let err = Config::from_toml_str("[watchdog]\nmax_sped_m_s = 1.0\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_sped_m_s"), "{err}");
    }

    #[test]
    fn unknown_section_is_named() {
        let err = Config::from_toml_str("[watchdgo]\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("watchdgo"), "{err}");
    }

    #[test]
    fn wrong_type_is_named() {
        let err = Config::from_toml_str(
            "[pipeline]\ntick_period_us = \"1ms\"\n",
            Path::new("x.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("tick_period_us"), "{err}");
    }

    #[test]
    fn margin_larger_than_half_the_stroke_is_rejected() {
        let mut config = Config::default();
        config.watchdog.stroke_margin_m = 0.2;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("watchdog.stroke_margin_m"), "{err}");
    }
}
