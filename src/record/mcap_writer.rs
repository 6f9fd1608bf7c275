//! [`McapRecorder`]: writes a run as a viewer-ready MCAP file, incrementally (zstd chunks), with
//! a summary section, metadata and attachments. The channels are listed in [`super`].
//!
//! - Time: every message's log time, publish time and `timestamp` field is
//!   `RunInfo::start_ns` + the simulated time. The start is a fixed epoch
//!   ([`RUN_EPOCH_NS`]), never the wall clock, so the same inputs give the same bytes.
//! - Threads: the loop's thread only encodes messages into reused batches; a writer thread
//!   owns the `mcap::Writer` (chunking, zstd) and writes the batches in order, so the file's
//!   bytes do not depend on timing and compression runs beside the simulation.
//! - Finalisation: [`Recorder::finish`] writes the summary metrics and the run's status and
//!   closes the file; [`McapRecorder::abort`] does the same for a run that never started; if
//!   neither was called (a panic, an early return), dropping the recorder finalises the file with
//!   status `incomplete`. A killed process leaves a file readable up to its last finished chunk
//!   (`upsps-twin inspect` reads it; `mcap recover` or `rerun mcap convert --recover` repair it).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use nalgebra::Vector4;

use super::cdr;
use super::proto::{self, FlatMessage};
use super::scene::{self, TfMessage};
use crate::control::ControlOutput;
use crate::robot::RobotParams;
use crate::run::outcome::Summary;
use crate::run::recorder::{RecordError, Recorder, StepSample};
use crate::run::scenario::Scenario;

/// The run start all log times count from: 2024-06-01T00:00:00Z (ns since the Unix epoch).
pub const RUN_EPOCH_NS: u64 = 1_717_200_000_000_000_000;

/// Target uncompressed chunk size (bytes): about 300 control periods per chunk, so a killed
/// run loses at most that much.
pub const CHUNK_SIZE: u64 = 512 * 1024;

/// `/scene` is re-sent this often (simulated ns) so a viewer that seeks finds it.
const SCENE_PERIOD_NS: u64 = 1_000_000_000;

/// Names of the limbs, in q order, on `/joint_states`.
pub const JOINT_NAMES: [&str; 4] = ["central", "leg1", "leg2", "leg3"];
/// Series names on the `/plots/*` channels: one per axis.
pub const PLOT_NAMES: [&str; 4] = ["z", "phi_x", "phi_y", "phi_z"];
/// The `/plots/*` channels are written at most this often (simulated ns): plots need no more.
const PLOT_PERIOD_NS: u64 = 5_000_000;

/// A text file stored with the run.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    /// Where it came from (a path, or `<embedded ...>`).
    pub origin: String,
    pub text: String,
}

/// What the recorder stores besides the samples: the run's inputs and identity.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The scenario as run (after any command-line override).
    pub scenario: Scenario,
    /// The scenario file as given (or the embedded default).
    pub scenario_source: SourceFile,
    pub robot: RobotParams,
    /// The robot parameter file as given (or the embedded default).
    pub robot_source: SourceFile,
    /// The URDF published on `/robot_description` and attached.
    pub urdf: String,
    /// Log time of simulated time 0 (ns since the Unix epoch).
    pub start_ns: u64,
}

impl RunInfo {
    /// A run of `scenario` on `robot`, from the embedded files, with the generated URDF.
    /// Use the `with_*` methods to name the files actually read.
    pub fn new(scenario: &Scenario, robot: &RobotParams) -> Self {
        Self {
            scenario: scenario.clone(),
            scenario_source: SourceFile {
                origin: "<embedded models/scenarios/paper.toml>".into(),
                text: crate::run::scenario::DEFAULT_SCENARIO_TOML.into(),
            },
            robot: robot.clone(),
            robot_source: SourceFile {
                origin: "<embedded models/robot.toml>".into(),
                text: crate::robot::params::DEFAULT_ROBOT_TOML.into(),
            },
            urdf: crate::export::urdf::urdf(robot),
            start_ns: RUN_EPOCH_NS,
        }
    }

    pub fn with_scenario_file(mut self, origin: &str, text: String) -> Self {
        self.scenario_source = SourceFile {
            origin: origin.into(),
            text,
        };
        self
    }

    pub fn with_robot_file(mut self, origin: &str, text: String) -> Self {
        self.robot_source = SourceFile {
            origin: origin.into(),
            text,
        };
        self
    }
}

/// Channel ids and per-channel sequence numbers of one file.
struct Channels {
    robot_description: u16,
    scene: u16,
    tf: u16,
    joint_states: u16,
    plot_error: u16,
    plot_gains: u16,
    desired: u16,
    actual: u16,
    error: u16,
    tau: u16,
    gains: u16,
    disturbance: u16,
    friction: u16,
    diagnostics: u16,
}

/// Topic, flat protobuf type and description of the twin's own channels.
pub const FLAT_CHANNELS: [(&str, FlatMessage, &str); 8] = [
    (
        "/state/desired",
        proto::REFERENCE,
        "reference x_d, x_dot_d, x_ddot_d (m, rad, /s, /s^2)",
    ),
    (
        "/state/actual",
        proto::PLATFORM_STATE,
        "measured platform state x, x_dot (m, rad, m/s, rad/s)",
    ),
    (
        "/control/error",
        proto::TRACKING_ERROR,
        "tracking error e = x_d - x and its rate",
    ),
    (
        "/control/tau",
        proto::ACTUATOR_FORCES,
        "actuator forces commanded for the period starting at the timestamp (N), held over it",
    ),
    ("/control/gains", proto::GAINS, "PD gains in force per axis"),
    (
        "/plant/disturbance",
        proto::WRENCH,
        "disturbance wrench at A0 (N, N m) applied over the period that ended at the timestamp",
    ),
    (
        "/plant/friction",
        proto::LIMB_FORCES,
        "prismatic friction force along each limb over the period that ended (N)",
    ),
    (
        "/diagnostics",
        proto::DIAGNOSTICS,
        "cond(J) at the measured pose and the plant's loop-closure error (m)",
    ),
];

/// Messages per batch handed to the writer thread (about 100 control periods).
const BATCH_MESSAGES: usize = 1024;
/// Batches in flight before the loop waits for the writer (bounds memory).
const BATCHES_IN_FLIGHT: usize = 16;

/// Encoded messages, back to back in `data`; each entry's payload ends at its offset.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    msgs: Vec<(MessageHeader, usize)>,
}

/// What the loop's thread asks the writer thread to do, in order.
enum Cmd {
    Messages(Batch),
    Metadata(Metadata),
    Attachment(Attachment<'static>),
    Finish,
}

type McapFile = Writer<BufWriter<File>>;

/// The writer thread: applies the commands in order, returns emptied batches for reuse.
fn writer_loop(mut w: McapFile, rx: Receiver<Cmd>, back: Sender<Batch>) -> Result<(), String> {
    for cmd in rx {
        match cmd {
            Cmd::Messages(mut b) => {
                let mut start = 0;
                for (header, end) in &b.msgs {
                    w.write_to_known_channel(header, &b.data[start..*end])
                        .map_err(|e| e.to_string())?;
                    start = *end;
                }
                b.data.clear();
                b.msgs.clear();
                let _ = back.send(b); // the recorder may be gone already: then drop it
            }
            Cmd::Metadata(m) => w.write_metadata(&m).map_err(|e| e.to_string())?,
            Cmd::Attachment(a) => w.attach(&a).map_err(|e| e.to_string())?,
            Cmd::Finish => break,
        }
    }
    w.finish().map_err(|e| e.to_string())?;
    w.into_inner().flush().map_err(|e| e.to_string())
}

/// Records a run into an MCAP file. See the module documentation.
pub struct McapRecorder {
    tx: Option<SyncSender<Cmd>>,
    back: Receiver<Batch>,
    thread: Option<JoinHandle<Result<(), String>>>,
    batch: Batch,
    file: String,
    ch: Channels,
    /// Last sequence number per channel id.
    seq: Vec<u32>,
    start_ns: u64,
    last_ns: u64,
    next_scene_ns: u64,
    next_plot_ns: u64,
    scene: foxglove::messages::SceneUpdate,
    tf: TfMessage,
    buf: Vec<u8>,
    values: Vec<f64>,
    recorded: u64,
}

fn werr(file: &str, e: impl std::fmt::Display) -> RecordError {
    RecordError::Write {
        file: file.to_string(),
        msg: e.to_string(),
    }
}

fn meta(pairs: &[(&str, String)]) -> BTreeMap<String, String> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

fn described(desc: &str) -> BTreeMap<String, String> {
    meta(&[("description", desc.to_string())])
}

impl McapRecorder {
    /// Creates `path` and writes the schemas, channels, the run's metadata and attachments, the
    /// URDF and the scene.
    pub fn create(path: &Path, info: RunInfo) -> Result<Self, RecordError> {
        let file = path.display().to_string();
        let f = File::create(path).map_err(|e| werr(&file, format!("cannot create: {e}")))?;
        let opts = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0) // single-threaded: deterministic, and the run is the hot path
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(1) // zstd "fast": recording must cost less than the physics
            .library(format!("upsps-twin {}", env!("CARGO_PKG_VERSION")));
        let mut w = opts
            .create(BufWriter::with_capacity(256 * 1024, f))
            .map_err(|e| werr(&file, e))?;
        let e = |err: mcap::McapError| werr(&file, err);

        let string_schema = w
            .add_schema(
                "std_msgs/msg/String",
                "ros2msg",
                cdr::STRING_SCHEMA.as_bytes(),
            )
            .map_err(e)?;
        let joint_schema = w
            .add_schema(
                "sensor_msgs/msg/JointState",
                "ros2msg",
                cdr::JOINT_STATE_SCHEMA.as_bytes(),
            )
            .map_err(e)?;
        let fox = |w: &mut Writer<_>, s: Option<foxglove::Schema>| -> Result<u16, RecordError> {
            let s = s.expect("foxglove message types carry a schema");
            w.add_schema(&s.name, &s.encoding, &s.data).map_err(e)
        };
        let scene_schema = fox(
            &mut w,
            <foxglove::messages::SceneUpdate as foxglove::Encode>::get_schema(),
        )?;
        let tf_schema = fox(
            &mut w,
            <foxglove::messages::FrameTransforms as foxglove::Encode>::get_schema(),
        )?;

        let robot_description = w
            .add_channel(
                string_schema,
                "/robot_description",
                "cdr",
                &described("the URDF generated from models/robot.toml (Rerun draws it)"),
            )
            .map_err(e)?;
        let scene_ch = w
            .add_channel(
                scene_schema,
                "/scene",
                "protobuf",
                &described("each body's shape in its link frame, frame-locked (Foxglove 3D)"),
            )
            .map_err(e)?;
        let tf = w
            .add_channel(
                tf_schema,
                "/tf",
                "protobuf",
                &described("every link's pose in the base frame; child_frame_id = URDF link"),
            )
            .map_err(e)?;
        let joint_states = w
            .add_channel(
                joint_schema,
                "/joint_states",
                "cdr",
                &described(
                    "limb lengths q (m), rates (m/s), actuator forces (N) of central, leg1..3",
                ),
            )
            .map_err(e)?;
        // Rerun plots JointState series by name but not protobuf fields: the tracking error and
        // the gains are also written in that form (decimated) so Rerun shows them with no setup.
        let plot_error = w
            .add_channel(
                joint_schema,
                "/plots/tracking_error",
                "cdr",
                &described(
                    "for Rerun's automatic plots, per axis: position = e, velocity = e_dot, \
                     effort = the PD feedback Kp e + Kd e_dot (Eq. 43); decimated",
                ),
            )
            .map_err(e)?;
        let plot_gains = w
            .add_channel(
                joint_schema,
                "/plots/gains",
                "cdr",
                &described(
                    "for Rerun's automatic plots, per axis: position = Kp, velocity = Kd, \
                     effort = the damping ratio Kd / (2 sqrt Kp) of Eq. 44; decimated",
                ),
            )
            .map_err(e)?;
        let mut flat = [0u16; 8];
        for (id, (topic, msg, desc)) in flat.iter_mut().zip(FLAT_CHANNELS.iter()) {
            let schema = w
                .add_schema(&msg.full_name(), "protobuf", &msg.schema())
                .map_err(e)?;
            *id = w
                .add_channel(schema, topic, "protobuf", &described(desc))
                .map_err(e)?;
        }
        let ch = Channels {
            robot_description,
            scene: scene_ch,
            tf,
            joint_states,
            plot_error,
            plot_gains,
            desired: flat[0],
            actual: flat[1],
            error: flat[2],
            tau: flat[3],
            gains: flat[4],
            disturbance: flat[5],
            friction: flat[6],
            diagnostics: flat[7],
        };

        let s = &info.scenario;
        let start = info.start_ns;
        let resolved = s.to_toml();
        w.write_metadata(&Metadata {
            name: "run".into(),
            metadata: meta(&[
                (
                    "software",
                    format!("upsps-twin {}", env!("CARGO_PKG_VERSION")),
                ),
                ("scenario", s.name.clone()),
                ("plant", s.plant.kind.as_str().into()),
                ("plant_variant", s.plant.variant.as_str().into()),
                ("controller", s.controller.kind.as_str().into()),
                ("variant", s.controller.variant.as_str().into()),
                ("seed", s.seed.to_string()),
                ("duration_s", s.duration.to_string()),
                ("control_period_s", s.control_period.to_string()),
                ("decimation", s.record.decimation.to_string()),
                ("start_time_ns", start.to_string()),
                (
                    "time_base",
                    "log time = start_time_ns + simulated time (fixed epoch, not wall clock)"
                        .into(),
                ),
                ("robot", info.robot.name.clone()),
            ]),
        })
        .map_err(e)?;
        w.write_metadata(&Metadata {
            name: "scenario".into(),
            metadata: meta(&[
                ("name", s.name.clone()),
                ("origin", info.scenario_source.origin.clone()),
                ("source_toml", info.scenario_source.text.clone()),
                ("resolved_toml", resolved.clone()),
            ]),
        })
        .map_err(e)?;
        w.write_metadata(&Metadata {
            name: "robot".into(),
            metadata: meta(&[
                ("name", info.robot.name.clone()),
                ("origin", info.robot_source.origin.clone()),
                ("toml", info.robot_source.text.clone()),
            ]),
        })
        .map_err(e)?;
        for (name, media, data) in [
            (
                "scenario.toml",
                "application/toml",
                info.scenario_source.text.as_bytes(),
            ),
            (
                "scenario.resolved.toml",
                "application/toml",
                resolved.as_bytes(),
            ),
            (
                "robot.toml",
                "application/toml",
                info.robot_source.text.as_bytes(),
            ),
            ("upsps.urdf", "application/xml", info.urdf.as_bytes()),
        ] {
            w.attach(&Attachment {
                log_time: start,
                create_time: start,
                name: name.into(),
                media_type: media.into(),
                data: data.into(),
            })
            .map_err(e)?;
        }

        let max_channel = [
            robot_description,
            scene_ch,
            tf,
            joint_states,
            plot_error,
            plot_gains,
        ]
        .into_iter()
        .chain(flat)
        .max()
        .unwrap_or(0);
        let (tx, rx) = sync_channel(BATCHES_IN_FLIGHT);
        let (back_tx, back) = channel();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || writer_loop(w, rx, back_tx))
            .map_err(|er| werr(&file, format!("cannot start the writer thread: {er}")))?;
        let mut rec = Self {
            tx: Some(tx),
            back,
            thread: Some(thread),
            batch: Batch::default(),
            file,
            ch,
            seq: vec![0; usize::from(max_channel) + 1],
            start_ns: start,
            last_ns: start,
            next_scene_ns: start,
            next_plot_ns: start,
            scene: scene::scene_update(&info.robot, start),
            tf: TfMessage::new(),
            buf: Vec::with_capacity(4096),
            values: Vec::with_capacity(16),
            recorded: 0,
        };
        let mut buf = std::mem::take(&mut rec.buf);
        cdr::encode_string(&info.urdf, &mut buf);
        rec.write(rec.ch.robot_description, start, &buf)?;
        rec.buf = buf;
        Ok(rec)
    }

    /// Queues one message (its payload is copied into the current batch).
    fn write(&mut self, channel: u16, stamp: u64, data: &[u8]) -> Result<(), RecordError> {
        let seq = &mut self.seq[usize::from(channel)];
        *seq += 1;
        let header = MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: stamp,
            publish_time: stamp,
        };
        self.batch.data.extend_from_slice(data);
        self.batch.msgs.push((header, self.batch.data.len()));
        if self.batch.msgs.len() >= BATCH_MESSAGES {
            self.send_batch()?;
        }
        Ok(())
    }

    /// Hands the current batch to the writer thread and takes an emptied one back.
    fn send_batch(&mut self) -> Result<(), RecordError> {
        if self.batch.msgs.is_empty() {
            return Ok(());
        }
        let next = self.back.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Cmd::Messages(full))
    }

    fn send(&mut self, cmd: Cmd) -> Result<(), RecordError> {
        let sent = match &self.tx {
            Some(tx) => tx.send(cmd).is_ok(),
            None => return Err(werr(&self.file, "the file is already finished")),
        };
        if sent {
            Ok(())
        } else {
            Err(self.join())
        }
    }

    /// Waits for the writer thread; the error it stopped with, if any.
    fn join(&mut self) -> RecordError {
        self.tx = None;
        let outcome = match self.thread.take() {
            Some(h) => match h.join() {
                Ok(Ok(())) => return werr(&self.file, "the writer thread stopped early"),
                Ok(Err(e)) => e,
                Err(_) => "the writer thread panicked".to_string(),
            },
            None => "the file is already finished".to_string(),
        };
        werr(&self.file, outcome)
    }

    /// Encodes `values` as `msg` and writes them on `channel`.
    fn write_flat(
        &mut self,
        channel: u16,
        msg: FlatMessage,
        stamp: u64,
        parts: &[&[f64]],
    ) -> Result<(), RecordError> {
        self.values.clear();
        for p in parts {
            self.values.extend_from_slice(p);
        }
        let mut buf = std::mem::take(&mut self.buf);
        msg.encode(stamp, &self.values, &mut buf);
        let r = self.write(channel, stamp, &buf);
        self.buf = buf;
        r
    }

    fn write_scene(&mut self, stamp: u64) -> Result<(), RecordError> {
        let ts = scene::timestamp(stamp);
        for e in &mut self.scene.entities {
            e.timestamp = Some(ts);
        }
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        foxglove::Encode::encode(&self.scene, &mut buf).map_err(|e| werr(&self.file, e))?;
        let r = self.write(self.ch.scene, stamp, &buf);
        self.buf = buf;
        r
    }

    /// Periods recorded so far.
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// Writes the closing metadata records and the summary section, and waits for the writer.
    fn close(
        &mut self,
        status: &str,
        error: Option<&str>,
        summary: Option<&Summary>,
    ) -> Result<(), RecordError> {
        if self.tx.is_none() {
            return Ok(()); // already closed (or the writer failed and was reported)
        }
        self.send_batch()?;
        let end = self.last_ns;
        if let Some(s) = summary {
            let json = serde_json::to_string_pretty(s).map_err(|er| werr(&self.file, er))? + "\n";
            self.send(Cmd::Metadata(Metadata {
                name: "summary".into(),
                metadata: meta(&[("json", json.clone())]),
            }))?;
            self.send(Cmd::Attachment(Attachment {
                log_time: end,
                create_time: end,
                name: "summary.json".into(),
                media_type: "application/json".into(),
                data: json.into_bytes().into(),
            }))?;
        }
        let mut st = vec![
            ("status", status.to_string()),
            ("recorded_periods", self.recorded.to_string()),
            (
                "simulated_time_s",
                summary
                    .map_or((end - self.start_ns) as f64 * 1e-9, |s| s.simulated_time)
                    .to_string(),
            ),
        ];
        if let Some(msg) = error {
            st.push(("error", msg.to_string()));
        }
        if let Some(s) = summary {
            st.push(("steps", s.steps.to_string()));
        }
        self.send(Cmd::Metadata(Metadata {
            name: "status".into(),
            metadata: meta(&st),
        }))?;
        self.send(Cmd::Finish)?;
        self.tx = None;
        match self.thread.take().map(|h| h.join()) {
            Some(Ok(Ok(()))) | None => Ok(()),
            Some(Ok(Err(e))) => Err(werr(&self.file, e)),
            Some(Err(_)) => Err(werr(&self.file, "the writer thread panicked")),
        }
    }

    /// Finalises the file of a run that could not start (or stopped outside the loop), with
    /// status `failed` and the error.
    pub fn abort(&mut self, error: &str) -> Result<(), RecordError> {
        self.close("failed", Some(error), None)
    }
}

/// True when the sample carries a controller output (the final sample of a run does not).
fn acted(c: &ControlOutput) -> bool {
    c.kp != Vector4::zeros() || c.jacobian_condition != 0.0
}

impl Recorder for McapRecorder {
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        let stamp = self.start_ns + (s.t * 1e9).round() as u64;
        self.last_ns = self.last_ns.max(stamp);
        if stamp >= self.next_scene_ns {
            self.write_scene(stamp)?;
            self.next_scene_ns = stamp + SCENE_PERIOD_NS;
        }

        let mut buf = std::mem::take(&mut self.buf);
        // Always present: this recorder keeps the default `wants_link_poses() == true`.
        if let Some(poses) = &s.link_poses {
            self.tf.update(stamp, poses);
            buf.clear();
            prost::Message::encode(&self.tf.msg, &mut buf).map_err(|e| werr(&self.file, e))?;
            self.write(self.ch.tf, stamp, &buf)?;
        }

        let control = acted(&s.control);
        // Effort: the force commanded for this period, or (final sample) the one last applied.
        let effort = if control {
            s.control.tau
        } else {
            s.telemetry.tau
        };
        cdr::encode_joint_state(
            stamp,
            scene::ROOT_FRAME,
            &JOINT_NAMES,
            s.telemetry.q.as_slice(),
            s.telemetry.qd.as_slice(),
            effort.as_slice(),
            &mut buf,
        );
        self.write(self.ch.joint_states, stamp, &buf)?;
        if control && stamp >= self.next_plot_ns {
            self.next_plot_ns = stamp + PLOT_PERIOD_NS;
            let c = &s.control;
            let feedback = c.kp.component_mul(&s.error) + c.kd.component_mul(&s.error_rate);
            cdr::encode_joint_state(
                stamp,
                scene::ROOT_FRAME,
                &PLOT_NAMES,
                s.error.as_slice(),
                s.error_rate.as_slice(),
                feedback.as_slice(),
                &mut buf,
            );
            self.write(self.ch.plot_error, stamp, &buf)?;
            let zeta = c.kd.zip_map(&c.kp, |kd, kp| kd / (2.0 * kp.sqrt()));
            cdr::encode_joint_state(
                stamp,
                scene::ROOT_FRAME,
                &PLOT_NAMES,
                c.kp.as_slice(),
                c.kd.as_slice(),
                zeta.as_slice(),
                &mut buf,
            );
            self.write(self.ch.plot_gains, stamp, &buf)?;
        }
        self.buf = buf;

        let r = &s.reference;
        self.write_flat(
            self.ch.desired,
            proto::REFERENCE,
            stamp,
            &[r.x.as_slice(), r.xd.as_slice(), r.xdd.as_slice()],
        )?;
        self.write_flat(
            self.ch.actual,
            proto::PLATFORM_STATE,
            stamp,
            &[s.state.x.as_slice(), s.state.xd.as_slice()],
        )?;
        self.write_flat(
            self.ch.error,
            proto::TRACKING_ERROR,
            stamp,
            &[s.error.as_slice(), s.error_rate.as_slice()],
        )?;
        if control {
            let c = &s.control;
            let sat = [f64::from(u8::from(c.saturated))];
            self.write_flat(
                self.ch.tau,
                proto::ACTUATOR_FORCES,
                stamp,
                &[c.tau.as_slice(), &sat],
            )?;
            self.write_flat(
                self.ch.gains,
                proto::GAINS,
                stamp,
                &[c.kp.as_slice(), c.kd.as_slice()],
            )?;
            self.write_flat(
                self.ch.diagnostics,
                proto::DIAGNOSTICS,
                stamp,
                &[&[c.jacobian_condition, s.telemetry.closure_error]],
            )?;
        }
        let t = &s.telemetry;
        self.write_flat(
            self.ch.disturbance,
            proto::WRENCH,
            stamp,
            &[t.disturbance.as_slice()],
        )?;
        self.write_flat(
            self.ch.friction,
            proto::LIMB_FORCES,
            stamp,
            &[t.friction.as_slice()],
        )?;
        self.recorded += 1;
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        let status = if summary.completed() {
            "completed"
        } else {
            "failed"
        };
        self.close(status, summary.error(), Some(summary))
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // A panic or an early return: still leave a finalised file that says so.
        let _ = self.close(
            "incomplete",
            Some("the recorder was dropped before the run finished (panic or early exit)"),
            None,
        );
    }
}
