//! Solver settings of the rapier plant: scenario section `[rapier]`.
//!
//! The defaults (1 rapier step of 6 solver sub-steps x 2 PGS sweeps per 1-ms period, one
//! stabilization sweep, impulse joints, implicit friction) are the cheapest setting measured that
//! keeps the closed loop stable and free of force chatter under the paper's marginal gains; the
//! steps in which a leg is near rest take 7 sweeps, which its stiff friction needs. The
//! trade-off table and the ideas tried and dropped: docs/performance.md, "Rapier solver settings".

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::build::Articulation;
use crate::config::{Checker, ConfigError};

/// How close to rest (in Coulomb velocities v_c) a leg's rate makes its step use
/// [`RapierSettings::near_rest_pgs_iterations`]: there the friction's secant exceeds 1/30 of its
/// value at rest, F_c / v_c.
pub const NEAR_REST_COULOMB_VELOCITIES: f64 = 30.0;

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
    /// PGS sweeps of a step in which a leg's limb friction is stiff: its rate within
    /// [`NEAR_REST_COULOMB_VELOCITIES`] Coulomb velocities of rest (never fewer than
    /// `pgs_iterations`; impulse joints only). The friction's secant reaches F_c / v_c there, and
    /// its velocity motor between two moving bodies is not converged by 2 sweeps: the legs'
    /// friction then departs from the law near each reversal, which biased the identification
    /// (docs/rapier.md, Forces). Costs up to 1.5x the default's instructions per period (a motion
    /// with a leg always near rest), 1.26x on the identification's excitation.
    pub near_rest_pgs_iterations: usize,
    /// Impulse joints everywhere, or the tree as a multibody (see [`Articulation`]).
    pub articulation: Articulation,
    /// Implicitness theta in [0, 1] of the limb friction f(v) = -(F_c tanh(v / v_c) + c v)
    /// (docs/model.md, Friction). Each rapier step the law's secant d = -f(v) / v at the starting
    /// rate v is split: theta d becomes the damping of a force-based velocity motor on the
    /// prismatic joint, which rapier's solver applies to the end-of-step rate (implicitly), and
    /// (1 - theta) f(v) is an explicit force; both equal the law while the rate holds. Default 1
    /// (backward Euler): an explicit law's stiffness at rest destabilises the closed loop under
    /// the paper's gains (docs/performance.md, "Rapier solver settings").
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
            near_rest_pgs_iterations: 7,
            articulation: Articulation::Impulse,
            friction_theta: 1.0,
            urdf: None,
        }
    }
}

impl RapierSettings {
    /// The multibody alternative to the default (scenario `models/scenarios/rapier_multibody.toml`):
    /// the joint tree in reduced coordinates, each limb its own multibody, 1 x 3 x 2, no
    /// stabilization sweep. About the default's cost and the more faithful plant, but rapier
    /// 0.36's multibody code allocates in every step, so it is not the default under the
    /// no-allocation rule (figures: docs/performance.md).
    pub fn multibody() -> Self {
        Self {
            solver_iterations: 3,
            pgs_iterations: 2,
            stabilization_iterations: 0,
            articulation: Articulation::Multibody,
            ..Self::default()
        }
    }

    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Checker::section(origin, "rapier");
        c.int_range("substeps", self.substeps, 1, 1000)?;
        c.int_range("solver_iterations", self.solver_iterations, 1, 1000)?;
        c.int_range("pgs_iterations", self.pgs_iterations, 1, 1000)?;
        c.int_range(
            "near_rest_pgs_iterations",
            self.near_rest_pgs_iterations,
            1,
            1000,
        )?;
        c.range_closed("friction_theta", self.friction_theta, 0.0, 1.0)?;
        c.int_range(
            "stabilization_iterations",
            self.stabilization_iterations,
            0,
            1000,
        )?;
        Ok(())
    }
}
