//! `upsps-twin excite` and the design behind it: deterministic for a seed, every limit held
//! along the whole path at the control rate, better conditioned than the paper's move, and a
//! written scenario that loads and runs.

use std::process::Command;

use nalgebra::Vector4;
use upsps_twin::identify::base_regressor_condition;
use upsps_twin::identify::excite::{design, sample_path, ExciteSettings, DESIGN_LIMITS};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::Scenario;
use upsps_twin::trajectory::{Septic, Trajectory};

fn model() -> RobotModel {
    RobotModel::new(&RobotParams::default(), Variant::Exact)
}

fn small(seed: u64) -> ExciteSettings {
    ExciteSettings {
        duration: 8.0,
        harmonics: 3,
        seed,
        evaluations: 120,
        ..Default::default()
    }
}

#[test]
fn a_design_repeats_for_its_seed_and_holds_every_limit_at_1_khz() {
    let m = model();
    let d = design(&m, &small(5)).unwrap();
    assert_eq!(design(&m, &small(5)).unwrap(), d);
    assert_ne!(design(&m, &small(6)).unwrap().fourier, d.fourier);
    // The design samples at 50 Hz; the limits hold between those samples too.
    let times: Vec<f64> = (0..=8000).map(|k| k as f64 * 1e-3).collect();
    let (mut data, mut samples) = (ModelData::new(), Vec::new());
    let e = sample_path(&m, &mut data, |t| d.fourier.eval(t), &times, &mut samples);
    let l = DESIGN_LIMITS;
    // 1 % slack: the 50 Hz samples may miss a peak between them by that much.
    assert!(e.stroke_clearance >= 0.99 * l.stroke_margin, "{e:?}");
    assert!(e.max_limb_speed <= 1.01 * l.max_limb_speed, "{e:?}");
    assert!(
        e.max_limb_acceleration <= 1.01 * l.max_limb_acceleration,
        "{e:?}"
    );
    assert!(
        e.max_jacobian_condition <= 1.01 * l.max_jacobian_condition,
        "{e:?}"
    );
    assert!(d.condition.is_finite() && d.condition > 1.0);
    // It excites: the base regressor is far better conditioned than along the paper's move
    // stretched over the same time.
    let p = Septic::new(Septic::paper().start, Septic::paper().end, 8.0);
    let paper: Vec<_> = times
        .iter()
        .step_by(20)
        .map(|&t| {
            let r = p.eval(t);
            (r.x, r.xd, r.xdd)
        })
        .collect();
    let c = base_regressor_condition(&m, &paper);
    assert!(d.condition < 0.1 * c, "{} vs paper {c}", d.condition);
}

#[test]
fn bad_settings_are_refused_naming_the_flag() {
    let m = model();
    for (s, flag) in [
        (
            ExciteSettings {
                duration: 1.0,
                ..small(1)
            },
            "--duration",
        ),
        (
            ExciteSettings {
                harmonics: 0,
                ..small(1)
            },
            "--harmonics",
        ),
        (
            ExciteSettings {
                harmonics: 11,
                ..small(1)
            },
            "--harmonics",
        ),
        (
            ExciteSettings {
                evaluations: 0,
                ..small(1)
            },
            "--evaluations",
        ),
        (
            ExciteSettings {
                duration: f64::NAN,
                ..small(1)
            },
            "--duration",
        ),
    ] {
        let e = design(&m, &s).unwrap_err().to_string();
        assert!(e.contains(flag) && e.contains("allowed range"), "{e}");
    }
}

#[test]
fn the_command_writes_a_scenario_that_runs_and_refuses_its_input_as_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e.toml");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let args = [
        "excite",
        "--duration",
        "6",
        "--harmonics",
        "2",
        "--evaluations",
        "80",
        "--seed",
        "3",
        "--out",
        "e.toml",
    ];
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("cond(base regressor) = "));
    let first = std::fs::read(&out).unwrap();
    assert!(run(&args).status.success());
    assert_eq!(std::fs::read(&out).unwrap(), first, "same seed, same bytes");
    let s = Scenario::load(&out).unwrap();
    assert!(matches!(s.trajectory(), Trajectory::Fourier(_)));
    assert_eq!(
        (s.duration, s.control_period, s.record.decimation),
        (6.0, 1e-3, 1)
    );
    let r = run_scenario(&s, &RobotParams::default(), &mut NullRecorder).unwrap();
    assert!(r.completed(), "{:?}", r.error());
    assert_eq!(r.steps, 6000);
    // The start is the centre at rest: only the stated initial error.
    let x0 = s.initial_state();
    let c = s.trajectory.fourier.as_ref().unwrap().centre;
    assert!((x0.x[0] - (c[0] - s.initial.error[0])).abs() < 1e-15);
    assert_eq!(x0.xd, Vector4::zeros());

    // The robot file is an input: writing over it is refused and leaves it as it was.
    let robot = dir.path().join("r.toml");
    std::fs::write(&robot, upsps_twin::robot::params::DEFAULT_ROBOT_TOML).unwrap();
    let o = run(&[
        "--robot",
        "r.toml",
        "excite",
        "--evaluations",
        "10",
        "--out",
        "r.toml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is the same file as --robot"));
    assert_eq!(
        std::fs::read_to_string(&robot).unwrap(),
        upsps_twin::robot::params::DEFAULT_ROBOT_TOML
    );
}

#[test]
fn the_shipped_excitation_scenario_is_a_fourier_design() {
    let s = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/scenarios/excite.toml"
    )))
    .unwrap();
    let Trajectory::Fourier(f) = s.trajectory() else {
        panic!("excite.toml is a Fourier trajectory");
    };
    let m = model();
    let times: Vec<f64> = (0..=1000).map(|k| k as f64 * f.duration / 1000.0).collect();
    let (mut data, mut samples) = (ModelData::new(), Vec::new());
    let e = sample_path(&m, &mut data, |t| f.eval(t), &times, &mut samples);
    assert!(e.violation(&DESIGN_LIMITS) < 0.01, "{e:?}");
}

#[test]
fn the_shipped_excitation_scenario_is_what_excite_writes_now() {
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/models/scenarios/excite.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    // The first line names the command that wrote it.
    let command = text
        .lines()
        .next()
        .and_then(|l| l.split('`').nth(1))
        .expect("excite.toml's first line quotes its command");
    let args: Vec<&str> = command.split_whitespace().skip(1).collect();
    assert_eq!(args[0], "excite", "{command}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("now.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
        .args(&args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&out).unwrap() == text,
        "models/scenarios/excite.toml is stale: regenerate it with \
         `upsps-twin excite --out models/scenarios/excite.toml`"
    );
}

#[test]
fn the_export_is_the_written_motion_in_limb_space_at_the_control_rate() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let design = [
        "excite",
        "--duration",
        "6",
        "--harmonics",
        "2",
        "--evaluations",
        "80",
        "--seed",
        "3",
        "--out",
        "e.toml",
    ];
    let o = run(&[&design[..], &["--export", "limbs.csv"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Scenario::load(&dir.path().join("e.toml")).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("limbs.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,q0,q1,q2,q3,dq0,dq1,dq2,dq3"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), s.steps() + 1);
    let m = model();
    let trajectory = s.trajectory();
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), 9);
        // At the control rate, from 0 to the end.
        assert!(
            (row[0] - k as f64 * s.control_period).abs() < 1e-9,
            "{row:?}"
        );
        // The lengths are those of the written scenario's reference, inside the strokes with
        // the design's margin (1 % slack, as the design's own check).
        let x = trajectory.eval(row[0]).x;
        let q = upsps_twin::robot::kinematics::inverse_kinematics(&m, &x);
        for i in 0..4 {
            assert!(
                (row[1 + i] - q[i]).abs() < 1e-9,
                "row {k}: {row:?} vs {q:?}"
            );
            let [lo, hi] = m.stroke[i];
            let clearance = (row[1 + i] - lo).min(hi - row[1 + i]);
            assert!(clearance >= 0.99 * DESIGN_LIMITS.stroke_margin, "row {k}");
        }
    }
    // The rates are the lengths' derivatives (central differences, O(dt^2)).
    let dt = s.control_period;
    for k in 1..rows.len() - 1 {
        for i in 0..4 {
            let fd = (rows[k + 1][1 + i] - rows[k - 1][1 + i]) / (2.0 * dt);
            assert!((rows[k][5 + i] - fd).abs() < 1e-5, "row {k}, limb {i}");
        }
    }
    // Start and end at rest.
    for row in [&rows[0], &rows[rows.len() - 1]] {
        assert!(row[5..].iter().all(|v| v.abs() < 1e-9), "{row:?}");
    }
    // The export may not overwrite the scenario it comes with.
    let o = run(&[&design[..], &["--export", "e.toml"]].concat());
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("two outputs cannot share a file"));
}
