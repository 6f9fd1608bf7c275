//! The twin meets data: measured runs in, the robot's inertial and friction parameters out
//! (identification), and the model's forces along a recorded run (replay).
//!
//! | file | holds |
//! |---|---|
//! | [`base`] | the base parameters (pivoted QR) and the condition number of the base regressor |
//! | [`excite`] | excitation trajectories: Fourier coefficients minimising that condition number |
//! | [`excite_export`] | a scenario's motion as limb lengths and rates at the control rate (CSV) |
//! | [`excite_search`] | the excitation design's optimiser, a (1+1) evolution strategy |
//! | [`measured`] | measured runs (MCAP JointState or CSV) and their model samples |
//! | [`measured_mcap`] | the MCAP JointState reader (CDR) |
//! | [`model_samples`] | model samples along a run: t, x, x_dot, x_dd, tau |
//! | [`mcap_stream`] | an MCAP file record by record, a chunk at a time (bounded memory) |
//! | [`run_memory`] | the memory a run needs, checked against the memory free before the read |
//! | [`replay`] | the model's forces along a measured run, residuals per limb and their report |
//! | [`report_file`] | the figures an identification report hands on (friction, noise), read back |
//! | [`replay_mcap`] | the replay's MCAP: the robot moving, forces measured, predicted, residual |
//! | [`signal`] | resampling, zero-phase filtering, central differences |
//! | [`coulomb`] | the Coulomb columns as the filtered forces saw them, and their variance |
//! | [`estimate`] | the streamed, weighted maximum a posteriori fit of the estimated set |
//! | [`prior`] | the prior: the robot file's values, a standard deviation per group |
//! | [`consistent`] | physical consistency by construction (log-Cholesky), Levenberg-Marquardt |
//! | [`covariance`] | the sandwich covariance from the residual as it is (batch means) |
//! | [`spectrum`] | the cutoff and the sensor noise from the run's spectra |
//! | [`weights`] | the noise that reaches each sample's forces: the fit's weights |
//! | [`physical`] | nearest consistent set, the robot file of theta |
//! | [`distribution`] | the distribution of the estimated physical parameters a study draws from |
//! | [`pipeline`] | `upsps-twin identify` as a call: run in, identified robot and report out |
//!
//! The regressor (tau = Y theta) and the parameter groups live in [`crate::robot`] (`regressor`,
//! `parameter_groups`), where the online estimator of a run reads them too.

pub mod base;
pub mod consistent;
pub mod coulomb;
pub mod covariance;
pub mod distribution;
pub mod estimate;
pub mod excite;
pub mod excite_export;
pub mod excite_search;
pub mod mcap_stream;
pub mod measured;
pub mod measured_mcap;
pub mod model_samples;
pub mod physical;
pub mod pipeline;
pub mod prior;
pub mod replay;
pub mod replay_mcap;
pub mod report_file;
pub mod run_memory;
pub mod signal;
pub mod spectrum;
pub mod weights;

pub use base::{base_regressor_condition, BaseParameters};
pub use measured::{MeasuredError, MeasuredRun, ReadOptions, Samples};
pub use pipeline::{identify, Identified, IdentifyOptions};
