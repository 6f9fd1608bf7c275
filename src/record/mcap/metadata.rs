//! The metadata records and attachments of a run's file: `run`, `scenario`, `robot` and the
//! input files at the start; `summary` (with `summary.json`) and `status` at the end.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use mcap::records::Metadata;
use mcap::{Attachment, McapError, Writer};

use super::run_info::RunInfo;
use crate::run::outcome::Summary;

fn meta(name: &str, pairs: &[(&str, String)]) -> Metadata {
    Metadata {
        name: name.into(),
        metadata: pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect::<BTreeMap<_, _>>(),
    }
}

/// A channel's metadata: its description.
pub fn described(desc: &str) -> BTreeMap<String, String> {
    BTreeMap::from([("description".to_string(), desc.to_string())])
}

/// The opening records: `run`, `scenario`, `robot` metadata and the input files as attachments.
pub fn write_opening<W: Write + Seek>(w: &mut Writer<W>, info: &RunInfo) -> Result<(), McapError> {
    let s = &info.scenario;
    let start = info.start_ns;
    let resolved = s.to_toml();
    w.write_metadata(&meta(
        "run",
        &[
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
                "log time = start_time_ns + simulated time (fixed epoch, not wall clock)".into(),
            ),
            ("robot", info.robot.name.clone()),
        ],
    ))?;
    w.write_metadata(&meta(
        "scenario",
        &[
            ("name", s.name.clone()),
            ("origin", info.scenario_source.origin.clone()),
            ("source_toml", info.scenario_source.text.clone()),
            ("resolved_toml", resolved.clone()),
        ],
    ))?;
    w.write_metadata(&meta(
        "robot",
        &[
            ("name", info.robot.name.clone()),
            ("origin", info.robot_source.origin.clone()),
            ("toml", info.robot_source.text.clone()),
        ],
    ))?;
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
        })?;
    }
    Ok(())
}

/// The `summary` metadata record and the `summary.json` attachment (logged at `end_ns`).
pub fn summary_records(
    summary: &Summary,
    end_ns: u64,
) -> Result<(Metadata, Attachment<'static>), serde_json::Error> {
    let json = serde_json::to_string_pretty(summary)? + "\n";
    let m = meta("summary", &[("json", json.clone())]);
    let a = Attachment {
        log_time: end_ns,
        create_time: end_ns,
        name: "summary.json".into(),
        media_type: "application/json".into(),
        data: json.into_bytes().into(),
    };
    Ok((m, a))
}

/// How a run's file ended.
pub struct Status<'a> {
    /// `completed`, `failed` or `incomplete`.
    pub status: &'a str,
    pub error: Option<&'a str>,
    pub recorded_periods: u64,
    /// Simulated time (s): the summary's, else the last recorded period's.
    pub simulated_time_s: f64,
    pub steps: Option<usize>,
}

/// The closing `status` metadata record.
pub fn status_record(st: &Status) -> Metadata {
    let mut pairs = vec![
        ("status", st.status.to_string()),
        ("recorded_periods", st.recorded_periods.to_string()),
        ("simulated_time_s", st.simulated_time_s.to_string()),
    ];
    if let Some(msg) = st.error {
        pairs.push(("error", msg.to_string()));
    }
    if let Some(steps) = st.steps {
        pairs.push(("steps", steps.to_string()));
    }
    meta("status", &pairs)
}
