//! The immutable robot model and its algorithms, one per file (paper Section 2): each is a
//! function of ([`RobotModel`], [`ModelData`]) that names in its header where its result lands.
//!
//! | file | algorithm | result in |
//! |---|---|---|
//! | [`kinematics`] | positions, velocity Jacobians, bias accelerations (Eqs. 5-23) | `data.rot`, `legs`, `q`, `qd`, `jac` |
//! | [`dynamics`] | virtual-work M, C, G (Eqs. 24-30); inverse and forward dynamics | `data.mass`, `coriolis`, `gravity` |
//! | [`checks`] | strokes, U joints, cond(J) at a pose | returned cond(J) or [`ModelError`] |
//! | [`forward_kinematics`] | the pose from limb lengths (Newton on Eq. 6) | returned x |
//! | [`link_poses`] | world poses of every URDF link | returned poses |
//! | [`regressor`](mod@regressor) | tau = Y(x, x_dot, x_dd) theta: the columns, their names, theta of a robot file | returned block |
//! | [`states_csv`] | inverse dynamics of every row of a CSV of states | returned CSV text |
//!
//! [`params`] reads `models/robot.toml`; [`model`] holds the Model/Data pair; [`names`] the
//! names of axes, limbs and links; [`parameter_groups`] the groups of the regressor's columns
//! an estimation picks (payload, legs, friction, offsets); [`error`] the failures.

pub mod checks;
pub mod dynamics;
pub mod error;
pub mod forward_kinematics;
pub mod kinematics;
pub mod link_poses;
pub mod model;
pub mod names;
pub mod parameter_groups;
pub mod params;
pub mod regressor;
pub mod states_csv;

pub use error::ModelError;
pub use model::{ModelData, RobotModel, State, Variant};
pub use params::RobotParams;
