//! The oracle contender of `compare`: CTC on the plant's true model, switching with the plant's
//! events. Run with `-- --nocapture` to see the measured figures.

use upsps_twin::experiments::compare::{ctc_vs_ga, oracle, run_contenders, ControllerSource};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_oracle, run_scenario_controlled};
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{PlantKind, Scenario};

/// A heavier platform than the controller's model, default friction, no disturbance, and a
/// pick at 1 s and a place at 2 s; no initial error (its decay, e0 exp(-Kp / Kd t), would
/// dominate the oracle's error).
const SCENARIO: &str = "duration = 3.0\n[initial]\nerror = [0.0, 0.0, 0.0, 0.0]\n\
    [disturbance]\nenabled = false\n\
    [mismatch]\nplatform_mass_scale = 1.3\n\
    [[event]]\ntime = 1.0\npayload_mass = 1.5\npayload_position = [0.03, -0.02, 0.01]\n\
    [[event]]\ntime = 2.0\npayload_mass = 0.0\n";

fn worst_after_1s(s: &Summary) -> f64 {
    (0..4)
        .map(|i| s.axes.get(i).max_abs_error_after_1s.unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn the_oracle_tracks_far_closer_than_ctc_on_the_nominal_model() {
    let s = Scenario::from_toml_str(SCENARIO, "oracle.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut contenders = ctc_vs_ga(&s);
    contenders.truncate(1); // CTC only
    contenders.push(oracle(&s));
    assert_eq!(contenders[1].controller, ControllerSource::Oracle);
    let robot = RobotParams::default();
    let report = run_contenders(&contenders, &robot, &[PlantKind::Analytic], dir.path()).unwrap();
    assert!(report.notes.is_empty(), "{:?}", report.notes);
    let [ctc, orc] = [&report.runs[0], &report.runs[1]];
    assert_eq!((ctc.label.as_str(), orc.label.as_str()), ("ctc", "oracle"));
    assert_eq!(orc.summary.controller, "oracle");
    let (e_ctc, e_orc) = (worst_after_1s(&ctc.summary), worst_after_1s(&orc.summary));
    eprintln!("max |e| after 1 s, analytic plant: ctc {e_ctc:.3e}, oracle {e_orc:.3e}");
    assert!(e_orc < e_ctc / 100.0, "oracle {e_orc:e} vs ctc {e_ctc:e}");
    assert!(dir.path().join("analytic-oracle.mcap").exists());
    assert!(report.rows.iter().any(|r| r.controller == "oracle"));
}

#[test]
fn the_oracle_switches_its_model_with_the_plant_events() {
    // Frictionless: with friction the rapier plant alone leaves the oracle 2.4e-5 off (measured
    // with no event and no mismatch), which would blur what the switch does.
    let text = format!("{SCENARIO}[friction]\nenabled = false\n");
    let s = Scenario::from_toml_str(&text, "oracle.toml").unwrap();
    let robot = RobotParams::default();
    // The same oracle told of no event: its model is wrong from the pick to the place.
    let mut blind = s.clone();
    blind.events.clear();
    let run = |told: &Scenario, kind: PlantKind| {
        let mut s = s.clone();
        s.plant.kind = kind;
        let mut told = told.clone();
        told.plant.kind = kind;
        let summary = run_scenario_controlled(
            &s,
            &robot,
            &robot,
            build_oracle(&told, &robot),
            &mut NullRecorder,
        )
        .unwrap();
        assert!(summary.completed(), "{:?}", summary.error());
        worst_after_1s(&summary)
    };
    for kind in [PlantKind::Analytic, PlantKind::Rapier] {
        let (switching, not) = (run(&s, kind), run(&blind, kind));
        eprintln!(
            "{}: max |e| after 1 s, oracle {switching:.3e}, told of no event {not:.3e}",
            kind.as_str()
        );
        assert!(switching < not / 100.0, "{switching:e} vs {not:e}");
    }
}
