//! Reference trajectories, one kind per file, behind the one type the loop takes
//! ([`Trajectory`]; docs/model.md, Trajectory):
//!
//! | file | kind | scenario `[trajectory] kind` |
//! |---|---|---|
//! | [`septic`] | the septic rest-to-rest move (paper Section 2.3, Eqs. 31-33) | `"septic"` (default) |
//! | [`fourier`] | a windowed finite Fourier series per axis, for excitation | `"fourier"` |
//! | [`config`] | the scenario file's `[trajectory]` section and its checks | |
//! | [`reference`] | [`Reference`] (x, x_dot, x_dd at one instant) and [`Trajectory`] | |

pub mod config;
pub mod fourier;
pub mod reference;
pub mod septic;

pub use fourier::{Fourier, MAX_HARMONICS};
pub use reference::{Reference, Trajectory};
pub use septic::{septic_shape, Septic, PAPER_DURATION, PAPER_END, PAPER_START};
