//! The online parameter estimator of a run (docs/online.md): the platform's inertial
//! parameters and the limb friction, updated every control period from the measured limb
//! lengths and the commanded forces, and optionally handed to the controller
//! (`[controller] model = "online"`).
//!
//! | file | holds |
//! |---|---|
//! | [`settings`] | the `[estimator]` section and its checks |
//! | [`causal_filter`] | the causal low-pass and differences, their delay |
//! | [`parameter_filter`] | the Kalman and RLS recursions, bounded covariance |
//! | [`online`] | the estimator: measurement to regression to a consistent estimate |
//! | [`guard`] | what the controller is handed: start, rate limit, fallback |
//! | [`significance`] | whether the data show a group away from the prior |
//! | [`sample`] | what is recorded and summarised of the estimate |
//! | [`settling`] | when an estimate settles within a tolerance of a value |

pub mod causal_filter;
pub mod guard;
pub mod online;
pub mod parameter_filter;
pub mod sample;
pub mod settings;
pub mod settling;
pub mod significance;
