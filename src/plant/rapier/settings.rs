//! Solver settings of the rapier plant: scenario section `[rapier]`.
//!
//! The defaults (1 rapier step of 6 solver sub-steps x 2 PGS sweeps per 1 ms period, impulse
//! joints, implicit friction) are the compromise measured for issue 3 (paper scenario, CTC;
//! open loop: 0.5 s of the same forces as the analytic plant, max |dx| over the axes):
//!
//! | settings        | open loop, no friction / friction | no friction: max e > 1 s, peak tau | friction + disturbance: max e > 1 s, closure | CPU us/period |
//! |-----------------|-------------|------------------------|--------------------|-----|
//! | 1 x 4 x 4       | 3e-5 / 6e-4 | 8.2e-5, 6.7 kN         | 9.2e-4, 4e-8 m     | 56  |
//! | **1 x 6 x 2**   | 2e-5 / 7e-4 | 8.2e-5, 0.24 kN        | 9.0e-4, 5e-8 m     | 68  |
//! | 1 x 8 x 1       | 2e-5 / 4e-3 | 8.2e-5, 0.15 kN        | 1.1e-3, 1e-7 m     | 72  |
//! | 1 x 8 x 2       | 2e-5 / 4e-4 | 8.2e-5, 0.57 kN        | 8.9e-4, 3e-8 m     | 98  |
//! | multibody 1x6x2 | 2e-5 / 1e-6 | 8.2e-5, 0.15 kN        | 8.8e-4, 7e-9 m     | 219 |
//!
//! The paper's gains put the discrete closed loop on its stability boundary (Kd dt = 2: a
//! period-2 mode neither grows nor decays on an exact plant); rapier's first-order integration
//! pumps it slowly, so without friction the peak force depends on the sub-step count, and
//! fewer than 4 sub-steps (or 1 PGS sweep with 6) lose the loop within a second. With friction
//! the implicit friction damps that mode. The analytic plant for comparison: max e > 1 s
//! 8.7e-4 with friction and disturbance.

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
