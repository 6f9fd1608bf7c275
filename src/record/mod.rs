//! Run recording. Every run is stored as MCAP (see [`mcap_writer`]); the simulation loop only
//! sees the [`Recorder`] trait.

pub mod trace;

use nalgebra::{Isometry3, Vector4};

use crate::control::ControlOutput;
use crate::metrics::Summary;
use crate::plant::Telemetry;
use crate::robot::State;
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
    /// World poses of the links ([`crate::robot::kinematics::LINK_NAMES`]).
    pub link_poses: [Isometry3<f64>; 10],
}

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{file}: {msg}")]
    Write { file: String, msg: String },
}

/// A sink for a run's data.
pub trait Recorder {
    /// Called once per recorded control period, in time order.
    fn record(&mut self, sample: &StepSample) -> Result<(), RecordError>;
    /// Called exactly once at the end, whether the run completed or failed.
    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError>;
}

/// Records nothing (benchmarks, studies without MCAP).
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn record(&mut self, _sample: &StepSample) -> Result<(), RecordError> {
        Ok(())
    }
    fn finish(&mut self, _summary: &Summary) -> Result<(), RecordError> {
        Ok(())
    }
}
