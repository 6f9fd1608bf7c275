//! Solver settings of the rapier plant: scenario section `[rapier]`.
//!
//! The defaults (1 rapier step of 6 solver sub-steps x 2 PGS sweeps per 1 ms period) are the
//! measured compromise of issue 3: loop-closure errors of 1e-8 m, open-loop divergence from the
//! analytic plant of a few 1e-5 (m, rad) over 0.5 s, and a frictionless closed loop under the
//! paper's gains that stays bounded (Kd dt = 2 makes it marginally stable; fewer total
//! sub-steps let rapier's symplectic Euler tip it over). See the bench `benches/rapier.rs`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::build::Articulation;
use crate::error::ConfigError;

/// Solver settings of the rapier plant (scenario section `[rapier]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RapierSettings {
    /// Rapier steps per control period.
    pub substeps: usize,
    /// Rapier's `num_solver_iterations`: solver sub-steps inside one rapier step.
    pub solver_iterations: usize,
    /// Rapier's `num_internal_pgs_iterations`: PGS sweeps per solver sub-step.
    pub pgs_iterations: usize,
    /// Rapier's `num_internal_stabilization_iterations` (position-error correction sweeps).
    pub stabilization_iterations: usize,
    /// Impulse joints everywhere, or the tree as a multibody (see [`Articulation`]).
    pub articulation: Articulation,
    /// How the limb friction law enters rapier (see [`LimbFriction`]).
    pub limb_friction: LimbFriction,
    /// A URDF file to build from instead of the one generated from the robot parameters.
    pub urdf: Option<PathBuf>,
}

/// How the smoothed Coulomb + viscous limb friction of MODEL.md 8,
/// f(v) = -(F_c tanh(v / v_c) + c v), is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LimbFriction {
    /// Its linearisation at v = 0, -(F_c / v_c + c) v, as an implicit velocity motor on each
    /// prismatic joint (solved inside rapier's constraint solver), plus the rest,
    /// F_c (v / v_c - tanh(v / v_c)), as an explicit force. Exact at constant velocity, and
    /// stable: the law's slope at rest (1000 N s/m by default) is too stiff for explicit forces
    /// at the 1 ms period under the paper's CTC gains.
    #[default]
    Split,
    /// The whole law as explicit forces at the start of each rapier step (the analytic plant's
    /// form); unstable in closed loop with the default friction and the paper's gains.
    Forces,
}

impl Default for RapierSettings {
    fn default() -> Self {
        Self {
            substeps: 1,
            solver_iterations: 6,
            pgs_iterations: 2,
            stabilization_iterations: 1,
            articulation: Articulation::Impulse,
            limb_friction: LimbFriction::Split,
            urdf: None,
        }
    }
}

impl RapierSettings {
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (field, v, max) in [
            ("rapier.substeps", self.substeps, 1000),
            ("rapier.solver_iterations", self.solver_iterations, 1000),
            ("rapier.pgs_iterations", self.pgs_iterations, 1000),
        ] {
            if v == 0 || v > max {
                return Err(ConfigError::Invalid {
                    file: origin.to_string(),
                    field: field.to_string(),
                    msg: format!("is {v}; allowed range [1, {max}]"),
                });
            }
        }
        if self.stabilization_iterations > 1000 {
            return Err(ConfigError::Invalid {
                file: origin.to_string(),
                field: "rapier.stabilization_iterations".into(),
                msg: format!(
                    "is {}; allowed range [0, 1000]",
                    self.stabilization_iterations
                ),
            });
        }
        Ok(())
    }
}
