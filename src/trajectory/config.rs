//! The scenario file's `[trajectory]` section: the kind, the septic move's ends, the Fourier
//! series (`[trajectory.fourier]`), and their validation. Held here, beside the kinds, so the
//! scenario file only embeds it.

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};

use super::fourier::{Fourier, MAX_HARMONICS};
use super::reference::Trajectory;
use super::septic::{Septic, PAPER_DURATION, PAPER_END, PAPER_START};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryConfig {
    /// Which trajectory the run follows; left out of a written file when septic, so a septic
    /// scenario writes as it did before the Fourier kind existed.
    #[serde(skip_serializing_if = "TrajectoryKind::is_septic")]
    pub kind: TrajectoryKind,
    /// Septic move: [z (m), phi_x, phi_y, phi_z (deg)].
    pub start: [f64; 4],
    pub end: [f64; 4],
    /// Length of the move of either kind (s).
    pub duration: f64,
    /// The Fourier kind's series (`[trajectory.fourier]`), required by `kind = "fourier"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fourier: Option<FourierConfig>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryKind {
    /// The septic rest-to-rest move from `start` to `end` (paper Section 2.3).
    #[default]
    Septic,
    /// A windowed Fourier series per axis ([`Fourier`]; docs/excitation.md).
    Fourier,
}

impl TrajectoryKind {
    fn is_septic(&self) -> bool {
        *self == TrajectoryKind::Septic
    }
}

/// Highest harmonic frequency H f a Fourier trajectory may ask for (Hz): far above it the
/// reference is faster than the actuators and the 1 kHz control period follow.
pub const MAX_FOURIER_FREQUENCY: f64 = 10.0;
/// Bound on every Fourier coefficient a_il, b_il (m/s, deg/s).
pub const MAX_FOURIER_COEFFICIENT: f64 = 1000.0;
/// Window ramp of a Fourier trajectory that gives none (s).
pub const DEFAULT_FOURIER_RAMP: f64 = 1.0;

/// `[trajectory.fourier]`: x_i(t) = x_i0 + W(t) sum_l (a_il/(w l)) sin(w l t) -
/// (b_il/(w l)) cos(w l t), in a scenario file's units (docs/excitation.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FourierConfig {
    /// x_0: the pose at both ends and the series' mean, [z (m), phi_x, phi_y, phi_z (deg)].
    #[serde(default = "paper_start")]
    pub centre: [f64; 4],
    /// f = w / (2 pi) (Hz).
    pub base_frequency: f64,
    pub harmonics: usize,
    /// a_il, b_il: one row per axis, `harmonics` entries each (m/s for z, deg/s for the angles).
    pub a: [Vec<f64>; 4],
    pub b: [Vec<f64>; 4],
    /// Each of the window's two ramps (s).
    #[serde(default = "default_ramp")]
    pub ramp: f64,
}

fn paper_start() -> [f64; 4] {
    PAPER_START
}

fn default_ramp() -> f64 {
    DEFAULT_FOURIER_RAMP
}

impl FourierConfig {
    /// The series in SI units (angles and their coefficients from degrees) over `duration`.
    pub fn to_fourier(&self, duration: f64) -> Fourier {
        let si = |i: usize, v: f64| if i == 0 { v } else { v.to_radians() };
        let mut f = Fourier::at_rest(
            Vector4::from_fn(|i, _| si(i, self.centre[i])),
            self.base_frequency,
            self.harmonics,
            duration,
            self.ramp,
        );
        for i in 0..4 {
            for l in 0..self.harmonics.min(MAX_HARMONICS) {
                f.a[i][l] = si(i, self.a[i][l]);
                f.b[i][l] = si(i, self.b[i][l]);
            }
        }
        f
    }

    /// The config of a series (SI, as [`Self::to_fourier`] reads it back).
    pub fn from_fourier(f: &Fourier) -> Self {
        let deg = |i: usize, v: f64| if i == 0 { v } else { v.to_degrees() };
        let h = f.harmonics;
        let row = |c: &[[f64; MAX_HARMONICS]; 4], i: usize| -> Vec<f64> {
            c[i][..h].iter().map(|&v| deg(i, v)).collect()
        };
        Self {
            centre: std::array::from_fn(|i| deg(i, f.centre[i])),
            base_frequency: f.base_frequency(),
            harmonics: h,
            a: std::array::from_fn(|i| row(&f.a, i)),
            b: std::array::from_fn(|i| row(&f.b, i)),
            ramp: f.ramp,
        }
    }
}

impl TrajectoryConfig {
    /// The septic move from `start` to `end` in SI units (angles converted from degrees).
    pub fn septic(&self) -> Septic {
        Septic::from_degrees(self.start, self.end, self.duration)
    }

    /// The trajectory of the configured kind, in SI units.
    pub fn trajectory(&self) -> Trajectory {
        match (self.kind, &self.fourier) {
            (TrajectoryKind::Fourier, Some(f)) => f.to_fourier(self.duration).into(),
            // Validation refuses a Fourier kind without its table.
            _ => self.septic().into(),
        }
    }

    /// Checks `[trajectory]`; an error names the key and the allowed range.
    pub fn validate(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range_open_closed("trajectory.duration", self.duration, 0.0, 3600.0)?;
        c.finite_array("trajectory.start", &self.start)?;
        c.finite_array("trajectory.end", &self.end)?;
        let f = match (self.kind, &self.fourier) {
            (TrajectoryKind::Septic, None) => return Ok(()),
            (TrajectoryKind::Septic, Some(_)) => {
                return Err(c.invalid(
                    "trajectory.fourier",
                    "is given but trajectory.kind is \"septic\"; set kind = \"fourier\"",
                ))
            }
            (TrajectoryKind::Fourier, None) => {
                return Err(c.invalid(
                    "trajectory.fourier",
                    "is missing; kind = \"fourier\" needs a [trajectory.fourier] table",
                ))
            }
            (TrajectoryKind::Fourier, Some(f)) => f,
        };
        c.finite_array("trajectory.fourier.centre", &f.centre)?;
        c.int_range(
            "trajectory.fourier.harmonics",
            f.harmonics,
            1,
            MAX_HARMONICS,
        )?;
        c.range_open_closed(
            "trajectory.fourier.base_frequency",
            f.base_frequency,
            0.0,
            MAX_FOURIER_FREQUENCY / f.harmonics as f64,
        )
        .map_err(|e| {
            e.noted("Hz; the highest harmonic, harmonics x base_frequency, at most 10 Hz")
        })?;
        c.range_open_closed("trajectory.fourier.ramp", f.ramp, 0.0, 0.5 * self.duration)
            .map_err(|e| e.noted("s; the two ramps fit in trajectory.duration"))?;
        for (name, rows) in [("a", &f.a), ("b", &f.b)] {
            for (i, row) in rows.iter().enumerate() {
                let key = format!("trajectory.fourier.{name}[{i}]");
                if row.len() != f.harmonics {
                    return Err(c.invalid(
                        &key,
                        format!(
                            "has {} entries; must have harmonics = {}",
                            row.len(),
                            f.harmonics
                        ),
                    ));
                }
                let m = MAX_FOURIER_COEFFICIENT;
                c.each(&key, row, |c, k, v| c.range_closed(k, v, -m, m))?;
            }
        }
        Ok(())
    }
}

impl Default for TrajectoryConfig {
    /// The paper's move (Eq. 33 corrected), as [`Septic::paper`].
    fn default() -> Self {
        Self {
            kind: TrajectoryKind::Septic,
            start: PAPER_START,
            end: PAPER_END,
            duration: PAPER_DURATION,
            fourier: None,
        }
    }
}
