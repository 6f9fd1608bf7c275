//! An in-memory trace of a run (time series for plots and comparisons), preallocated so that
//! recording never allocates inside the loop.

use super::{RecordError, Recorder, StepSample};
use crate::metrics::Summary;

/// One recorded control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TraceSample {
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
pub struct TraceRecorder {
    pub samples: Vec<TraceSample>,
    pub summary: Option<Summary>,
}

impl TraceRecorder {
    /// Room for `capacity` samples (a run of n steps records n + 1 / decimation).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: Vec::with_capacity(capacity),
            summary: None,
        }
    }
}

impl Recorder for TraceRecorder {
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.samples.push(TraceSample {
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

/// Forwards every call to two recorders (e.g. a trace and an MCAP writer).
pub struct Tee<'a> {
    pub first: &'a mut dyn Recorder,
    pub second: &'a mut dyn Recorder,
}

impl Recorder for Tee<'_> {
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.first.record(s)?;
        self.second.record(s)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        let a = self.first.finish(summary);
        let b = self.second.finish(summary);
        a.and(b)
    }
}
