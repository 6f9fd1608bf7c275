//! The rapier plant against the analytic plant, in open and closed loop, and its integrity
//! errors. Run with `cargo test --release --test rapier_plant -- --nocapture` to see the
//! measured figures (docs/rapier.md, "How close it is").

use nalgebra::Vector4;
use upsps_twin::export::urdf::urdf;
use upsps_twin::plant::analytic::{AnalyticConfig, AnalyticPlant};
use upsps_twin::plant::imperfections::{Disturbance, Friction, Mismatch};
use upsps_twin::plant::rapier::{RapierConfig, RapierPlant, RapierSettings};
use upsps_twin::plant::{Plant, PlantError};
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::kinematics::update_kinematics;
use upsps_twin::robot::link_poses::link_poses;
use upsps_twin::robot::ModelError;
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use upsps_twin::run::build::{build_plant, run_scenario};
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{PlantKind, Scenario};
use upsps_twin::trajectory::Septic;

const DT: f64 = 1e-3;

fn frictionless() -> Friction {
    Friction {
        enabled: false,
        ..Default::default()
    }
}

fn rapier(
    params: &RobotParams,
    settings: &RapierSettings,
    friction: Friction,
    x0: State,
) -> Result<RapierPlant, PlantError> {
    RapierPlant::new(RapierConfig {
        params,
        settings,
        friction,
        disturbance: Disturbance::none(),
        initial: x0,
        dt: DT,
        closure_bound: 1e-3,
    })
}

/// The analytic reference: RK4 with 4 sub-steps per period.
fn analytic(params: &RobotParams, friction: Friction, x0: State) -> AnalyticPlant {
    let model = RobotModel::new(params, Variant::Exact);
    AnalyticPlant::new(AnalyticConfig {
        model,
        friction,
        disturbance: Disturbance::none(),
        initial: x0,
        dt: DT,
        substeps: 4,
    })
    .unwrap()
}

/// Inverse-dynamics feedforward of the paper trajectory plus a small sinusoid per limb.
fn open_loop_forces(model: &RobotModel, data: &mut ModelData, tr: &Septic, t: f64) -> Vector4<f64> {
    let r = tr.eval(t);
    evaluate(model, data, &r.x, &r.xd);
    let ff = inverse_dynamics(data, &r.xdd, &Vector4::zeros()).unwrap();
    let w = 2.0 * std::f64::consts::PI * 2.0 * t;
    ff + Vector4::new(
        1.0 * w.sin(),
        0.6 * (w + 1.0).sin(),
        -0.4 * (w + 2.0).sin(),
        0.2 * (w + 3.0).sin(),
    )
}

/// Max |x_analytic - x_rapier| per axis over 0.5 s of the same forces from the same state.
fn open_loop_divergence(settings: &RapierSettings, friction: Friction) -> Vector4<f64> {
    let p = RobotParams::default();
    let model = RobotModel::new(&p, Variant::Exact);
    let mut data = ModelData::new();
    let tr = Septic::paper();
    let x0 = State {
        x: tr.eval(0.0).x,
        xd: Vector4::zeros(),
    };
    let mut a = analytic(&p, friction, x0);
    let mut r = rapier(&p, settings, friction, x0).unwrap();
    let mut worst = Vector4::<f64>::zeros();
    for k in 0..500 {
        let tau = open_loop_forces(&model, &mut data, &tr, k as f64 * DT);
        a.step(&tau).unwrap();
        r.step(&tau).unwrap();
        worst = worst.sup(&(a.state().x - r.state().x).abs());
    }
    worst
}

#[test]
fn open_loop_rapier_follows_the_analytic_plant() {
    let s = RapierSettings::default();
    let explicit = RapierSettings {
        friction_theta: 0.0,
        ..Default::default()
    };
    let multibody = RapierSettings::multibody();
    let free = open_loop_divergence(&s, frictionless());
    let fr = open_loop_divergence(&s, Friction::default());
    let fr0 = open_loop_divergence(&explicit, Friction::default());
    let mb = open_loop_divergence(&multibody, frictionless());
    let mbf = open_loop_divergence(&multibody, Friction::default());
    eprintln!("open loop, 0.5 s, max |x_analytic - x_rapier| [z m, phi_x, phi_y, phi_z rad]:");
    for (label, d) in [
        ("frictionless", free),
        ("default friction, theta = 1", fr),
        ("default friction, theta = 0", fr0),
        ("multibody 1x3x2, frictionless", mb),
        ("multibody 1x3x2, friction", mbf),
    ] {
        eprintln!(
            "  {label:<28} {:.2e} {:.2e} {:.2e} {:.2e}",
            d[0], d[1], d[2], d[3]
        );
    }
    // Measured with the default solver settings (1 x 6 x 2): 3e-6 m and 2e-5 rad frictionless
    // (rapier's symplectic Euler is first order: half with twice the sub-steps); 2e-6 with
    // explicit friction; 1.5e-4 rad in yaw with the implicit (theta = 1) friction, whose first-
    // order error the near-singular yaw direction magnifies.
    assert!(free.amax() < 1e-4, "frictionless divergence {free:?}");
    assert!(
        fr0.amax() < 2e-5,
        "divergence with explicit friction {fr0:?}"
    );
    assert!(fr.amax() < 1e-3, "divergence with implicit friction {fr:?}");
    assert!(mb.amax() < 1e-4, "multibody divergence {mb:?}");
    // The multibody's dof damping is rapier's exact implicit form of the friction's secant.
    assert!(
        mbf.amax() < 1e-4,
        "multibody divergence with friction {mbf:?}"
    );
    // docs/rapier.md's table quotes these figures.
    let page =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/rapier.md")).unwrap();
    let pos = |d: &Vector4<f64>| d[0].max(0.0);
    let ang = |d: &Vector4<f64>| d[1].max(d[2]).max(d[3]);
    for row in [
        format!(
            "| open loop, 0.5 s, same forces, frictionless: analytic vs rapier | within {:.1e} m and {:.1e} rad",
            pos(&free),
            ang(&free)
        ),
        format!(
            "| open loop with friction | {:.1e} rad | {:.1e} rad |",
            ang(&fr),
            ang(&mbf)
        ),
    ] {
        assert!(page.contains(&row), "docs/rapier.md should say {row:?}");
    }
}

#[test]
fn the_multibody_scenario_file_is_the_multibody_preset() {
    let s = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/models/scenarios/rapier_multibody.toml"
    )))
    .unwrap();
    assert_eq!(s.rapier, RapierSettings::multibody());
    assert_eq!(s.plant.kind, PlantKind::Rapier);
}

#[test]
fn closed_loop_on_the_multibody_preset() {
    // Frictionless (the marginal Kd dt = 2 mode undamped): under 1e-4 like the analytic plant.
    // With friction and disturbance: within 5 % of the analytic plant on every axis (the docs
    // say 2 %).
    for friction in [false, true] {
        let mut s = Scenario::default();
        s.friction.enabled = friction;
        s.disturbance.enabled = friction;
        let a = run(&s);
        s.plant.kind = PlantKind::Rapier;
        s.rapier = RapierSettings::multibody();
        let r = run(&s);
        report(&format!("rapier multibody, CTC, friction {friction}"), &r);
        assert!(r.completed(), "{:?}", r.error());
        for i in 0..4 {
            let (e, ea) = (
                r.axes
                    .get(i)
                    .max_abs_error_after_1s
                    .expect("the run lasts over 1 s"),
                a.axes
                    .get(i)
                    .max_abs_error_after_1s
                    .expect("the run lasts over 1 s"),
            );
            if friction {
                assert!(
                    (e - ea).abs() < 0.05 * ea,
                    "axis {i}: {e:e} vs analytic {ea:e}"
                );
            } else {
                assert!(e < 1e-4, "axis {i}: max |e| after 1 s = {e:e}");
            }
        }
        assert!(r.max_abs_tau < 500.0, "peak |tau| {}", r.max_abs_tau);
        assert!(
            r.max_loop_closure_error < 1e-6,
            "{:e}",
            r.max_loop_closure_error
        );
    }
}

fn run(scenario: &Scenario) -> Summary {
    run_scenario(scenario, &RobotParams::default(), &mut NullRecorder).unwrap()
}

fn report(label: &str, s: &Summary) {
    let a = &s.axes;
    eprintln!(
        "{label}: completed {} | max |e| after 1 s: z {:.2e} m, phi_x {:.2e}, phi_y {:.2e}, phi_z {:.2e} rad | final |e| max {:.2e} | peak |tau| {:.1} N | max closure {:.2e} m",
        s.completed(),
        a.z.max_abs_error_after_1s.expect("the run lasts over 1 s"),
        a.phi_x.max_abs_error_after_1s.expect("the run lasts over 1 s"),
        a.phi_y.max_abs_error_after_1s.expect("the run lasts over 1 s"),
        a.phi_z.max_abs_error_after_1s.expect("the run lasts over 1 s"),
        (0..4).map(|i| a.get(i).final_abs_error).fold(0.0, f64::max),
        s.max_abs_tau,
        s.max_loop_closure_error,
    );
}

#[test]
fn closed_loop_ctc_tracks_the_paper_trajectory_with_matched_parameters() {
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    let r = run(&s);
    report("rapier, CTC, no friction, no disturbance", &r);
    assert!(r.completed(), "{:?}", r.error());
    for i in 0..4 {
        let e = r
            .axes
            .get(i)
            .max_abs_error_after_1s
            .expect("the run lasts over 1 s");
        assert!(e < 1e-4, "axis {i}: max |e| after 1 s = {e:e}");
    }
    assert!(
        r.max_loop_closure_error < 1e-6,
        "{:e}",
        r.max_loop_closure_error
    );
    assert!(
        r.max_loop_closure_error > 0.0,
        "the closure error is measured"
    );
}

#[test]
fn closed_loop_with_default_friction_and_disturbance_stays_stable() {
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    let r = run(&s);
    s.plant.kind = PlantKind::Analytic;
    let a = run(&s);
    report("rapier,   CTC, default friction + disturbance", &r);
    report("analytic, CTC, default friction + disturbance", &a);
    assert!(r.completed(), "{:?}", r.error());
    for i in 0..4 {
        let (er, ea) = (
            r.axes
                .get(i)
                .max_abs_error_after_1s
                .expect("the run lasts over 1 s"),
            a.axes
                .get(i)
                .max_abs_error_after_1s
                .expect("the run lasts over 1 s"),
        );
        assert!(
            er < 2.0 * ea + 1e-4,
            "axis {i}: rapier {er:e} vs analytic {ea:e}"
        );
    }
    assert!(
        r.max_abs_tau < 2.0 * a.max_abs_tau,
        "{} vs {}",
        r.max_abs_tau,
        a.max_abs_tau
    );
    assert!(
        r.max_loop_closure_error < 1e-6,
        "{:e}",
        r.max_loop_closure_error
    );
}

#[test]
fn explicit_friction_destabilises_the_paper_gains() {
    // Why friction_theta defaults to 1: with the tanh law as explicit forces the closed loop
    // (Kd dt = 2, marginally stable) diverges within a few seconds.
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.disturbance.enabled = false;
    s.duration = 6.0;
    s.rapier.friction_theta = 0.0;
    let r = run(&s);
    report("rapier, CTC, friction as explicit forces", &r);
    let worst = (0..4)
        .map(|i| {
            r.axes
                .get(i)
                .max_abs_error_after_1s
                .expect("the run lasts over 1 s")
        })
        .fold(0.0, f64::max);
    assert!(
        !r.completed() || worst > 1e-3,
        "expected divergence, got {worst:e}"
    );
}

#[test]
fn a_leg_past_its_stroke_stops_the_plant() {
    let p = RobotParams::default();
    let x0 = Scenario::default().initial_state();
    let mut plant = rapier(&p, &RapierSettings::default(), frictionless(), x0).unwrap();
    // Pull the central limb in hard: the platform drops until a limb leaves its stroke.
    let model = RobotModel::new(&p, Variant::Exact);
    let mut data = ModelData::new();
    evaluate(&model, &mut data, &x0.x, &x0.xd);
    let hold = inverse_dynamics(&data, &Vector4::zeros(), &Vector4::zeros()).unwrap();
    let tau = hold - Vector4::new(300.0, 0.0, 0.0, 0.0);
    let mut err = None;
    for _ in 0..2000 {
        if let Err(e) = plant.step(&tau) {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(PlantError::Model(ModelError::StrokeLimit {
            length,
            min,
            max,
            limb,
        })) => {
            assert!(
                length < min || length > max,
                "{limb}: {length} in [{min}, {max}]"
            );
            let msg = PlantError::Model(ModelError::StrokeLimit {
                length,
                min,
                max,
                limb,
            })
            .to_string();
            assert!(msg.contains("outside its stroke"), "{msg}");
        }
        other => panic!("expected a stroke-limit error, got {other:?}"),
    }
}

#[test]
fn excess_closure_error_stops_the_plant() {
    // A bound below what the solver achieves.
    let p = RobotParams::default();
    let x0 = Scenario::default().initial_state();
    let mut plant = RapierPlant::new(RapierConfig {
        params: &p,
        settings: &RapierSettings::default(),
        friction: frictionless(),
        disturbance: Disturbance::none(),
        initial: x0,
        dt: DT,
        closure_bound: 1e-13,
    })
    .unwrap();
    match plant.step(&Vector4::new(146.0, -20.0, -17.0, -19.0)) {
        Err(PlantError::Closure { leg, error, bound }) => {
            assert!(
                (1..=3).contains(&leg) && error > bound,
                "{leg} {error} {bound}"
            );
        }
        other => panic!("expected a closure error, got {other:?}"),
    }
    // A solver too coarse for the paper's gains: the loops open and the run stops, saying why.
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    s.rapier.solver_iterations = 1;
    s.rapier.pgs_iterations = 1;
    let r = run(&s);
    assert!(!r.completed());
    let e = r.error().unwrap_or_default();
    assert!(
        e.contains("loop-closure error") && e.contains("limits.max_closure_error"),
        "{e}"
    );
    assert!(
        r.max_loop_closure_error > 5e-4,
        "{}",
        r.max_loop_closure_error
    );
}

#[test]
fn non_finite_forces_are_reported_as_divergence() {
    let p = RobotParams::default();
    let x0 = Scenario::default().initial_state();
    let mut plant = rapier(&p, &RapierSettings::default(), frictionless(), x0).unwrap();
    match plant.step(&Vector4::new(f64::NAN, 0.0, 0.0, 0.0)) {
        Err(PlantError::Diverged { what, .. }) => assert!(what.contains("tau0"), "{what}"),
        other => panic!("expected divergence, got {other:?}"),
    }
    // A finite force that sends the bodies to infinity: rapier quarantines them.
    let mut plant = rapier(&p, &RapierSettings::default(), frictionless(), x0).unwrap();
    match plant.step(&Vector4::new(0.0, 1e300, 0.0, 0.0)) {
        Err(PlantError::Diverged { what, .. }) => assert!(what.contains("link"), "{what}"),
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn links_start_at_the_analytic_poses_and_follow_them() {
    let p = RobotParams::default();
    let model = RobotModel::new(&p, Variant::Exact);
    let mut data = ModelData::new();
    // A moving start: the assembly also sets the bodies' velocities.
    let mut x0 = Scenario::default().initial_state();
    x0.xd = Vector4::new(0.01, 0.02, -0.01, 0.03);
    let mut plant = rapier(&p, &RapierSettings::default(), frictionless(), x0).unwrap();
    let s = plant.state();
    assert!((s.x - x0.x).amax() < 1e-12, "{:?}", s.x - x0.x);
    assert!((s.xd - x0.xd).amax() < 1e-7, "{:?}", s.xd - x0.xd);
    let check = |plant: &RapierPlant, data: &mut ModelData, tol: f64| {
        let st = plant.state();
        update_kinematics(&model, data, &st.x, &st.xd);
        let want = link_poses(&model, data);
        for (k, got) in plant.link_poses().iter().enumerate() {
            let dp = (got.translation.vector - want[k].translation.vector).norm();
            let dr = (got.rotation.inverse() * want[k].rotation).angle();
            assert!(
                dp < tol && dr < 1e-4_f64.max(tol),
                "link {k}: {dp:e} m, {dr:e} rad"
            );
        }
        let q = plant.telemetry().q;
        assert!((q - data.q).amax() < tol, "{:?} vs {:?}", q, data.q);
    };
    check(&plant, &mut data, 1e-12);
    let tau = {
        evaluate(&model, &mut data, &x0.x, &x0.xd);
        inverse_dynamics(&data, &Vector4::zeros(), &Vector4::zeros()).unwrap()
    };
    for _ in 0..200 {
        plant.step(&tau).unwrap();
    }
    check(&plant, &mut data, 1e-6);
}

#[test]
fn the_plant_honours_the_mismatched_parameters() {
    // Forces that hold the nominal robot still let a platform with a 1 kg payload sink.
    let nominal = RobotParams::default();
    let heavy = Mismatch {
        payload_mass: 1.0,
        ..Default::default()
    }
    .apply(&nominal);
    let x0 = Scenario::default().initial_state();
    let model = RobotModel::new(&nominal, Variant::Exact);
    let mut data = ModelData::new();
    evaluate(&model, &mut data, &x0.x, &x0.xd);
    let hold = inverse_dynamics(&data, &Vector4::zeros(), &Vector4::zeros()).unwrap();
    let mut z = Vec::new();
    for params in [&nominal, &heavy] {
        let mut plant = rapier(params, &RapierSettings::default(), frictionless(), x0).unwrap();
        for _ in 0..50 {
            plant.step(&hold).unwrap();
        }
        z.push(plant.state().x[0] - x0.x[0]);
    }
    eprintln!("z drift after 50 ms under nominal holding forces: nominal {:.2e} m, +1 kg payload {:.2e} m", z[0], z[1]);
    assert!(z[0].abs() < 1e-6, "nominal robot drifts {:e} m", z[0]);
    // About 1/2 g m_p / m_eff t^2: millimetres, downwards.
    assert!(z[1] < -1e-3, "payload robot moved {:e} m", z[1]);
}

#[test]
fn bad_builds_are_clear_errors() {
    let p = RobotParams::default();
    let x0 = Scenario::default().initial_state();
    // A URDF of another robot does not close its loops for these parameters.
    let other = Mismatch {
        platform_point_offset: [[0.05, 0.0, 0.0], [0.0; 3], [0.0; 3]],
        ..Default::default()
    }
    .apply(&p);
    let cfg = RapierConfig {
        params: &p,
        settings: &RapierSettings::default(),
        friction: frictionless(),
        disturbance: Disturbance::none(),
        initial: x0,
        dt: DT,
        closure_bound: 1e-3,
    };
    let e = RapierPlant::from_urdf(&urdf(&other), "other.urdf", cfg)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("other.urdf") && e.contains("do not close"),
        "{e}"
    );

    // A URDF file cannot take a scenario mismatch.
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.rapier.urdf = Some("models/upsps.urdf".into());
    s.mismatch.payload_mass = 0.5;
    let e = build_plant(&s, &p).err().unwrap().to_string();
    assert!(
        e.contains("rapier.urdf") || e.contains("[rapier] urdf"),
        "{e}"
    );
    // ... but the committed file builds the default robot.
    s.mismatch = Mismatch::default();
    s.rapier.urdf = Some(concat!(env!("CARGO_MANIFEST_DIR"), "/models/upsps.urdf").into());
    assert!(build_plant(&s, &p).is_ok());

    // Solver settings are validated with the field name.
    let e = Scenario::from_toml_str("[rapier]\nsubsteps = 0\n", "s.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.toml") && e.contains("rapier.substeps") && e.contains("[1, 1000]"),
        "{e}"
    );
    let e = Scenario::from_toml_str("[rapier]\narticulation = \"soft\"\n", "s.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.toml") && e.contains("soft"), "{e}");
}
