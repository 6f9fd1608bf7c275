//! The immutable robot model: parameters, kinematics (paper 2.1) and dynamics (paper 2.2).

pub mod dynamics;
pub mod kinematics;
pub mod model;
pub mod params;

pub use model::{ModelData, RobotModel, State, Variant};
pub use params::RobotParams;
