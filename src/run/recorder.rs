//! What the closed loop hands to a recorder: one [`StepSample`] per recorded period, then the
//! run's [`Summary`] once. The implementations (MCAP, CSV trace, in-memory series) live in
//! [`crate::record`]; the loop only sees this trait.

use nalgebra::{Isometry3, Vector4};

use crate::control::ControlOutput;
use crate::plant::Telemetry;
use crate::robot::State;
use crate::run::estimator::sample::EstimateSample;
use crate::run::outcome::Summary;
use crate::trajectory::Reference;

/// Everything known about one control period.
#[derive(Debug, Clone, Copy)]
pub struct StepSample {
    /// Simulated time (s) at the start of the period.
    pub t: f64,
    pub reference: Reference,
    /// The measured state.
    pub state: State,
    /// e = x_d - x and its rate.
    pub error: Vector4<f64>,
    pub error_rate: Vector4<f64>,
    pub control: ControlOutput,
    /// The plant's measurements (of the period that ended at t).
    pub telemetry: Telemetry,
    /// World poses of the links ([`crate::robot::names::LINK_NAMES`]); `None` when the
    /// recorder does not want them ([`Recorder::wants_link_poses`]).
    pub link_poses: Option<[Isometry3<f64>; 10]>,
    /// The online estimate of this period, when the scenario has an `[estimator]`.
    pub estimate: Option<EstimateSample>,
}

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{file}: {msg}")]
    Write { file: String, msg: String },
}

/// A sink for a run's data.
pub trait Recorder {
    /// Whether [`StepSample::link_poses`] should be filled (they cost a little per period).
    fn wants_link_poses(&self) -> bool {
        true
    }
    /// Called once per recorded control period, in time order.
    fn record(&mut self, sample: &StepSample) -> Result<(), RecordError>;
    /// Called exactly once at the end, whether the run completed or failed.
    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError>;
}

/// Records nothing (benchmarks, studies without MCAP).
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn wants_link_poses(&self) -> bool {
        false
    }
    fn record(&mut self, _sample: &StepSample) -> Result<(), RecordError> {
        Ok(())
    }
    fn finish(&mut self, _summary: &Summary) -> Result<(), RecordError> {
        Ok(())
    }
}

/// Sends every sample to two recorders (e.g. the MCAP and a trace).
pub struct Tee<'a>(pub &'a mut dyn Recorder, pub &'a mut dyn Recorder);

impl Recorder for Tee<'_> {
    fn wants_link_poses(&self) -> bool {
        self.0.wants_link_poses() || self.1.wants_link_poses()
    }

    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.0.record(s)?;
        self.1.record(s)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        // Both are finished even when the first fails.
        let a = self.0.finish(summary);
        let b = self.1.finish(summary);
        a.and(b)
    }
}
