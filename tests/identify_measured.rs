//! Measured runs in: the twin's own MCAP read back as a measured run, its poses, rates and
//! accelerations against the recorded truth, and its forces against the model's.

use std::path::Path;

use nalgebra::Vector4;
use upsps_twin::identify::measured::{write_csv, MeasuredRun, ReadOptions};
use upsps_twin::record::series::SeriesRecorder;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::regressor::{regressor, theta_from_params, LimbFriction, RegressorBlock};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::scenario::Scenario;

fn scenario() -> Scenario {
    Scenario::from_toml_str(
        "name = \"measured\"\nduration = 3.0\n[initial]\nerror = [0.0, 0.0, 0.0, 0.0]\n[disturbance]\nenabled = false\n\
         [friction]\npassive_viscous = 0.0\n",
        "test.toml",
    )
    .expect("valid scenario")
}

fn record(path: &Path, s: &Scenario) {
    let robot = RobotParams::default();
    let mut rec = McapRecorder::create(path, RunInfo::new(s, &robot)).expect("creates");
    assert!(run_scenario(s, &robot, &mut rec)
        .expect("builds")
        .completed());
}

#[test]
fn the_twins_mcap_reads_back_into_consistent_samples() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let s = scenario();
    record(&path, &s);
    let mut truth = SeriesRecorder::default();
    run_scenario(&s, &RobotParams::default(), &mut truth).unwrap();

    let params = RobotParams::default();
    let model = RobotModel::new(&params, Variant::Exact);
    let run = MeasuredRun::read(&path, &ReadOptions::default()).unwrap();
    assert!(
        run.force_held,
        "the twin's recording holds each force over its period"
    );
    assert_eq!(run.t.len(), truth.samples.len());
    let samples = run.samples(&model).unwrap();
    assert!(!samples.resampled && (samples.dt - 1e-3).abs() < 1e-12);

    // Poses from the forward kinematics and rates from the differences match the truth.
    let mut err_x: f64 = 0.0;
    let mut err_xd: f64 = 0.0;
    for (k, t) in samples.t.iter().enumerate() {
        let j = (t / 1e-3).round() as usize;
        let tr = &truth.samples[j];
        err_x = err_x.max((samples.x[k] - Vector4::from(tr.x)).amax());
        err_xd = err_xd.max((samples.xd[k] - Vector4::from(tr.xd)).amax());
    }
    assert!(err_x < 1e-7, "pose error {err_x}");
    assert!(err_xd < 1e-5, "rate error {err_xd}");

    // The model's forces (inverse dynamics + friction) along the samples explain the measured.
    let fr = LimbFriction {
        coulomb: s.friction.coulomb.0,
        viscous: s.friction.viscous.0,
        offset: [0.0; 4],
    };
    let theta = theta_from_params(&params, &fr);
    let (mut res2, mut tau2) = (0.0, 0.0);
    let mut data = ModelData::new();
    let mut y = RegressorBlock::zeros();
    for k in 0..samples.len() {
        let vc = s.friction.coulomb_velocity;
        regressor(
            &model,
            &mut data,
            &samples.x[k],
            &samples.xd[k],
            &samples.xdd[k],
            vc,
            &mut y,
        )
        .unwrap();
        res2 += (y * theta - samples.tau[k]).norm_squared();
        tau2 += samples.tau[k].norm_squared();
    }
    let rel = (res2 / tau2).sqrt();
    assert!(rel < 1e-4, "relative RMS force residual {rel}");

    // The same data as CSV: the same samples, forces as measured (no hold).
    let csv = dir.path().join("run.csv");
    std::fs::write(&csv, write_csv(&run.t, &run.q, &run.tau)).unwrap();
    let c = MeasuredRun::read(&csv, &ReadOptions::default()).unwrap();
    assert!(!c.force_held);
    assert_eq!(c.q, run.q);
}

#[test]
fn mcap_joints_are_picked_by_name_and_wrong_names_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    record(&path, &scenario());
    let mut opts = ReadOptions::default();
    opts.joints.swap(0, 1);
    let swapped = MeasuredRun::read(&path, &opts).unwrap();
    let plain = MeasuredRun::read(&path, &ReadOptions::default()).unwrap();
    assert_eq!(swapped.q[10][0], plain.q[10][1]);
    opts.joints[0] = "elbow".into();
    let e = MeasuredRun::read(&path, &opts).unwrap_err().to_string();
    assert!(e.contains("elbow") && e.contains("--joints"), "{e}");
    opts = ReadOptions {
        topic: Some("/nothing".into()),
        ..Default::default()
    };
    let e = MeasuredRun::read(&path, &opts).unwrap_err().to_string();
    assert!(e.contains("/nothing") && e.contains("/joint_states"), "{e}");
}

/// One JointState message: (log time ns, header stamp (sec, nanosec), names, positions, efforts).
type Msg = (u64, (i32, u32), Vec<&'static str>, [f64; 4], [f64; 4]);

/// A foreign MCAP with one JointState channel `/js` and the given messages.
fn foreign_mcap(path: &Path, msgs: &[Msg]) {
    use upsps_twin::record::cdr::{encode_joint_state, JOINT_STATE_SCHEMA};
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::Writer::new(f).unwrap();
    let schema = w
        .add_schema(
            "sensor_msgs/msg/JointState",
            "ros2msg",
            JOINT_STATE_SCHEMA.as_bytes(),
        )
        .unwrap();
    let ch = w
        .add_channel(schema, "/js", "cdr", &Default::default())
        .unwrap();
    for (seq, (log, (sec, nsec), names, q, tau)) in msgs.iter().enumerate() {
        let mut buf = Vec::new();
        let stamp = *sec as u64 * 1_000_000_000 + *nsec as u64;
        let mut pos = q.to_vec();
        let mut eff = tau.to_vec();
        pos.resize(names.len(), 0.0);
        eff.resize(names.len(), 0.0);
        encode_joint_state(stamp, "base", names, &pos, &[], &eff, &mut buf);
        if *nsec >= 1_000_000_000 {
            // The encoder takes nanoseconds; write the raw field after the 4-byte header + sec.
            buf[8..12].copy_from_slice(&nsec.to_le_bytes());
        }
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: seq as u32,
                log_time: *log,
                publish_time: *log,
            },
            &buf,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn joint_state_channels_have_one_time_base_unique_names_and_real_stamps() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bag.mcap");
    let names: Vec<&'static str> = vec!["central", "leg1", "leg2", "leg3"];
    let q = [0.313, 0.3233, 0.3233, 0.3233];
    let msg = |k: u64, stamp: (i32, u32), names: &Vec<&'static str>| {
        (
            1_000 + k * 1_000_000,
            stamp,
            names.clone(),
            q,
            [60.0, 1.0, 2.0, 3.0].map(|f| f + k as f64),
        )
    };
    let opts = ReadOptions {
        cutoff: upsps_twin::identify::measured::Cutoff::Off,
        ..Default::default()
    };
    let read = |msgs: &[Msg]| {
        foreign_mcap(&path, msgs);
        MeasuredRun::read(&path, &opts).map_err(|e| e.to_string())
    };
    // Stamped throughout: read, on the stamps' clock.
    let good: Vec<_> = (0..60)
        .map(|k| msg(k, (5, 1_000_000 * k as u32), &names))
        .collect();
    let run = read(&good).unwrap();
    assert_eq!(run.t.len(), 60);
    assert_eq!(run.start_ns, 5_000_000_000);
    // One message without a stamp among stamped ones: two clocks, refused.
    let mut mixed = good.clone();
    mixed[7].1 = (0, 0);
    let e = read(&mixed).unwrap_err();
    assert!(
        e.contains("/js message 8") && e.contains("one time base"),
        "{e}"
    );
    // The reverse: unstamped first (log time), then a stamp.
    let mut mixed: Vec<_> = (0..60).map(|k| msg(k, (0, 0), &names)).collect();
    mixed[3].1 = (1, 0);
    let e = read(&mixed).unwrap_err();
    assert!(
        e.contains("/js message 4") && e.contains("one time base"),
        "{e}"
    );
    // A nanosecond field that is not a time.
    let mut bad = good.clone();
    bad[2].1 = (5, 1_000_000_000);
    let e = read(&bad).unwrap_err();
    assert!(
        e.contains("/js message 3") && e.contains("nanosec = 1000000000"),
        "{e}"
    );
    // A joint named twice in one message.
    let twice = vec!["central", "leg1", "leg2", "leg3", "leg1"];
    let mut dup = good.clone();
    dup[9].2 = twice;
    let e = read(&dup).unwrap_err();
    assert!(
        e.contains("/js message 10") && e.contains("'leg1' is named twice"),
        "{e}"
    );
}
