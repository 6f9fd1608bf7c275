//! The twin meets data: measured runs in, the robot's inertial and friction parameters out
//! (identification), and the model's forces along a recorded run (replay).
//!
//! | file | holds |
//! |---|---|
//! | [`regressor`] | tau = Y(x, x_dot, x_dd) theta: the columns, their names, theta of a robot file |
//! | [`base`] | the base parameters (pivoted QR) and the condition number of the base regressor |

pub mod base;
pub mod regressor;

pub use base::{base_regressor_condition, BaseParameters};
pub use regressor::{regressor, theta_from_params, LimbFriction, PARAM_NAMES};
