//! Online GA self-gain tuning (paper Section 3.2, Fig. 5). Implemented in issue 5.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Settings of the GA tuner (scenario section `[controller.ga]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct GaSettings {}

impl GaSettings {
    pub fn validate(&self, _origin: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
