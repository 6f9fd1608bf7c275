//! Reference trajectories, one kind per file, behind the one type the loop takes
//! ([`Trajectory`]; docs/model.md, Trajectory):
//!
//! | file | kind | scenario `[trajectory] kind` |
//! |---|---|---|
//! | [`septic`] | the septic rest-to-rest move (paper Section 2.3, Eqs. 31-33) | `"septic"` (default) |
//! | [`fourier`] | a windowed finite Fourier series per axis, for excitation | `"fourier"` |
//! | [`config`] | the scenario file's `[trajectory]` section and its checks | |
//! | [`kinds`] | [`Trajectory`]: any kind, the one type the loop takes | |
//! | [`mod@reference`] | [`Reference`]: x, x_dot, x_dd at one instant | |

pub mod config;
pub mod fourier;
pub mod kinds;
pub mod reference;
pub mod septic;

pub use fourier::{Fourier, MAX_HARMONICS};
pub use kinds::Trajectory;
pub use reference::Reference;
pub use septic::{septic_shape, Septic, PAPER_DURATION, PAPER_END, PAPER_START};
