//! Online GA self-gain tuning (paper Section 3.2, Fig. 5): the CTC law of Eq. 43 whose PD gains
//! a genetic algorithm retunes every few control periods.
//!
//! Per axis j an individual is (Kp_j, Kd_j); its fitness is the tracking error that the
//! closed-loop error equation (44), e_dd + Kd e_dot + Kp e = N, predicts over a short horizon
//! from the error measured now (Eq. 46: min |e|). The choices the paper leaves open are
//! `[controller.ga]` options ([`GaSettings`]; docs/ga.md explains the defaults). The files, in
//! the order they depend on each other (each uses only those above it):
//!
//! | file | holds |
//! |---|---|
//! | [`settings`] | [`GaSettings`] (scenario section `[controller.ga]`) and its validation |
//! | [`error_equation`] | Eq. 44 sampled under the zero-order hold: one step, the spectral radius, the prediction over the horizon, the constraints and the fitness (Eq. 46) |
//! | [`algorithm`] | [`GaTuner`]: the genetic algorithm proper (Fig. 5 steps 1-4: population, selection, crossover, mutation) |
//! | [`tuner`] | [`GaCtc`]: the controller, Eq. 43 with the gains the algorithm retunes online, and the N estimate |
//!
//! No heap allocation in the control step: every array is sized in [`GaCtc::new`]. Every draw
//! comes from one ChaCha8 stream seeded from the scenario seed.

pub mod algorithm;
pub mod error_equation;
pub mod settings;
pub mod tuner;

pub use algorithm::GaTuner;
pub use error_equation::{
    error_step, fitness, penalty, predict, sampled_spectral_radius, violation, Prediction,
    INFEASIBLE,
};
pub use settings::{CarryOver, ErrorNorm, GaSettings};
pub use tuner::GaCtc;
