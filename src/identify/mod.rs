//! The twin meets data: measured runs in, the robot's inertial and friction parameters out
//! (identification), and the model's forces along a recorded run (replay).
//!
//! | file | holds |
//! |---|---|
//! | [`regressor`](mod@regressor) | tau = Y(x, x_dot, x_dd) theta: the columns, their names, theta of a robot file |
//! | [`base`] | the base parameters (pivoted QR) and the condition number of the base regressor |
//! | [`excite`] | excitation trajectories: Fourier coefficients minimising that condition number |
//! | [`excite_export`] | a scenario's motion as limb lengths and rates at the control rate (CSV) |
//! | [`excite_search`] | the excitation design's optimiser, a (1+1) evolution strategy |
//! | [`measured`] | measured runs (MCAP JointState or CSV) and their model samples |
//! | [`measured_mcap`] | the MCAP JointState reader (CDR) |
//! | [`replay`] | the model's forces along a measured run, residuals per limb and their report |
//! | [`replay_mcap`] | the replay's MCAP: the robot moving, forces measured, predicted, residual |
//! | [`signal`] | resampling, zero-phase filtering, central differences |
//! | [`estimate`] | the stacked regressor, OLS, per-actuator noise, WLS, covariance |
//! | [`physical`] | nominal fill, physical consistency, robot file, parameter distribution |
//! | [`pipeline`] | `upsps-twin identify` as a call: run in, identified robot and report out |

pub mod base;
pub mod estimate;
pub mod excite;
pub mod excite_export;
pub mod excite_search;
pub mod measured;
pub mod measured_mcap;
pub mod physical;
pub mod pipeline;
pub mod regressor;
pub mod replay;
pub mod replay_mcap;
pub mod signal;

pub use base::{base_regressor_condition, BaseParameters};
pub use measured::{MeasuredError, MeasuredRun, ReadOptions, Samples};
pub use pipeline::{identify, Identified, IdentifyOptions};
pub use regressor::{regressor, theta_from_params, LimbFriction, PARAM_NAMES};
