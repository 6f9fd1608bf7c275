//! The MCAP recorder round trip with the `mcap` crate's reader: message counts, the summary
//! section, metadata and attachments; finalisation on drop and on abort; a cut file read up to
//! its last chunk; same inputs, same bytes; `/tf` as the URDF's transform tree.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use foxglove::messages::FrameTransforms;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector4};
use upsps_twin::export::urdf::{home_pose, joint_positions, urdf};
use upsps_twin::export::urdf_model::UrdfModel;
use upsps_twin::record::inspect::read_run;
use upsps_twin::record::mcap::RUN_EPOCH_NS;
use upsps_twin::record::tf::TfTree;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::kinematics::update_kinematics;
use upsps_twin::robot::link_poses::{intermediate_link_poses, link_poses};
use upsps_twin::robot::names::{INTERMEDIATE_LINK_NAMES, LINK_NAMES, ROOT_LINK};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::scenario::Scenario;
use upsps_twin::trajectory::Septic;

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
    assert_eq!(c.len(), 15, "{c:?}");
    assert_eq!(
        c["/events"], 0,
        "a run without plant events has no /events message"
    );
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

/// child link -> parent link of the URDF's joints, read with urdf-rs (not the recorder's reader).
fn urdf_parents(text: &str) -> (BTreeMap<String, String>, BTreeSet<String>) {
    let robot = urdf_rs::read_from_string(text).expect("urdf-rs reads the URDF");
    let parents = robot
        .joints
        .iter()
        .map(|j| (j.child.link.clone(), j.parent.link.clone()))
        .collect();
    let links = robot.links.iter().map(|l| l.name.clone()).collect();
    (parents, links)
}

/// child -> (parent, transform) of one `/tf` message; panics on a child with two parents.
fn tf_edges(msg: &FrameTransforms) -> BTreeMap<String, (String, Isometry3<f64>)> {
    let mut out = BTreeMap::new();
    for t in &msg.transforms {
        let (p, q) = (t.translation.unwrap(), t.rotation.unwrap());
        let iso = Isometry3::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.x, q.y, q.z)),
        );
        let prev = out.insert(t.child_frame_id.clone(), (t.parent_frame_id.clone(), iso));
        assert!(prev.is_none(), "{} has two parents", t.child_frame_id);
    }
    out
}

/// The world pose of `link` by composing the transforms from the root down.
fn compose(edges: &BTreeMap<String, (String, Isometry3<f64>)>, link: &str) -> Isometry3<f64> {
    match edges.get(link) {
        None => Isometry3::identity(),
        Some((parent, rel)) => compose(edges, parent) * rel,
    }
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dp = (a.translation.vector - b.translation.vector).amax();
    let dr = (a.rotation.to_rotation_matrix().matrix() - b.rotation.to_rotation_matrix().matrix())
        .amax();
    dp.max(dr)
}

#[test]
fn tf_is_the_urdf_tree_and_composes_to_the_link_poses() {
    let p = RobotParams::default();
    let text = urdf(&p);
    let (urdf_parent, links) = urdf_parents(&text);
    let model = RobotModel::new(&p, Variant::Exact);
    let reader = UrdfModel::parse(&text, "generated").unwrap();
    let mut tf = TfTree::new(&text, &p).unwrap();
    let d = std::f64::consts::PI / 180.0;
    let tr = Septic::paper();
    let mut worst = 0.0f64;
    for x in [
        home_pose(),
        tr.eval(0.4).x,
        tr.eval(1.0).x,
        Vector4::new(0.30, 5.0 * d, -8.0 * d, -20.0 * d),
        Vector4::new(0.34, -12.0 * d, 6.0 * d, 15.0 * d),
    ] {
        let mut data = ModelData::new();
        update_kinematics(&model, &mut data, &x, &Vector4::zeros());
        let bodies = link_poses(&model, &data);
        tf.update(RUN_EPOCH_NS, &bodies);
        let edges = tf_edges(&tf.msg);

        // The URDF's tree: the same parent for every link, every link, one root `base`.
        let parents: BTreeMap<String, String> = edges
            .iter()
            .map(|(c, (p, _))| (c.clone(), p.clone()))
            .collect();
        assert_eq!(parents, urdf_parent);
        let roots: Vec<&String> = links.iter().filter(|l| !parents.contains_key(*l)).collect();
        assert_eq!(roots, [ROOT_LINK]);
        assert_eq!(
            links.len(),
            LINK_NAMES.len() + INTERMEDIATE_LINK_NAMES.len()
        );

        // Composing the chain gives the world poses of the bodies and the intermediate links.
        let inter = intermediate_link_poses(&model, &bodies);
        let named = LINK_NAMES.iter().zip(&bodies);
        for (name, want) in named.chain(INTERMEDIATE_LINK_NAMES.iter().zip(&inter)) {
            let e = pose_error(&compose(&edges, name), want);
            assert!(e < 1e-12, "{name} at x = {x:?}: {e:e}");
            worst = worst.max(e);
        }
        // ... which are the URDF's forward kinematics at the analytic joint coordinates, for
        // every link: each transform is its joint's origin times the joint's motion.
        let q = reader.coordinates(&joint_positions(&model, &data)).unwrap();
        let fk = reader.forward_kinematics(&q);
        for name in &links {
            let want = fk[reader.link_index(name).unwrap()];
            let e = pose_error(&compose(&edges, name), &want);
            assert!(e < 1e-12, "{name} vs URDF FK at x = {x:?}: {e:e}");
            worst = worst.max(e);
        }
    }
    eprintln!("/tf composed vs link poses and URDF FK: max error {worst:.2e}");
}

/// The pose fields of `upsps.PlatformState` (numbers 2..5 after the timestamp).
#[derive(Clone, PartialEq, prost::Message)]
struct PlatformPose {
    #[prost(double, tag = "2")]
    z: f64,
    #[prost(double, tag = "3")]
    phi_x: f64,
    #[prost(double, tag = "4")]
    phi_y: f64,
    #[prost(double, tag = "5")]
    phi_z: f64,
}

#[test]
fn recorded_tf_follows_the_urdf_tree_and_the_state() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let s = short(0.2, 10);
    record(&path, &s);
    let bytes = std::fs::read(&path).unwrap();
    let (urdf_parent, _) = urdf_parents(&urdf(&RobotParams::default()));
    let mut n = 0;
    let mut actual = Vec::new();
    let mut platform = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/tf" => {
                let msg = <FrameTransforms as prost::Message>::decode(&m.data[..]).unwrap();
                let edges = tf_edges(&msg);
                let parents: BTreeMap<String, String> = edges
                    .iter()
                    .map(|(c, (p, _))| (c.clone(), p.clone()))
                    .collect();
                assert_eq!(parents, urdf_parent);
                platform.push(compose(&edges, "platform"));
                n += 1;
            }
            "/state/actual" => {
                let st = <PlatformPose as prost::Message>::decode(&m.data[..]).unwrap();
                actual.push(Vector4::new(st.z, st.phi_x, st.phi_y, st.phi_z));
            }
            _ => {}
        }
    }
    assert_eq!(n, 21);
    assert_eq!(actual.len(), n);
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    for (x, got) in actual.iter().zip(&platform) {
        let mut data = ModelData::new();
        update_kinematics(&model, &mut data, x, &Vector4::zeros());
        let e = pose_error(got, &link_poses(&model, &data)[2]);
        assert!(e < 1e-12, "platform at x = {x:?}: {e:e}");
    }
}
