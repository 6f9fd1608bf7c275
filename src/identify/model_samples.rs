//! Model samples along a measured run, (t, x, x_dot, x_dd, tau), as
//! [`super::measured::MeasuredRun::samples`] makes them for the fit and the replay.

use nalgebra::Vector4;

/// Model samples along a run: (t, x, x_dot, x_dd, tau), equal lengths.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    pub t: Vec<f64>,
    pub x: Vec<Vector4<f64>>,
    pub xd: Vec<Vector4<f64>>,
    pub xdd: Vec<Vector4<f64>>,
    pub tau: Vec<Vector4<f64>>,
    /// Sampling period after resampling (s), and whether resampling was needed.
    pub dt: f64,
    pub resampled: bool,
    /// The low-pass cutoff applied to positions and forces (Hz), if any.
    pub cutoff_hz: Option<f64>,
    /// Rates from positions low-passed at [`SHARP_CUTOFF_FACTOR`] x the cutoff (the same as
    /// `xd` without filtering): the Coulomb columns' sign needs the reversals where they are,
    /// not where the smoothed rate puts them.
    pub xd_sharp: Vec<Vector4<f64>>,
}

/// The cutoff of [`Samples::xd_sharp`] relative to the main cutoff (at most a quarter of the
/// sampling rate).
pub const SHARP_CUTOFF_FACTOR: f64 = 5.0;

impl Samples {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}
