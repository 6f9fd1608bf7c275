//! The GA self-gain tuner (paper Section 3.2) and the CTC vs GA-CTC comparison (Section 4).

use nalgebra::{Matrix2, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use upsps_twin::control::ga::{
    error_step, fitness, sampled_spectral_radius, GaCtc, GaSettings, GaTuner, Prediction,
};
use upsps_twin::control::Controller;
use upsps_twin::experiments::compare::{json, run_compare, write_plots, CompareError, CompareRow};
use upsps_twin::record::series::SeriesRecorder;
use upsps_twin::robot::{RobotModel, RobotParams, State, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::scenario::{ControllerKind, PlantKind, Scenario};
use upsps_twin::trajectory::Septic;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

const DT: f64 = 1e-3;

fn prediction(e: f64, ed: f64, n: f64) -> Prediction {
    Prediction {
        e,
        ed,
        n,
        dt: DT,
        kp_now: 0.0,
        kd_now: 0.0,
    }
}

fn run(s: &Scenario) -> (Summary, SeriesRecorder) {
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let r = run_scenario(s, &RobotParams::default(), &mut rec).expect("the scenario builds");
    assert!(r.completed(), "run stopped: {:?}", r.error());
    (r, rec)
}

fn scenario(kind: ControllerKind, duration: f64) -> Scenario {
    let mut s = Scenario::default();
    s.controller.kind = kind;
    s.duration = duration;
    s
}

#[test]
fn gains_are_positive_and_within_bounds() {
    for (kp_b, kd_b) in [
        ([100.0, 100_000.0], [10.0, 600.0]),
        ([1.0, 18000.0], [0.5, 300.0]),
    ] {
        let settings = GaSettings {
            kp_bounds: kp_b,
            kd_bounds: kd_b,
            ..Default::default()
        };
        let mut tuner = GaTuner::new(settings, 7);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut kp, mut kd) = (Vector4::repeat(kp_b[0]), Vector4::repeat(kd_b[0]));
        for _ in 0..200 {
            let p: [Prediction; 4] = std::array::from_fn(|_| {
                prediction(
                    rng.random_range(-2e-3..2e-3),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-20.0..20.0),
                )
            });
            tuner.tune(&p, &mut kp, &mut kd);
            for j in 0..4 {
                assert!(kp[j] > 0.0 && kd[j] > 0.0);
                assert!(
                    (kp_b[0]..=kp_b[1]).contains(&kp[j]),
                    "Kp {} outside {kp_b:?}",
                    kp[j]
                );
                assert!(
                    (kd_b[0]..=kd_b[1]).contains(&kd[j]),
                    "Kd {} outside {kd_b:?}",
                    kd[j]
                );
                for (p, d) in tuner.population(j) {
                    assert!((kp_b[0]..=kp_b[1]).contains(&p) && (kd_b[0]..=kd_b[1]).contains(&d));
                }
            }
        }
    }
}

#[test]
fn the_ga_finds_the_fitness_optimum_of_a_grid_search() {
    let s = GaSettings::default();
    for p in [
        prediction(1e-3, 0.0, 0.0),
        prediction(3e-5, 1e-3, 5.0),
        prediction(-2e-5, 0.0, 0.3),
    ] {
        let mut tuner = GaTuner::new(s.clone(), 3);
        let (mut kp, mut kd) = (Vector4::zeros(), Vector4::zeros());
        for _ in 0..20 {
            tuner.tune(&[p; 4], &mut kp, &mut kd);
        }
        let (bkp, bkd, bfit) = tuner.best(0);
        // The batched evaluation is the scalar fitness, bit for bit.
        assert_eq!(bfit.to_bits(), fitness(&s, &p, bkp, bkd).to_bits());
        let mut grid = f64::INFINITY;
        for i in 0..=200 {
            for k in 0..=200 {
                let lerp = |b: [f64; 2], t: f64| (b[0].ln() + t * (b[1].ln() - b[0].ln())).exp();
                let g = (
                    lerp(s.kp_bounds, i as f64 / 200.0),
                    lerp(s.kd_bounds, k as f64 / 200.0),
                );
                grid = grid.min(fitness(&s, &p, g.0, g.1));
            }
        }
        assert!(grid < 1.0, "the grid finds a feasible point");
        eprintln!("GA best {bfit:.6e} (Kp {bkp:.0}, Kd {bkd:.1}), grid {grid:.6e}");
        assert!(
            bfit <= grid * 1.02,
            "GA best {bfit:.4e} (Kp {bkp:.0}, Kd {bkd:.1}) vs grid optimum {grid:.4e} for {p:?}"
        );
    }
}

/// The ZOH error equation by RK4 with fine steps: e_dd = N - (Kp e_k + Kd e_dot_k), the
/// feedback held over each period.
fn rk4_zoh(e0: f64, ed0: f64, kp: f64, kd: f64, n: f64, periods: usize, hold: bool) -> Vec<f64> {
    let sub = 200;
    let h = DT / sub as f64;
    let (mut e, mut ed) = (e0, ed0);
    let mut out = Vec::new();
    for _ in 0..periods {
        let u_held = kp * e + kd * ed;
        for _ in 0..sub {
            let acc = |e: f64, ed: f64| n - if hold { u_held } else { kp * e + kd * ed };
            let (k1e, k1v) = (ed, acc(e, ed));
            let (k2e, k2v) = (
                ed + 0.5 * h * k1v,
                acc(e + 0.5 * h * k1e, ed + 0.5 * h * k1v),
            );
            let (k3e, k3v) = (
                ed + 0.5 * h * k2v,
                acc(e + 0.5 * h * k2e, ed + 0.5 * h * k2v),
            );
            let (k4e, k4v) = (ed + h * k3v, acc(e + h * k3e, ed + h * k3v));
            e += h / 6.0 * (k1e + 2.0 * k2e + 2.0 * k3e + k4e);
            ed += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        out.push(e);
    }
    out
}

#[test]
fn error_equation_solution_matches_a_fine_rk4_reference() {
    for (kp, kd) in [
        (5000.0, 2000.0),
        (1e5, 443.0),
        (18000.0, 268.0),
        (100.0, 20.0),
    ] {
        let (e0, ed0, n) = (1e-3, -0.02, 3.0);
        let reference = rk4_zoh(e0, ed0, kp, kd, n, 50, true);
        let (mut e, mut ed) = (e0, ed0);
        for (k, r) in reference.iter().enumerate() {
            (e, ed) = error_step(e, ed, kp, kd, n, DT);
            let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                (e - r).abs() <= 1e-10 * scale,
                "Kp {kp} Kd {kd} period {k}: {e} vs RK4 {r}"
            );
        }
    }
    // With slow gains the hold hardly matters: the continuous Eq. 44 gives the same error.
    let held = rk4_zoh(1e-3, 0.0, 100.0, 20.0, 0.5, 500, true);
    let cont = rk4_zoh(1e-3, 0.0, 100.0, 20.0, 0.5, 500, false);
    for (a, b) in held.iter().zip(&cont) {
        assert!((a - b).abs() < 0.02 * 1e-3, "{a} vs continuous {b}");
    }
}

#[test]
fn sampled_spectral_radius_matches_eigenvalues_and_jury() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..500 {
        let kp: f64 = rng.random_range(1.0..3e6);
        let kd: f64 = rng.random_range(0.1..2500.0);
        let a = Matrix2::new(
            1.0 - 0.5 * kp * DT * DT,
            DT - 0.5 * kd * DT * DT,
            -kp * DT,
            1.0 - kd * DT,
        );
        let rho = a
            .complex_eigenvalues()
            .iter()
            .fold(0.0f64, |m, l| m.max(l.norm()));
        let ours = sampled_spectral_radius(kp, kd, DT);
        assert!(
            (ours - rho).abs() < 1e-6 * rho.max(1.0),
            "Kp {kp} Kd {kd}: {ours} vs {rho}"
        );
        // Jury: stable iff 0 < Kp dt^2 / 2 < Kd dt < 2.
        let jury = 0.5 * kp * DT * DT < kd * DT && kd * DT < 2.0;
        if (rho - 1.0).abs() > 1e-6 {
            assert_eq!(rho < 1.0, jury, "Kp {kp} Kd {kd}: rho {rho}");
        }
    }
    // Table III's CTC at 1 ms sits on the boundary: one error mode at z = -1.
    assert!((sampled_spectral_radius(5000.0, 2000.0, DT) - 1.0).abs() < 1e-12);
}

#[test]
fn same_seed_same_gains_and_byte_identical_summaries() {
    let s = scenario(ControllerKind::GaCtc, 2.0);
    let (a, ta) = run(&s);
    let (b, tb) = run(&s);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert_eq!(ta.samples, tb.samples);
    let mut other = s.clone();
    other.seed += 1;
    let (_, tc) = run(&other);
    assert!(
        ta.samples
            .iter()
            .zip(&tc.samples)
            .any(|(x, y)| x.kp != y.kp),
        "another seed gives other gains"
    );
    // Two comparisons write the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let robot = RobotParams::default();
    let j1 = json(&run_compare(&s, &robot, &[PlantKind::Analytic], dir.path()).unwrap());
    let j2 = json(&run_compare(&s, &robot, &[PlantKind::Analytic], dir.path()).unwrap());
    assert_eq!(j1, j2);
}

#[test]
fn control_step_does_not_allocate() {
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let mut c = GaCtc::new(model, GaSettings::default(), DT, 1, None);
    let traj = Septic::paper();
    let before = allocations();
    for k in 0..200 {
        let t = k as f64 * DT;
        let r = traj.eval(t);
        let measured = State {
            x: r.x - Vector4::repeat(1e-4 * (1.0 + (k as f64 * 0.3).sin())),
            xd: r.xd,
        };
        c.compute(t, &r, &measured).unwrap();
    }
    assert_eq!(allocations() - before, 0);
    // The counter works: a Vec allocates.
    let v = std::hint::black_box(vec![0u8; 16]);
    assert!(allocations() > before && v.len() == 16);
}

/// Drive GA-CTC with errors that follow Eq. 44 exactly under its own gains and a constant N:
/// the residual estimate recovers N.
#[test]
fn n_estimate_recovers_the_n_of_the_error_equation() {
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let mut c = GaCtc::new(model, GaSettings::default(), DT, 1, None);
    let traj = Septic::paper();
    let n = Vector4::new(3.0, -5.0, 4.5, 0.5);
    let (mut e, mut ed) = (Vector4::repeat(1e-3), Vector4::zeros());
    for k in 0..200 {
        let t = k as f64 * DT;
        let r = traj.eval(t);
        let measured = State {
            x: r.x - e,
            xd: r.xd - ed,
        };
        let out = c.compute(t, &r, &measured).unwrap();
        for j in 0..4 {
            (e[j], ed[j]) = error_step(e[j], ed[j], out.kp[j], out.kd[j], n[j], DT);
        }
    }
    let err = (c.n_estimate() - n).amax();
    assert!(err < 1e-6, "N estimate {:?} vs {n:?}", c.n_estimate());
}

#[test]
fn bad_settings_name_the_field_and_the_range() {
    for (toml, field, range) in [
        ("population = 2", "controller.ga.population", "[4, 1000]"),
        (
            "kp_bounds = [0.0, 10.0]",
            "controller.ga.kp_bounds",
            "0 < min < max",
        ),
        (
            "kd_bounds = [5.0, 1.0]",
            "controller.ga.kd_bounds",
            "0 < min < max",
        ),
        (
            "max_spectral_radius = 1.0",
            "controller.ga.max_spectral_radius",
            "(0, 1)",
        ),
        (
            "mutation_rate = 1.5",
            "controller.ga.mutation_rate",
            "[0, 1]",
        ),
        ("elite = 50", "controller.ga.elite", "[0, 49]"),
        (
            "horizon_steps = 0",
            "controller.ga.horizon_steps",
            "[1, 10000]",
        ),
        (
            "max_error_acceleration = -1.0",
            "controller.ga.max_error_acceleration",
            "(0, inf]",
        ),
        (
            "kd_bounds = [1.0, 5.0]",
            "controller.ga.kd_bounds",
            "no candidate is feasible",
        ),
    ] {
        let text = format!("[controller.ga]\n{toml}\n");
        let e = Scenario::from_toml_str(&text, "s.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.toml") && e.contains(field) && e.contains(range),
            "{toml}: {e}"
        );
        assert!(!e.contains('\n'), "one line: {e}");
    }
    let e = Scenario::from_toml_str("[controller.ga]\npopulaton = 50\n", "s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("populaton"), "{e}");
    // The embedded scenario spells out the defaults.
    assert_eq!(Scenario::default().controller.ga, GaSettings::default());
}

/// The targets of GA-CTC against CTC (docs/ga.md) on the analytic plant with the default friction
/// and disturbance: |e| < 1e-4 after 1 s, faster settling, less fluctuation on every axis.
#[test]
fn ga_ctc_beats_ctc_on_the_analytic_plant() {
    let (ctc, _) = run(&scenario(ControllerKind::Ctc, 10.0));
    let (ga, _) = run(&scenario(ControllerKind::GaCtc, 10.0));
    for (i, name) in upsps_twin::robot::names::AXIS_NAMES.iter().enumerate() {
        let (c, g) = (ctc.axes.get(i), ga.axes.get(i));
        eprintln!(
            "{name}: max|e|>=1s ctc {:.3e} ga {:.3e}; settle ctc {:?} ga {:?}; std ctc {:?} ga {:?}",
            c.max_abs_error_after_1s.expect("the run lasts over 1 s"),
            g.max_abs_error_after_1s.expect("the run lasts over 1 s"),
            c.settle_time_1e4,
            g.settle_time_1e4,
            c.std_after_1s,
            g.std_after_1s
        );
        assert!(
            g.max_abs_error_after_1s.expect("the run lasts over 1 s") < 1e-4,
            "{name}: GA-CTC |e| after 1 s"
        );
        let settle = |t: Option<f64>| t.unwrap_or(f64::INFINITY);
        assert!(g.settle_time_1e4.is_some(), "{name}: GA-CTC settles");
        assert!(
            settle(g.settle_time_1e4) < settle(c.settle_time_1e4),
            "{name}: GA-CTC converges faster"
        );
        assert!(
            g.std_after_1s.expect("the run lasts over 1 s")
                < c.std_after_1s.expect("the run lasts over 1 s"),
            "{name}: GA-CTC fluctuates less"
        );
    }
}

#[test]
fn compare_rows_follow_the_schema_and_rapier_is_reported_not_faked() {
    let s = scenario(ControllerKind::Ctc, 0.3);
    let robot = RobotParams::default();
    let dir = tempfile::tempdir().unwrap();
    let report = run_compare(&s, &robot, &[PlantKind::Analytic], dir.path()).unwrap();
    assert_eq!(report.rows.len(), 8);
    let v = serde_json::to_value(&report.rows).unwrap();
    let mut keys: Vec<&String> = v[0].as_object().unwrap().keys().collect();
    keys.sort();
    let mut want = [
        "plant",
        "controller",
        "axis",
        "rms_error",
        "max_abs_error_after_1s",
        "settle_time_1e4",
        "std_after_1s",
        "max_abs_tau",
        "kp_min",
        "kp_max",
        "kd_min",
        "kd_max",
    ];
    want.sort();
    assert_eq!(keys, want);
    let back: Vec<CompareRow> = serde_json::from_value(v).unwrap();
    assert_eq!(back, report.rows);
    let ctrl: Vec<&str> = report.rows.iter().map(|r| r.controller.as_str()).collect();
    assert_eq!(&ctrl[..5], ["ctc", "ctc", "ctc", "ctc", "ga-ctc"]);

    // Rapier alone: rows for it, or an error that names it. Both: its rows, or a note.
    match run_compare(&s, &robot, &[PlantKind::Rapier], dir.path()) {
        Ok(r) => assert!(r.rows.len() == 8 && r.rows.iter().all(|x| x.plant == "rapier")),
        Err(CompareError::PlantUnavailable { plant, .. }) => assert_eq!(plant, "rapier"),
        Err(e) => panic!("unexpected error: {e}"),
    }
    let both = run_compare(
        &s,
        &robot,
        &[PlantKind::Analytic, PlantKind::Rapier],
        dir.path(),
    )
    .unwrap();
    let rapier_rows = both.rows.iter().filter(|r| r.plant == "rapier").count();
    assert!(
        rapier_rows == 8 || (rapier_rows == 0 && both.notes.iter().any(|n| n.contains("rapier"))),
        "rapier rows {rapier_rows}, notes {:?}",
        both.notes
    );
    assert_eq!(
        both.rows.iter().filter(|r| r.plant == "analytic").count(),
        8
    );

    // The figures: one PNG and one SVG per axis, with their text.
    let files = write_plots(&report, dir.path()).unwrap();
    assert_eq!(files.len(), 8);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert!(
            bytes.len() > 20_000,
            "{} is {} bytes",
            f.display(),
            bytes.len()
        );
        if f.extension().unwrap() == "svg" {
            let text = String::from_utf8(bytes).unwrap();
            assert!(
                text.contains("CTC vs GA-CTC") && text.contains("(d) Kp"),
                "{}",
                f.display()
            );
        }
    }
}
