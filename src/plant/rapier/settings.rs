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
    /// Implicitness theta in [0, 1] of the limb friction f(v) = -(F_c tanh(v / v_c) + c v) of
    /// MODEL.md 8. Each rapier step the law's secant d = -f(v) / v at the starting rate v is
    /// split: theta d becomes the damping of a force-based velocity motor on the prismatic
    /// joint, which rapier's solver applies to the end-of-step rate (implicitly), and
    /// (1 - theta) f(v) is an explicit force; both equal the law while the rate holds.
    /// Measured (tests/rapier_plant.rs, 1 x 6 x 2): 0, the analytic plant's explicit form, follows
    /// the analytic plant in open loop to 2e-6, but in closed loop under the paper's gains
    /// (Kd dt = 2, marginally stable) the law's stiffness at rest (F_c / v_c = 1000 N s/m) pumps
    /// the period-2 mode until a limb leaves its stroke (2-5 s, also at 0.25 and 0.5); 0.75 and
    /// 1 stay stable, at an open-loop yaw divergence of 5e-4 and 6.5e-4 rad over 0.5 s
    /// (first order: a quarter with 4x the sub-steps). Default 1 (backward Euler).
    pub friction_theta: f64,
    /// A URDF file to build from instead of the one generated from the robot parameters.
    pub urdf: Option<PathBuf>,
}

impl Default for RapierSettings {
    fn default() -> Self {
        Self {
            substeps: 1,
            solver_iterations: 6,
            pgs_iterations: 2,
            stabilization_iterations: 1,
            articulation: Articulation::Impulse,
            friction_theta: 1.0,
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
        if !(0.0..=1.0).contains(&self.friction_theta) {
            return Err(ConfigError::Invalid {
                file: origin.to_string(),
                field: "rapier.friction_theta".into(),
                msg: format!("is {}; allowed range [0, 1]", self.friction_theta),
            });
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
