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
    /// The measured limb lengths on the uniform grid, untrimmed: sample k is `edge + k` here.
    /// The Coulomb columns' rates come from them, at the bandwidth each sample allows
    /// ([`super::coulomb`]).
    pub q_measured: Vec<Vector4<f64>>,
    pub edge: usize,
}

impl Samples {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}
