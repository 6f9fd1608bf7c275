//! # upsps-twin
//!
//! A physics-validated digital twin of the 3UPS-PS parallel robot of "A PD Computed Torque
//! Control Method with Online Self-gain Tuning for a 3UPS-PS Parallel Robot".
//!
//! Where things live:
//! - [`robot`]: the immutable model ([`robot::RobotModel`]) and its workspace
//!   ([`robot::ModelData`]); kinematics (paper 2.1) and dynamics (paper 2.2).
//! - [`trajectory`]: the septic rest-to-rest reference (paper 2.3).
//! - [`control::ctc`]: the computed-torque law (paper 3.1, Eq. 43); [`control::ga`]: the GA tuner (3.2).
//! - [`plant::analytic`] and [`plant::rapier`]: the plants; [`plant::imperfections`]: friction,
//!   disturbance, mismatch.
//! - [`sim`]: the closed loop; [`record`]: MCAP; [`scenario`]: scenario files; [`metrics`].
//! - [`compare`]: CTC vs GA-CTC (paper Section 4) and its figures ([`plot`]).

pub mod bench;
pub mod compare;
pub mod control;
pub mod error;
pub mod export;
pub mod metrics;
pub mod plant;
pub mod plot;
pub mod record;
pub mod robot;
pub mod runner;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod trajectory;
