//! Run recording: the implementations of [`crate::run::recorder::Recorder`]. Every run is stored
//! as MCAP (see [`self::mcap`]); the closed loop only sees the trait. [`inspect`] reads a run back
//! (the `inspect` subcommand), [`integrity`] checks that its file is whole.
//!
//! # Channels of a run's MCAP
//! Every message's log time = publish time = its `timestamp` field = run start
//! ([`self::mcap::RUN_EPOCH_NS`], fixed) + simulated time. One message per recorded period
//! (every `record.decimation`-th control period, plus the final state) unless noted. Encoding
//! `cdr` goes with a `ros2msg` schema, `protobuf` with a `protobuf` schema. This table is the
//! channel table [`self::mcap::channels::CHANNELS`], row for row (a test checks it).
//!
//! | topic | schema | encoding | content |
//! |---|---|---|---|
//! | `/robot_description` | `std_msgs/msg/String` | `cdr` | the URDF, once at t = 0 |
//! | `/scene` | `foxglove.SceneUpdate` | `protobuf` | bodies' shapes in their link frames, frame-locked; at t = 0 and every second |
//! | `/tf` | `foxglove.FrameTransforms` | `protobuf` | the URDF's transform tree: one transform per URDF joint, parent_frame_id = its parent link, child_frame_id = its child link, the child's pose in the parent; every link, root `base` |
//! | `/joint_states` | `sensor_msgs/msg/JointState` | `cdr` | names `central, leg1, leg2, leg3`: q (m), q_dot (m/s), effort = tau (N) |
//! | `/state/desired` | `upsps.Reference` | `protobuf` | `z, phi_x, phi_y, phi_z`, `*_dot`, `*_ddot` (m, rad) |
//! | `/state/actual` | `upsps.PlatformState` | `protobuf` | measured `z, phi_x, phi_y, phi_z`, `*_dot` |
//! | `/control/error` | `upsps.TrackingError` | `protobuf` | e = x_d - x and e_dot, same field names |
//! | `/control/tau` | `upsps.ActuatorForces` | `protobuf` | `tau0..tau3` (N) commanded for the period starting at the timestamp, `saturated` |
//! | `/control/gains` | `upsps.Gains` | `protobuf` | `kp_z .. kp_phi_z`, `kd_z .. kd_phi_z` |
//! | `/diagnostics` | `upsps.Diagnostics` | `protobuf` | `jacobian_condition`, `loop_closure_error` (m) |
//! | `/plant/disturbance` | `upsps.Wrench` | `protobuf` | `f_z` (N), `n_x, n_y, n_z` (N m) at A0 over the period that ended |
//! | `/plant/friction` | `upsps.LimbForces` | `protobuf` | friction along `central, leg1, leg2, leg3` (N) over the period that ended |
//! | `/estimate/parameters` | `upsps.EstimateParameters` | `protobuf` | online estimate (`[estimator]` only): `mass`, `com_x..com_z`, `coulomb_*`, `viscous_*`, each `*_std`, `handed_on` |
//! | `/estimate/residual` | `upsps.LimbForces` | `protobuf` | online estimator: filtered force minus the model's, per limb (N) |
//! | `/plots/tracking_error` | `sensor_msgs/msg/JointState` | `cdr` | for Rerun's plots: e, e_dot, Kp e + Kd e_dot per axis, every 5 ms |
//! | `/plots/gains` | `sensor_msgs/msg/JointState` | `cdr` | for Rerun's plots: Kp, Kd, Kd / (2 sqrt Kp) per axis, every 5 ms |
//! | `/events` | `upsps.PayloadEvent` | `protobuf` | one per plant event (`[[event]]`), stamped at the step it took effect: `time` (the scenario's, s), `payload_mass` (kg), `payload_x, payload_y, payload_z` (m, platform frame); none in a run without events |
//!
//! The `/control/*`, `/diagnostics` and `/plots/*` channels have no message for the final sample (the loop
//! measures the final state but does not act on it), so they hold one message fewer. Within a
//! period, messages are written in table order, after any `/events` message due by then.
//!
//! Metadata records: `run` (plant, controller, variants, seed, timing), `scenario` (source and
//! resolved TOML), `robot` (robot.toml), and at the end `summary` (`json`, the `--summary`
//! JSON) and `status` (`completed`, `failed` or `incomplete`, with `error`). Attachments:
//! `scenario.toml`, `scenario.resolved.toml`, `robot.toml`, `upsps.urdf`, `summary.json`.

pub mod cdr;
pub mod inspect;
pub mod integrity;
pub mod mcap;
pub mod proto;
pub mod scene;
pub mod series;
pub mod tf;
pub mod trace;

pub use self::mcap::{McapRecorder, RunInfo, SourceFile};
