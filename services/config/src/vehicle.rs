//! Placeholder, replaced by the owner of this section.

use serde::Deserialize;

use crate::ConfigError;

/// Placeholder.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {}

impl VehicleParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        Ok(())
    }
}
