//! `replay` on runs of the analytic plant: with the nominal robot and neither friction,
//! disturbance nor noise the residual is the reader's filter and difference error; a plant
//! with a heavier platform leaves a residual the size of the mismatch; the MCAP reads back
//! with the channels of its table, which docs/excitation.md lists.

use std::path::Path;
use std::process::Command;

use upsps_twin::identify::replay::{replay, report, ReplayReport};
use upsps_twin::identify::replay_mcap::{write_replay_mcap, REPLAY_CHANNELS};
use upsps_twin::identify::{MeasuredRun, ReadOptions};
use upsps_twin::plant::imperfections::Friction;
use upsps_twin::record::inspect::read_run;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::{RobotModel, RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::scenario::Scenario;

/// A quiet 4-s run of the paper's move on the analytic plant, recorded to `path`.
fn record(path: &Path, edit: impl Fn(&mut Scenario)) {
    let mut s = Scenario {
        duration: 4.0,
        ..Default::default()
    };
    s.trajectory.duration = 4.0;
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    edit(&mut s);
    let robot = RobotParams::default();
    let mut rec = McapRecorder::create(path, RunInfo::new(&s, &robot)).unwrap();
    assert!(run_scenario(&s, &robot, &mut rec).unwrap().completed());
}

fn replayed(path: &Path, friction: Option<&Friction>) -> ReplayReport {
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let run = MeasuredRun::read(path, &ReadOptions::default()).unwrap();
    let samples = run.samples(&model).unwrap();
    let series = replay(&model, &samples, friction, "run").unwrap();
    report(&series, "run", friction.is_some())
}

#[test]
fn nominal_residuals_are_filter_error_and_a_mismatch_shows() {
    let dir = tempfile::tempdir().unwrap();
    let (good, heavy, rough) = (
        dir.path().join("good.mcap"),
        dir.path().join("heavy.mcap"),
        dir.path().join("rough.mcap"),
    );
    record(&good, |_| {});
    record(&heavy, |s| s.mismatch.platform_mass_scale = 1.2);
    record(&rough, |s| s.friction.enabled = true);
    let g = replayed(&good, None);
    // The matched plant: what is left is the 20 Hz low-pass and the central differences
    // (the figure: docs/excitation.md, Accuracy; bound 2e-3).
    assert!(g.rms_relative < 2e-3, "{g:?}");
    assert_eq!(g.limbs.len(), 4);
    // A 20 % heavier platform: the central limb carries most of its weight, so the residual
    // is a sizeable part of 20 % of its force, far above the filter error.
    let h = replayed(&heavy, None);
    assert!(
        h.rms_relative > 20.0 * g.rms_relative,
        "{} vs {}",
        h.rms_relative,
        g.rms_relative
    );
    let c = &h.limbs[0];
    assert!(
        c.rms > 0.05 * c.rms_measured && c.rms < 0.3 * c.rms_measured,
        "{c:?}"
    );
    // Friction in the plant: unexplained without the friction model, explained with it.
    let without = replayed(&rough, None);
    let with = replayed(&rough, Some(&Friction::default()));
    assert!(
        with.rms_relative < 0.5 * without.rms_relative,
        "{with:?} vs {without:?}"
    );
    // The worst residual is located in time and space (a pose inside the run's range).
    let w = &h.limbs[0];
    assert!(w.worst >= c.rms && (0.0..=4.0).contains(&w.worst_time));
    assert!((0.30..0.33).contains(&w.worst_pose.z), "{w:?}");
}

/// The rows `| `topic` | `schema` | encoding |` of a markdown table.
fn doc_rows(text: &str) -> Vec<(String, String, String)> {
    text.lines()
        .filter(|l| l.starts_with("| `/"))
        .map(|l| {
            let c: Vec<&str> = l.split('|').map(|c| c.trim().trim_matches('`')).collect();
            (c[1].into(), c[2].into(), c[3].into())
        })
        .collect()
}

#[test]
fn the_mcap_reads_back_with_the_channels_of_its_documented_table() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    record(&run, |_| {});
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let m = MeasuredRun::read(&run, &ReadOptions::default()).unwrap();
    let samples = m.samples(&model).unwrap();
    let series = replay(&model, &samples, None, "run").unwrap();
    let rep = report(&series, "run", false);
    let out = dir.path().join("res.mcap");
    let file = std::fs::File::create(&out).unwrap();
    write_replay_mcap(
        file,
        &out,
        m.start_ns,
        &RobotParams::default(),
        &model,
        &series,
        &rep,
    )
    .unwrap();
    let r = read_run(&std::fs::read(&out).unwrap());
    assert!(r.finalised && r.truncated.is_none() && r.non_monotonic == 0);
    // The run's own time base: a replay sample at run time t is logged where the run logged t
    // (the first is one filter edge into the run), as its worst residual's time says.
    let run_r = read_run(&std::fs::read(&run).unwrap());
    let js = run_r.channel("/joint_states").unwrap();
    let res = r.channel("/replay/residual").unwrap();
    let first = js.first_ns.unwrap() + (series.t[0] * 1e9).round() as u64;
    assert_eq!(res.first_ns, Some(first));
    assert!(series.t[0] > 0.0, "{}", series.t[0]);
    let table: Vec<(String, String, String)> = REPLAY_CHANNELS
        .iter()
        .map(|c| (c.topic.into(), c.schema.name(), c.encoding.into()))
        .collect();
    let doc = include_str!("../docs/excitation.md");
    assert_eq!(doc_rows(doc), table, "docs/excitation.md, Replay channels");
    for c in &REPLAY_CHANNELS {
        let ch = r
            .channel(c.topic)
            .unwrap_or_else(|| panic!("{} missing", c.topic));
        assert!(ch.messages >= 1, "{}", c.topic);
    }
    let n = series.t.len() as u64;
    assert_eq!(r.channel("/replay/residual").unwrap().messages, n);
    assert_eq!(r.channel("/tf").unwrap().messages, n);
    let json = r
        .attachments
        .iter()
        .find(|a| a.name == "replay.json")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&json.data).unwrap();
    assert_eq!(v["limbs"].as_array().unwrap().len(), 4);
    assert_eq!(r.metadata("status").unwrap()["status"], "completed");
}

#[test]
fn the_command_writes_mcap_and_json_and_refuses_its_input_as_output() {
    let dir = tempfile::tempdir().unwrap();
    record(&dir.path().join("run.mcap"), |_| {});
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run(&[
        "replay", "--input", "run.mcap", "--out", "r.mcap", "--json", "r.json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    assert!(v["rms_relative"].as_f64().unwrap() < 2e-3);
    let before = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let o = run(&["replay", "--input", "run.mcap", "--out", "run.mcap"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is the same file as --input"));
    assert_eq!(std::fs::read(dir.path().join("run.mcap")).unwrap(), before);
}

/// A recording cut short (a killed writer, a copy stopped half way) is read up to its last
/// complete record, and the command says so on standard error instead of replaying the part as
/// if it were the run.
#[test]
fn a_truncated_recording_is_replayed_with_a_warning_naming_where_it_ends() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("run.mcap");
    record(&whole, |_| {});
    let bytes = std::fs::read(&whole).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let full = MeasuredRun::read(&whole, &ReadOptions::default()).unwrap();
    let part = MeasuredRun::read(&cut, &ReadOptions::default()).unwrap();
    assert!(full.truncated.is_none(), "{:?}", full.truncated);
    let why = part
        .truncated
        .clone()
        .expect("the cut file is said to end early");
    assert!(
        part.t.len() < full.t.len() && part.t[..] == full.t[..part.t.len()],
        "the part is not the start of the run"
    );
    assert!(
        why.contains(&format!("its {} complete samples", part.t.len())),
        "{why}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
        .args(["replay", "--input"])
        .arg(&cut)
        .arg("--out")
        .arg(dir.path().join("r.mcap"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning: ") && l.contains("ends early after t = ")),
        "{err}"
    );
}
