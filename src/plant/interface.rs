//! What every plant implements: the [`Plant`] trait, its per-period [`Telemetry`] and its
//! errors. The closed loop sees plants only through this.

use nalgebra::{Isometry3, Vector4};
use thiserror::Error;

use crate::plant::build_error::PlantBuildError;
use crate::robot::ModelError;
use crate::robot::State;

/// What a plant measures besides the state, every control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Telemetry {
    /// Limb lengths q0..q3 (m) and rates (m/s).
    pub q: Vector4<f64>,
    pub qd: Vector4<f64>,
    /// Actuator forces applied over the last period (N).
    pub tau: Vector4<f64>,
    /// Prismatic friction forces over the last period, along each limb (N).
    pub friction: Vector4<f64>,
    /// Disturbance wrench [f_z, n_x, n_y, n_z] applied at A0 at the start of the last period.
    pub disturbance: Vector4<f64>,
    /// Largest distance between a leg's piston tip and its platform point (m); 0 for plants
    /// whose loops are closed by construction.
    pub closure_error: f64,
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlantError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("loop-closure error {error:.3e} m at leg {leg} exceeds the bound {bound:.1e} m (scenario field limits.max_closure_error)")]
    Closure { leg: usize, error: f64, bound: f64 },
    #[error("plant diverged: {what} is not finite at t = {t:.4} s")]
    Diverged { what: String, t: f64 },
    /// Boxed: building fails once, before a run, while every step returns this type.
    #[error("cannot build the plant: {0}")]
    Build(Box<PlantBuildError>),
}

impl From<PlantBuildError> for PlantError {
    fn from(e: PlantBuildError) -> Self {
        PlantError::Build(Box::new(e))
    }
}

/// Refuses a non-finite actuator force before a plant integrates it (both plants use it).
pub fn check_forces(tau: &nalgebra::Vector4<f64>, t: f64) -> Result<(), PlantError> {
    match (0..4).find(|&i| !tau[i].is_finite()) {
        Some(i) => Err(PlantError::Diverged {
            what: format!("actuator force tau{i} = {}", tau[i]),
            t,
        }),
        None => Ok(()),
    }
}

/// A simulated robot stepped at the control period with zero-order-hold forces.
pub trait Plant {
    /// Short name used in files and tables (`analytic`, `rapier`).
    fn name(&self) -> &'static str;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// The measured platform state x, x_dot.
    fn state(&self) -> State;
    /// Advances one control period with actuator forces `tau` held constant.
    fn step(&mut self, tau: &Vector4<f64>) -> Result<(), PlantError>;
    /// Measurements of the last period.
    fn telemetry(&self) -> Telemetry;
    /// World poses of the links, in the order of [`crate::robot::names::LINK_NAMES`].
    fn link_poses(&self) -> [Isometry3<f64>; 10];
}
