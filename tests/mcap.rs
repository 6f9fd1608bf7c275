//! The MCAP recorder round trip with the `mcap` crate's reader: message counts, the summary
//! section, metadata and attachments; finalisation on drop and on abort; a cut file read up to
//! its last chunk; same inputs, same bytes.

use std::collections::BTreeMap;
use std::path::Path;

use upsps_twin::record::inspect::read_run;
use upsps_twin::record::mcap_writer::RUN_EPOCH_NS;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::scenario::Scenario;

fn short(duration: f64, decimation: usize) -> Scenario {
    Scenario::from_toml_str(
        &format!("name = \"short\"\nduration = {duration}\n[record]\ndecimation = {decimation}\n"),
        "test.toml",
    )
    .expect("valid scenario")
}

/// Runs `scenario` into `path`; returns the run's summary.
fn record(path: &Path, scenario: &Scenario) -> Summary {
    let robot = RobotParams::default();
    let mut rec = McapRecorder::create(path, RunInfo::new(scenario, &robot)).expect("creates");
    let result = run_scenario(scenario, &robot, &mut rec).expect("builds");
    assert!(result.completed(), "{:?}", result.error());
    result
}

/// Message count per topic from the file's summary section.
fn counts(bytes: &[u8]) -> BTreeMap<String, u64> {
    let summary = mcap::Summary::read(bytes)
        .expect("readable")
        .expect("has a summary section");
    let stats = summary.stats.expect("has statistics");
    summary
        .channels
        .values()
        .map(|c| {
            let n = stats
                .channel_message_counts
                .get(&c.id)
                .copied()
                .unwrap_or(0);
            (c.topic.clone(), n)
        })
        .collect()
}

#[test]
fn round_trip_counts_summary_metadata_attachments() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let summary = record(&path, &short(0.5, 1));
    let bytes = std::fs::read(&path).unwrap();

    let n = summary.steps as u64 + 1; // every period and the final state
    let c = counts(&bytes);
    assert_eq!(c.len(), 14, "{c:?}");
    for topic in ["/tf", "/joint_states", "/state/actual", "/control/error"] {
        assert_eq!(c[topic], n, "{topic}");
    }
    for topic in ["/control/tau", "/control/gains", "/diagnostics"] {
        assert_eq!(c[topic], n - 1, "{topic}");
    }
    assert_eq!(c["/robot_description"], 1);
    assert_eq!(c["/plots/tracking_error"], (n - 1).div_ceil(5));

    // Every message decodes in order with its channel; log times are the fixed epoch + t.
    let mut last = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert!(m.log_time >= RUN_EPOCH_NS && m.log_time <= RUN_EPOCH_NS + 500_000_000);
        assert_eq!(m.log_time, m.publish_time);
        if let Some(prev) = last.insert(m.channel.topic.clone(), m.log_time) {
            assert!(
                m.log_time > prev,
                "{}: log time went backwards",
                m.channel.topic
            );
        }
    }

    let r = read_run(&bytes);
    assert!(r.finalised && r.truncated.is_none() && r.non_monotonic == 0);
    assert_eq!(r.message_count(), c.values().sum::<u64>());
    let status = r.metadata("status").expect("status metadata");
    assert_eq!(status["status"], "completed");
    assert_eq!(status["recorded_periods"], n.to_string());
    let json = &r.metadata("summary").expect("summary metadata")["json"];
    let back: Summary = serde_json::from_str(json).unwrap();
    assert_eq!(back.steps, summary.steps);
    assert_eq!(back.max_abs_tau, summary.max_abs_tau);
    assert_eq!(r.metadata("run").unwrap()["plant"], "analytic");
    assert!(r.metadata("scenario").unwrap()["resolved_toml"].contains("name = \"short\""));
    let names: Vec<_> = r.attachments.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "scenario.toml",
            "scenario.resolved.toml",
            "robot.toml",
            "upsps.urdf",
            "summary.json"
        ]
    );
    assert_eq!(
        r.attachments[2].data,
        upsps_twin::robot::params::DEFAULT_ROBOT_TOML.as_bytes()
    );
}

#[test]
fn same_inputs_give_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    let s = short(0.3, 3);
    record(&a, &s);
    record(&b, &s);
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap());
}

#[test]
fn a_dropped_recorder_still_finalises_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    {
        let s = short(0.2, 1);
        let _rec = McapRecorder::create(&path, RunInfo::new(&s, &RobotParams::default()))
            .expect("creates");
        // A panic or an early return would drop it here, unfinished.
    }
    let r = read_run(&std::fs::read(&path).unwrap());
    assert!(r.finalised);
    let st = r.metadata("status").unwrap();
    assert_eq!(st["status"], "incomplete");
    assert!(st["error"].contains("dropped"));
}

#[test]
fn abort_records_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("aborted.mcap");
    let s = short(0.2, 1);
    let mut rec = McapRecorder::create(&path, RunInfo::new(&s, &RobotParams::default())).unwrap();
    rec.abort("the plant could not be built").unwrap();
    rec.abort("a second call changes nothing").unwrap();
    drop(rec);
    let r = read_run(&std::fs::read(&path).unwrap());
    assert!(r.finalised);
    let st = r.metadata("status").unwrap();
    assert_eq!(st["status"], "failed");
    assert_eq!(st["error"], "the plant could not be built");
    assert_eq!(r.metadata.iter().filter(|(n, _)| n == "status").count(), 1);
}

#[test]
fn a_cut_file_reads_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    record(&path, &short(4.0, 1));
    let bytes = std::fs::read(&path).unwrap();
    let full = read_run(&bytes);
    let cut = read_run(&bytes[..bytes.len() / 2]);
    assert!(!cut.finalised);
    assert!(cut.truncated.is_some());
    let (a, b) = (
        cut.channel("/tf").unwrap().messages,
        full.channel("/tf").unwrap().messages,
    );
    assert!(a > 0 && a < b, "{a} of {b}");
    assert!(
        cut.metadata("run").is_some(),
        "the opening metadata survives"
    );
}

#[test]
fn an_unwritable_path_is_an_error_naming_the_file() {
    let s = short(0.2, 1);
    let err = McapRecorder::create(
        Path::new("/nonexistent-dir/run.mcap"),
        RunInfo::new(&s, &RobotParams::default()),
    )
    .err()
    .expect("cannot create")
    .to_string();
    assert!(
        err.contains("/nonexistent-dir/run.mcap") && err.contains("cannot create"),
        "{err}"
    );
}
