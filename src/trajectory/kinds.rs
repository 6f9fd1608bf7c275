//! The one type the loop takes whatever the trajectory's kind ([`Trajectory`]): an enum, so
//! evaluation is a match, not a call through a pointer, and never allocates.

use super::fourier::Fourier;
use super::reference::Reference;
use super::septic::Septic;

/// A reference trajectory of any kind; each starts and ends at rest and is constant outside
/// [0, duration].
// Inline, not boxed: a run builds one trajectory and evaluates it every period; a box would
// cost a pointer chase per evaluation and the Copy the callers rely on.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trajectory {
    Septic(Septic),
    Fourier(Fourier),
}

impl Trajectory {
    pub fn eval(&self, t: f64) -> Reference {
        match self {
            Trajectory::Septic(s) => s.eval(t),
            Trajectory::Fourier(f) => f.eval(t),
        }
    }

    /// Length of the move (s).
    pub fn duration(&self) -> f64 {
        match self {
            Trajectory::Septic(s) => s.duration,
            Trajectory::Fourier(f) => f.duration,
        }
    }
}

impl From<Septic> for Trajectory {
    fn from(s: Septic) -> Self {
        Trajectory::Septic(s)
    }
}

impl From<Fourier> for Trajectory {
    fn from(f: Fourier) -> Self {
        Trajectory::Fourier(f)
    }
}
