//! The immutable robot model: parameters, kinematics (paper 2.1) and dynamics (paper 2.2).

pub mod dynamics;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod names;
pub mod params;

pub use error::ModelError;
pub use model::{ModelData, RobotModel, State, Variant};
pub use params::RobotParams;
