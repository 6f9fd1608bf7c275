//! Controllers. A controller sees only the reference and the measured state, and emits actuator
//! forces (the Drake seam): any plant can stand behind it.
//!
//! - [`ctc`]: computed torque control with fixed PD gains (paper Section 3.1, Eq. 43).
//! - [`ga`]: the same law with gains tuned online by a genetic algorithm (Section 3.2).
//! - [`feedforward`]: open-loop inverse-dynamics forces along the reference (validation).
//! - [`oracle`]: CTC on the plant's true model, switching with its events (a yardstick).
//! - [`online_model`]: the CTC law's model taken in place from an online estimate.

pub mod controller;
pub mod ctc;
pub mod feedforward;
pub mod ga;
pub mod online_model;
pub mod oracle;

pub use controller::{ControlOutput, Controller};
