//! What a trajectory gives the loop at one instant ([`Reference`]), and the one type the loop
//! takes whatever the kind ([`Trajectory`]): an enum, so evaluation is a match, not a call
//! through a pointer, and never allocates.

use nalgebra::Vector4;

use super::fourier::Fourier;
use super::septic::Septic;

/// Desired position, velocity and acceleration at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub x: Vector4<f64>,
    pub xd: Vector4<f64>,
    pub xdd: Vector4<f64>,
}

/// A reference trajectory of any kind; each starts and ends at rest and is constant outside
/// [0, duration].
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
