//! Solver settings of the rapier plant: scenario section `[rapier]`.
//!
//! The defaults (1 rapier step of 6 solver sub-steps x 2 PGS sweeps per 1 ms period, one
//! stabilization sweep, impulse joints, implicit friction) are the compromise measured for
//! issues 3 and 8 (paper scenario, CTC; open loop: 0.5 s of the same forces as the analytic
//! plant, max |dx| over the axes; cost: instructions per period of a 1-s closed-loop run, CTC
//! included, `valgrind --tool=callgrind`, load-independent):
//!
//! | rapier settings (substeps x solver x PGS, stab.) | open loop, no friction / friction | no friction: max e > 1 s, peak tau | friction + disturbance: max e > 1 s, closure | k instr/period |
//! |------------------------|---------------|-----------------|-----------------|-----|
//! | **1 x 6 x 2, 1**       | 2.0e-5 / 6.5e-4 | 8.2e-5, 0.24 kN | 9.0e-4, 5e-8 m | 519 |
//! | 1 x 6 x 2, 0           | 2.0e-5 / 1.1e-3 | 8.2e-5, 0.15 kN | 1.1e-3, 5e-8 m | 467 |
//! | 1 x 5 x 2, 0           | 2.5e-5 / 1.3e-3 | 8.2e-5, 0.15 kN | 1.2e-3, 8e-8 m | 405 |
//! | 1 x 4 x 4, 1           | 3e-5 / 6e-4     | 8.2e-5, 6.7 kN  | 9.2e-4, 4e-8 m | 447 |
//! | 1 x 4 x 4, 0           | 3.1e-5 / 7.8e-4 | 8.2e-5, 1.4 kN  | 9.0e-4, 4e-8 m | 412 |
//! | 1 x 4 x 3, 0           | 3.1e-5 / 5.2e-4 | 8.2e-5, 2.9 kN  | 9.1e-4, 6e-8 m | 378 |
//! | 1 x 8 x 1, 1           | 2e-5 / 4e-3     | 8.2e-5, 0.15 kN | 1.1e-3, 1e-7 m | 591 |
//! | 1 x 8 x 2, 1           | 2e-5 / 4e-4     | 8.2e-5, 0.57 kN | 8.9e-4, 3e-8 m | 660 |
//! | multibody 1 x 6 x 2, 1 | 2e-5 / 1e-6     | 8.2e-5, 0.15 kN | 8.8e-4, 7e-9 m | 961 |
//! | multibody 1 x 3 x 2, 0 | 4.1e-5 / 1.7e-6 | 8.2e-5, 0.15 kN | 8.8e-4, 4e-8 m | 512 |
//!
//! The analytic plant for comparison: max e > 1 s 8.7e-4 with friction and disturbance (the
//! multibody rows agree with it to 2 % on every axis, the default to 12 %). The multibody rows build each
//! limb as its own multibody (one 13-dof tree cost 219 us per period at 1 x 6 x 2, now 131);
//! [`RapierSettings::multibody`] is the last row. Fewer sub-steps than the table's lose the
//! closed loop (impulse: 1 x 4 x 2, 1 x 3 x 3, 1 x 2 x 4 within 1-5 s, friction on or off;
//! multibody: 1 x 2 x 2); the cheaper rows buy 10-27 % with a 500-Hz force chatter without
//! friction (the paper's gains put the discrete loop on its stability boundary, Kd dt = 2, and
//! the impulse joints' position correction pumps that period-2 mode) or a larger friction error.
//!
//! Tried and dropped (issue 3 notes): pinning each cylinder to the base with a spherical joint,
//! the cross carrying only the Cardan constraint, or a spherical / "swing" joint in place of the
//! Cardan joint (10-20 % cheaper, no fewer sub-steps); the period's forces all in the second of
//! two rapier steps (exact for a double integrator under the zero-order hold, but the
//! alternating joint loads break the solver); softer joints (natural frequency 1 kHz instead of
//! rapier's 1 MHz: stable at 1 x 2 x 2, 30 us, but loops open by 4-8e-6 m and the open-loop error
//! with friction grows to 3e-3..1e-2); `warmstart_joints` (bit-identical results: no effect
//! here); fat LTO with one codegen unit (within noise). Rapier 0.36 solves joints in its scalar
//! path (it packs a colour into SIMD lanes only from 64 joints; this robot has 14, and a rapier
//! patched to pack them anyway took 805 k instructions per period instead of 480 k) and
//! rebuilds every joint constraint each sub-step, about 80 k instructions per sub-step here.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::build::Articulation;
use crate::config::{Checker, ConfigError};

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
    /// The multibody alternative to the default (scenario `models/scenarios/rapier_multibody.toml`):
    /// the joint tree in reduced coordinates, each limb its own multibody, 1 x 3 x 2, no
    /// stabilization sweep. About the default's cost per period (489 k against 480 k
    /// instructions, `scripts/instructions.sh`), exact tree kinematics, and the friction's
    /// implicit damping exact (open loop with friction 1.7e-6 rad against 6.5e-4, closed loop
    /// within 2 % of the analytic plant); but rapier 0.36's multibody code
    /// allocates about 55 small buffers per step (the impulse joints: 6), which is why it is not
    /// the default under the no-allocation rule.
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
