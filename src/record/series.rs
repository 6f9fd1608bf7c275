//! An in-memory series of a run (time series for plots and comparisons), preallocated so that
//! recording never allocates inside the loop.

use crate::run::outcome::Summary;
use crate::run::recorder::{RecordError, Recorder, StepSample};

/// One recorded control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeriesSample {
    pub t: f64,
    /// Desired and measured x = [z, phi_x, phi_y, phi_z] (m, rad).
    pub x_d: [f64; 4],
    pub x: [f64; 4],
    /// e = x_d - x.
    pub e: [f64; 4],
    /// Gains in force (zero at the final, unactuated sample).
    pub kp: [f64; 4],
    pub kd: [f64; 4],
    /// Actuator forces (N).
    pub tau: [f64; 4],
}

/// Collects every recorded period into a vector sized once.
#[derive(Debug, Clone, Default)]
pub struct SeriesRecorder {
    pub samples: Vec<SeriesSample>,
    pub summary: Option<Summary>,
}

impl SeriesRecorder {
    /// Room for `capacity` samples (a run of n steps records n + 1 / decimation).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: Vec::with_capacity(capacity),
            summary: None,
        }
    }
}

impl Recorder for SeriesRecorder {
    fn wants_link_poses(&self) -> bool {
        false
    }

    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.samples.push(SeriesSample {
            t: s.t,
            x_d: s.reference.x.into(),
            x: s.state.x.into(),
            e: s.error.into(),
            kp: s.control.kp.into(),
            kd: s.control.kd.into(),
            tau: s.control.tau.into(),
        });
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        self.summary = Some(summary.clone());
        Ok(())
    }
}
