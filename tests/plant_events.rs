//! Timed plant events (`[[event]]`, docs/model.md, Plant events): the analytic plant carries the
//! payload from the event's step on, the rapier plant agrees with it, the run's MCAP and
//! summary list the events, and a study can vary their keys. Run with `-- --nocapture` to see
//! the measured figures.

use nalgebra::Vector4;
use upsps_twin::experiments::study::Study;
use upsps_twin::plant::payload::{with_point_mass, Payload};
use upsps_twin::plant::rapier::RapierSettings;
use upsps_twin::record::inspect::read_run;
use upsps_twin::record::mcap::RUN_EPOCH_NS;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::run::build::{build_plant, run_scenario};
use upsps_twin::run::outcome::{format_table, Summary};
use upsps_twin::run::scenario::{PlantKind, Scenario};
use upsps_twin::trajectory::Septic;

/// No friction, no disturbance, at rest on the reference's start, one event at 0.1 s.
fn quiet(event: &str) -> Scenario {
    Scenario::from_toml_str(
        &format!(
            "duration = 0.5\n[initial]\nerror = [0.0, 0.0, 0.0, 0.0]\n[friction]\nenabled = false\n\
             [disturbance]\nenabled = false\n[plant]\nsubsteps = 4\n{event}"
        ),
        "events.toml",
    )
    .unwrap()
}

/// The forces that hold `params`' robot still at `x` (gravity only).
fn holding(params: &RobotParams, x: &Vector4<f64>) -> (Vector4<f64>, ModelData) {
    let model = RobotModel::new(params, Variant::Exact);
    let mut data = ModelData::new();
    evaluate(&model, &mut data, x, &Vector4::zeros());
    let tau = inverse_dynamics(&data, &Vector4::zeros(), &Vector4::zeros()).unwrap();
    (tau, data)
}

#[test]
fn after_a_1_kg_event_at_a0_holding_still_takes_1_kg_g_more_upwards() {
    let s = quiet("[[event]]\ntime = 0.1\npayload_mass = 1.0\n");
    let p = RobotParams::default();
    let x0 = s.initial_state().x;
    let (tau, _) = holding(&p, &x0);
    let payload = Payload {
        mass: 1.0,
        position: nalgebra::Vector3::zeros(),
    };
    let (tau1, data) = holding(&with_point_mass(&p, &payload), &x0);
    // The extra force in generalised coordinates, J^T (tau1 - tau): m g on z, no moment (A0).
    let extra = data.jac.transpose() * (tau1 - tau);
    let g = p.gravity().norm();
    eprintln!("extra generalised force after the event: {extra:?} (m g = {g})");
    assert!((extra[0] - g).abs() < 1e-9, "{extra:?}");
    assert!(extra.fixed_rows::<3>(1).norm() < 1e-9, "{extra:?}");

    // The plant: held by `tau` until the event's step (100), then by `tau1` it stays still;
    // by `tau` alone it falls from step 100 on, and not before.
    let still = |switch: bool| {
        let mut plant = build_plant(&s, &p).unwrap();
        let mut z = Vec::new();
        for k in 0..200 {
            let f = if switch && k >= 100 { tau1 } else { tau };
            plant.step(&f).unwrap();
            z.push(plant.state().x[0] - x0[0]);
        }
        z
    };
    let held = still(true);
    let dropped = still(false);
    let worst = held.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    eprintln!(
        "held: max |dz| {worst:.2e} m; dropped: dz at 0.2 s {:.3e} m",
        dropped[199]
    );
    assert!(worst < 1e-10, "held still within {worst:e} m");
    assert!(
        dropped[99].abs() < 1e-10,
        "moved before the event: {}",
        dropped[99]
    );
    assert!(dropped[100] < -1e-9, "did not fall at the event's step");
    // Free fall of 1 kg against the rest held: the platform sinks by millimetres in 0.1 s.
    assert!(dropped[199] < -1e-3, "{}", dropped[199]);
}

/// Over 0.5 s of the nominal robot's feedforward along the paper move: max |x_analytic -
/// x_rapier| with `s`'s events, and max |x - x without the events| of the analytic plant (what
/// the events change: the payload sags under forces that do not carry it).
fn open_loop(s: &Scenario) -> (f64, f64) {
    let p = RobotParams::default();
    let tr = Septic::paper();
    let model = RobotModel::new(&p, Variant::Exact);
    let mut data = ModelData::new();
    let mut no_event = s.clone();
    no_event.events.clear();
    let mut plants = [PlantKind::Analytic, PlantKind::Rapier].map(|kind| {
        let mut s = s.clone();
        s.plant.kind = kind;
        build_plant(&s, &p).unwrap()
    });
    let mut reference = build_plant(&no_event, &p).unwrap();
    let (mut apart, mut effect) = (0.0f64, 0.0f64);
    for k in 0..500 {
        let r = tr.eval(k as f64 * s.control_period);
        evaluate(&model, &mut data, &r.x, &r.xd);
        let tau = inverse_dynamics(&data, &r.xdd, &Vector4::zeros()).unwrap();
        for pl in plants.iter_mut().chain([&mut reference]) {
            pl.step(&tau).unwrap();
        }
        let [a, b] = [plants[0].state(), plants[1].state()];
        apart = apart.max((a.x - b.x).amax());
        effect = effect.max((a.x - reference.state().x).amax());
    }
    (apart, effect)
}

#[test]
fn the_rapier_plant_follows_the_analytic_plant_through_an_event() {
    let event =
        "[[event]]\ntime = 0.3\npayload_mass = 0.3\npayload_position = [0.03, -0.02, 0.01]\n";
    let (apart, effect) = open_loop(&quiet(event));
    let (baseline, _) = open_loop(&quiet(""));
    eprintln!(
        "open loop, 0.5 s, 0.3 kg event at 0.3 s: analytic vs rapier {apart:.2e} \
         ({baseline:.2e} without the event); with the event vs without (analytic) {effect:.2e} \
         (m, rad)"
    );
    // Within the bound of the rapier_plant tests without events (1e-4), and far closer than
    // the event moves the platform.
    assert!(apart < 1e-4, "{apart:e}");
    assert!(effect > 100.0 * apart, "{effect:e} vs {apart:e}");
}

#[test]
fn pick_and_place_on_both_plants_restores_the_unloaded_robot() {
    // Pick and place: after the place the plant is the one without payload again, so the
    // unloaded forces hold it still after 0.3 s exactly as before 0.1 s.
    let s = quiet(
        "[[event]]\ntime = 0.1\npayload_mass = 2.0\n[[event]]\ntime = 0.3\npayload_mass = 0.0\n",
    );
    let p = RobotParams::default();
    let x0 = s.initial_state().x;
    let (tau, _) = holding(&p, &x0);
    let heavy = with_point_mass(&p, &s.events[0].payload());
    let (tau2, _) = holding(&heavy, &x0);
    let plants = [
        (PlantKind::Analytic, RapierSettings::default()),
        (PlantKind::Rapier, RapierSettings::default()),
        (PlantKind::Rapier, RapierSettings::multibody()),
    ];
    for (kind, rapier) in plants {
        let mut s = s.clone();
        s.plant.kind = kind;
        s.rapier = rapier;
        let mut plant = build_plant(&s, &p).unwrap();
        let mut worst = 0.0f64;
        for k in 0..450 {
            let f = if (100..300).contains(&k) { tau2 } else { tau };
            plant.step(&f).unwrap();
            worst = worst.max((plant.state().x - x0).amax());
        }
        let what = format!("{} {:?}", kind.as_str(), s.rapier.articulation);
        eprintln!("{what}: pick and place held within {worst:.2e}");
        // Rapier's constraint solver holds a static pose to its own small error.
        let bound = if kind == PlantKind::Analytic {
            1e-10
        } else {
            1e-5
        };
        assert!(worst < bound, "{what}: {worst:e}");
    }
}

#[test]
fn the_events_are_in_the_mcap_and_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let text = "duration = 0.5\n[record]\ndecimation = 7\n[[event]]\ntime = 0.1004\npayload_mass = 1.0\npayload_position = [0.03, -0.02, 0.01]\n[[event]]\ntime = 0.3\npayload_mass = 0.0\n";
    let s = Scenario::from_toml_str(text, "events.toml").unwrap();
    let robot = RobotParams::default();
    let mut rec = McapRecorder::create(&path, RunInfo::new(&s, &robot)).unwrap();
    let summary = run_scenario(&s, &robot, &mut rec).unwrap();
    drop(rec);
    assert!(summary.completed(), "{:?}", summary.error());
    let e = &summary.events;
    assert_eq!(e.len(), 2);
    assert!(e.iter().all(|e| e.applied));
    // 0.1004 s takes effect at the next step's start, 0.101 s.
    assert!(
        (e[0].applied_at - 0.101).abs() < 1e-12,
        "{}",
        e[0].applied_at
    );
    assert_eq!(e[0].payload_position, [0.03, -0.02, 0.01]);
    assert_eq!(e[1].payload_mass, 0.0);
    let table = format_table(&summary);
    assert!(
        table.contains("event at t = 0.101 s: payload 1.000 kg at [0.030, -0.020, 0.010] m"),
        "{table}"
    );

    let bytes = std::fs::read(&path).unwrap();
    let r = read_run(&bytes);
    assert!(r.finalised && r.non_monotonic == 0);
    let ch = r.channel("/events").expect("an /events channel");
    assert_eq!(ch.messages, 2);
    // Stamped at the steps they took effect, not at the decimated samples (every 7 ms).
    assert_eq!(ch.first_ns, Some(RUN_EPOCH_NS + 101_000_000));
    assert_eq!(ch.last_ns, Some(RUN_EPOCH_NS + 300_000_000));
    let json = &r.metadata("summary").unwrap()["json"];
    let back: Summary = serde_json::from_str(json).unwrap();
    assert_eq!(back.events, summary.events);
    // A run without events says nothing of them.
    let plain = serde_json::to_string(
        &run_scenario(
            &Scenario::from_toml_str("duration = 0.1\n", "p.toml").unwrap(),
            &robot,
            &mut upsps_twin::run::recorder::NullRecorder,
        )
        .unwrap(),
    )
    .unwrap();
    assert!(!plain.contains("events"), "{plain}");
}

#[test]
fn a_study_varies_event_keys_like_any_other() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    let text = "name = \"events\"\nseed = 1\ncontrollers = [\"ctc\"]\nplants = [\"analytic\"]\n\
                [scenario]\nduration = 0.5\n\
                [[scenario.event]]\ntime = 0.2\npayload_mass = 1.0\n\
                [[factors]]\nkey = \"event[0].payload_mass\"\ngrid = [0.0, 2.5]\n\
                [[factors]]\nkey = \"event[0].payload_position[1]\"\ngrid = [-0.04, 0.04]\n";
    std::fs::write(&study, text).unwrap();
    let st = Study::load(&study, None).unwrap();
    assert_eq!(st.run_count(), 4);
    let mut seen = Vec::new();
    for i in 0..4 {
        let s = st.run(i).setup.unwrap().scenario;
        let e = s.events[0];
        seen.push((e.payload_mass, e.payload_position[1]));
        assert_eq!(e.time, 0.2);
    }
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(seen, [(0.0, -0.04), (0.0, 0.04), (2.5, -0.04), (2.5, 0.04)]);
    // A value outside the key's range, and an event the scenario does not have, are refused.
    for (bad, want) in [
        (
            text.replace("[0.0, 2.5]", "[0.0, -1.0]"),
            "`event[0].payload_mass` is -1",
        ),
        (
            text.replace("event[0].payload_mass", "event[1].payload_mass"),
            "index 1 out of range [0, 1)",
        ),
    ] {
        std::fs::write(&study, bad).unwrap();
        let e = Study::load(&study, None).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
}

#[test]
fn events_round_trip_through_toml_and_are_checked_in_order() {
    let text = "duration = 2.0\n[[event]]\ntime = 0.5\npayload_mass = 1.0\npayload_position = [0.03, -0.02, 0.01]\n[[event]]\ntime = 1.5\npayload_mass = 0.0\n";
    let s = Scenario::from_toml_str(text, "e.toml").unwrap();
    assert_eq!(s.events.len(), 2);
    assert_eq!(s.events[1].payload_position, [0.0; 3]);
    assert_eq!(Scenario::from_toml_str(&s.to_toml(), "again").unwrap(), s);
    let e = Scenario::from_toml_str(&text.replace("1.5", "0.4"), "e.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`event[1].time` is 0.4; allowed range (0.5, 1.999]"),
        "{e}"
    );
}
