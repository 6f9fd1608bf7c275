//! Run recording. Every run is stored as MCAP (see [`mcap_writer`]); the simulation loop only
//! sees the [`Recorder`] trait. [`inspect`] reads a run back (the `inspect` subcommand).
//!
//! # Channels of a run's MCAP
//! Every message's log time = publish time = its `timestamp` field = run start
//! ([`mcap_writer::RUN_EPOCH_NS`], fixed) + simulated time. One message per recorded period
//! (every `record.decimation`-th control period, plus the final state) unless noted.
//!
//! | topic | schema (encoding) | content |
//! |---|---|---|
//! | `/robot_description` | `std_msgs/msg/String` (ros2msg, cdr) | the URDF, once at t = 0 |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf) | bodies' shapes in their link frames, frame-locked; at t = 0 and every second |
//! | `/tf` | `foxglove.FrameTransforms` (protobuf) | pose of every link (child_frame_id = URDF link name) in `base` |
//! | `/joint_states` | `sensor_msgs/msg/JointState` (ros2msg, cdr) | names `central, leg1, leg2, leg3`: q (m), q_dot (m/s), effort = tau (N) |
//! | `/state/desired` | `upsps.Reference` | `z, phi_x, phi_y, phi_z`, `*_dot`, `*_ddot` (m, rad) |
//! | `/state/actual` | `upsps.PlatformState` | measured `z, phi_x, phi_y, phi_z`, `*_dot` |
//! | `/control/error` | `upsps.TrackingError` | e = x_d - x and e_dot, same field names |
//! | `/control/tau` | `upsps.ActuatorForces` | `tau0..tau3` (N) commanded for the period starting at the timestamp, `saturated` |
//! | `/control/gains` | `upsps.Gains` | `kp_z .. kp_phi_z`, `kd_z .. kd_phi_z` |
//! | `/diagnostics` | `upsps.Diagnostics` | `jacobian_condition`, `loop_closure_error` (m) |
//! | `/plant/disturbance` | `upsps.Wrench` | `f_z` (N), `n_x, n_y, n_z` (N m) at A0 over the period that ended |
//! | `/plant/friction` | `upsps.LimbForces` | friction along `central, leg1, leg2, leg3` (N) over the period that ended |
//! | `/plots/tracking_error` | `sensor_msgs/msg/JointState` (cdr) | for Rerun's plots: e, e_dot, Kp e + Kd e_dot per axis, every 5 ms |
//! | `/plots/gains` | `sensor_msgs/msg/JointState` (cdr) | for Rerun's plots: Kp, Kd, Kd / (2 sqrt Kp) per axis, every 5 ms |
//!
//! The `/control/*`, `/diagnostics` and `/plots/*` channels have no message for the final sample (the loop
//! measures the final state but does not act on it), so they hold one message fewer.
//!
//! Metadata records: `run` (plant, controller, variants, seed, timing), `scenario` (source and
//! resolved TOML), `robot` (robot.toml), and at the end `summary` (`json`, the `--summary`
//! JSON) and `status` (`completed`, `failed` or `incomplete`, with `error`). Attachments:
//! `scenario.toml`, `scenario.resolved.toml`, `robot.toml`, `upsps.urdf`, `summary.json`.

pub mod cdr;
pub mod inspect;
pub mod mcap_writer;
pub mod proto;
pub mod scene;

pub use mcap_writer::{McapRecorder, RunInfo, SourceFile};

/// In-memory time series of a run (plots, comparisons).
pub mod series;
/// CSV trace of a run (`upsps-twin simulate --trace`).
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
    /// World poses of the links ([`crate::robot::kinematics::LINK_NAMES`]); `None` when the
    /// recorder does not want them ([`Recorder::wants_link_poses`]).
    pub link_poses: Option<[Isometry3<f64>; 10]>,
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
