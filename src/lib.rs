//! # upsps-twin
//!
//! A physics-validated digital twin of the 3UPS-PS parallel robot of "A PD Computed Torque
//! Control Method with Online Self-gain Tuning for a 3UPS-PS Parallel Robot".
//!
//! The pipeline, in the order the dependencies run (each module uses only those above it):
//!
//! | module | holds |
//! |---|---|
//! | [`config`] | reading config files; the error that names file, key and allowed range |
//! | [`robot`] | parameters, the immutable [`robot::RobotModel`] and its workspace [`robot::ModelData`]; kinematics (paper 2.1), dynamics (2.2), names |
//! | [`trajectory`] | the septic rest-to-rest reference and the corrected move of Eq. 33 (paper 2.3) |
//! | [`export`] | the URDF and MJCF generated from the parameters |
//! | [`control`] | CTC (paper 3.1, Eq. 43), its GA self-tuning (3.2), open-loop feedforward |
//! | [`plant`] | the analytic plant (RK4) and the rapier3d plant; friction, disturbance, mismatch |
//! | [`run`] | scenario files, assembly, the closed loop, sensor, recorder trait, metrics, outcome |
//! | [`record`] | recorders: MCAP for Foxglove and Rerun, CSV trace, in-memory series; `inspect` |
//! | [`identify`] | measured runs in: inertial and friction parameters identified, runs replayed against the model |
//! | [`experiments`] | CTC vs GA-CTC (paper Section 4) with plots, studies, the bench |
//!
//! The command line (`src/bin/upsps-twin/`) parses, calls these, and prints.

pub mod config;
pub mod control;
pub mod experiments;
pub mod export;
pub mod identify;
pub mod plant;
pub mod record;
pub mod robot;
pub mod run;
pub mod trajectory;
