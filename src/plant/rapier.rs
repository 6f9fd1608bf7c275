//! The rapier3d "true" plant, built at run time from the generated URDF. Implemented in issue 3.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Solver settings of the rapier plant (scenario section `[rapier]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RapierSettings {}

impl RapierSettings {
    pub fn validate(&self, _origin: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
