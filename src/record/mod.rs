//! Run recording: the implementations of [`crate::run::recorder::Recorder`]. Every run is stored
//! as MCAP (see [`mcap_writer`]); the closed loop only sees the trait. [`inspect`] reads a run back (the `inspect` subcommand).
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
