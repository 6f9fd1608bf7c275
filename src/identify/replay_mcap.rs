//! The MCAP of a replay: the robot moving along the measured run (`/robot_description`,
//! `/scene`, `/tf`, as `simulate` writes them) and the forces measured, predicted and their
//! residual per limb, as flat protobuf messages for Foxglove's plots and as a JointState for
//! Rerun's. Written with the recorder's channel rows, encoder and writer thread; the rows are
//! [`REPLAY_CHANNELS`], listed in docs/excitation.md (a test compares).
//!
//! A replay sample is carried in a [`StepSample`] so the recorder's encoder can write it: the
//! pose in `state`, limb lengths and rates in `telemetry.q`/`qd`, the measured force in
//! `telemetry.tau`, the predicted one in `control.tau`, the residual in `error`.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::{Attachment, WriteOptions};

use super::replay::{ReplayReport, ReplaySeries};
use crate::record::mcap::channels::{Cadence, Channel, Content, Schema, CHANNELS, PLOT_PERIOD_NS};
use crate::record::mcap::encoder::Encoder;
use crate::record::mcap::metadata::{described, status_record, write_opening, Status};
use crate::record::mcap::writer::{mcap_msg, werr, Guarded, WriterThread};
use crate::record::mcap::{RunInfo, CHUNK_SIZE};
use crate::record::proto;
use crate::robot::kinematics::update_kinematics;
use crate::robot::link_poses::link_poses;
use crate::robot::names::JOINT_NAMES;
use crate::robot::{ModelData, RobotModel, RobotParams, State};
use crate::run::recorder::{RecordError, StepSample};
use crate::run::scenario::Scenario;

/// The run's row of `topic` in the recorder's table (the robot rows are shared, not copied).
const fn run_row(k: usize) -> Channel {
    CHANNELS[k]
}

const fn limb_forces(
    topic: &'static str,
    fill: fn(&StepSample, &mut Vec<f64>),
    d: &'static str,
) -> Channel {
    Channel {
        topic,
        schema: Schema::Flat(proto::LIMB_FORCES),
        encoding: "protobuf",
        cadence: Cadence::Period,
        content: Content::Flat(fill),
        description: d,
    }
}

/// Every channel of a replay, in the order they are registered and written.
pub const REPLAY_CHANNELS: [Channel; 7] = [
    run_row(0), // /robot_description
    run_row(1), // /scene
    run_row(2), // /tf
    limb_forces(
        "/replay/measured",
        |s, v| v.extend_from_slice(s.telemetry.tau.as_slice()),
        "actuator forces measured (N), after the reader's filter",
    ),
    limb_forces(
        "/replay/predicted",
        |s, v| v.extend_from_slice(s.control.tau.as_slice()),
        "the model's inverse dynamics along the measured motion (N), friction added if given",
    ),
    limb_forces(
        "/replay/residual",
        |s, v| v.extend_from_slice(s.error.as_slice()),
        "measured - predicted per limb (N)",
    ),
    Channel {
        topic: "/plots/replay",
        schema: Schema::Ros2 {
            name: "sensor_msgs/msg/JointState",
            text: crate::record::cdr::JOINT_STATE_SCHEMA,
        },
        encoding: "cdr",
        cadence: Cadence::Every(PLOT_PERIOD_NS),
        content: Content::JointState {
            names: &JOINT_NAMES,
            fill: |s| [s.telemetry.tau, s.control.tau, s.error],
        },
        description: "for Rerun's automatic plots, per limb: position = measured force, \
                      velocity = predicted force, effort = residual (N); decimated",
    },
];

/// Writes the replay `series` of `robot` into `f` (the file `path`), with `report` attached as
/// replay.json. `start_ns` is the log time of the run's t = 0 ([`super::MeasuredRun::start_ns`]):
/// each sample keeps its time in the run, so the replay opened beside its run lines up with it.
pub fn write_replay_mcap(
    f: File,
    path: &Path,
    start_ns: u64,
    robot: &RobotParams,
    model: &RobotModel,
    series: &ReplaySeries,
    report: &ReplayReport,
) -> Result<(), RecordError> {
    let file = path.display().to_string();
    let scenario = Scenario {
        name: format!("replay of {}", report.input),
        duration: report.duration.max(f64::MIN_POSITIVE),
        ..Default::default()
    };
    let mut info = RunInfo::new(&scenario, robot);
    info.start_ns = start_ns;
    let mut enc = Encoder::new(&info).map_err(|e| werr(&file, e))?;
    let mut w = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .chunk_size(Some(CHUNK_SIZE))
        .compression_level(1)
        .library(format!("upsps-twin {}", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(Guarded::new(f)))
        .map_err(|e| werr(&file, mcap_msg(e)))?;
    let mut ids = [0u16; REPLAY_CHANNELS.len()];
    for (id, ch) in ids.iter_mut().zip(&REPLAY_CHANNELS) {
        let s = &ch.schema;
        let schema = w
            .add_schema(&s.name(), s.encoding(), &s.data())
            .map_err(|e| werr(&file, mcap_msg(e)))?;
        *id = w
            .add_channel(schema, ch.topic, ch.encoding, &described(ch.description))
            .map_err(|e| werr(&file, mcap_msg(e)))?;
    }
    write_opening(&mut w, &info).map_err(|e| werr(&file, mcap_msg(e)))?;
    let max = ids.iter().copied().max().unwrap_or(0);
    let mut out = WriterThread::spawn(w, path, max)?;
    let start = info.start_ns;
    let mut next = [start; REPLAY_CHANNELS.len()];
    let mut buf = Vec::with_capacity(4096);
    let mut data = ModelData::new();
    let mut last = start;
    for k in 0..series.t.len() {
        let s = replay_sample(model, &mut data, series, k);
        let stamp = start + (s.t * 1e9).round() as u64;
        last = last.max(stamp);
        for (j, ch) in REPLAY_CHANNELS.iter().enumerate() {
            let due = is_due(ch.cadence, k, stamp, &mut next[j]);
            if due
                && enc
                    .encode(ch, Some(&s), stamp, &mut buf)
                    .map_err(|e| werr(&file, e))?
            {
                out.write(ids[j], stamp, &buf)?;
            }
        }
    }
    let json = serde_json::to_string_pretty(report).map_err(|e| werr(&file, e))? + "\n";
    out.attachment(Attachment {
        log_time: last,
        create_time: last,
        name: "replay.json".into(),
        media_type: "application/json".into(),
        data: json.into_bytes().into(),
    })?;
    out.metadata(status_record(&Status {
        status: "completed",
        error: None,
        recorded_periods: series.t.len() as u64,
        simulated_time_s: (last - start) as f64 * 1e-9,
        steps: None,
    }))?;
    out.finish()
}

/// Sample `k` of the replay as the encoder takes it (module docs: which field holds what).
fn replay_sample(
    model: &RobotModel,
    data: &mut ModelData,
    series: &ReplaySeries,
    k: usize,
) -> StepSample {
    update_kinematics(model, data, &series.x[k], &series.xd[k]);
    let mut s = StepSample {
        t: series.t[k],
        reference: Default::default(),
        state: State {
            x: series.x[k],
            xd: series.xd[k],
        },
        error: series.residual(k),
        error_rate: Default::default(),
        control: Default::default(),
        telemetry: Default::default(),
        link_poses: Some(link_poses(model, data)),
        estimate: None,
    };
    s.telemetry.q = series.q[k];
    s.telemetry.qd = series.qd[k];
    s.telemetry.tau = series.measured[k];
    s.control.tau = series.predicted[k];
    s
}

/// Whether a channel of this cadence writes sample `k` at `stamp`; `next` is its next due
/// time, moved on when it does.
fn is_due(cadence: Cadence, k: usize, stamp: u64, next: &mut u64) -> bool {
    match cadence {
        Cadence::Once => k == 0,
        Cadence::Event => false,
        Cadence::Every(p) | Cadence::ControlEvery(p) => {
            let due = stamp >= *next;
            if due {
                *next = stamp + p;
            }
            due
        }
        Cadence::Period | Cadence::Control => true,
        Cadence::Estimate => false, // a replay has no online estimator
    }
}
