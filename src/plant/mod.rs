//! Plants: what the controller drives. Each integrates its own physics and reports the measured
//! platform state; none knows which controller drives it.
//!
//! - [`analytic`]: the virtual-work model integrated with RK4 (the paper's simulation).
//! - [`rapier`]: the "true" plant, rapier3d bodies and joints built from the generated URDF.
//! - [`imperfections`]: friction, disturbance and parameter mismatch shared by both.
//! - [`payload`]: timed plant events, a point payload fixed to the platform from a time on.

pub mod analytic;
pub mod build_error;
pub mod imperfections;
pub mod interface;
pub mod payload;
pub mod rapier;

pub use build_error::{PlantBuildError, UnfitUrdf};
pub use interface::{Plant, PlantError, Telemetry};
