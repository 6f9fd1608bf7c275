//! The online twin proven on the rapier plant (docs/online.md, Following a payload): the paper's
//! move shifted in yaw away from the yaw singularity, the disturbance off, no initial error,
//! sensor noise on (1e-5 m, 0.2 N), a 1 kg payload picked off-centre at 4 s
//! (`models/scenarios/online_pick.toml`), the controller not told; it starts from the robot as
//! identified (the robot file and the friction `identify` finds on the plant, checked here).
//! Bounds: the online mass within 2 % and the centre of mass within 2 mm of the truth within 1 s
//! of the pick and from then on; CTC on the online model within 2x of the oracle (CTC on the
//! plant's true parameters, its friction compensated) on every axis from 1 s after the pick, and
//! 5x below CTC on the nominal model on z; without an event, within 10 % of CTC on the fixed
//! identified robot it starts from; a place followed the same way. `--nocapture` prints the
//! figures.

use std::path::Path;

use upsps_twin::control::Controller;
use upsps_twin::identify::pipeline::{identify, IdentifyOptions};
use upsps_twin::record::series::{SeriesRecorder, SeriesSample};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_controller, build_oracle, run_scenario_controlled};
use upsps_twin::run::estimator::sample::EstimateSample;
use upsps_twin::run::estimator::settings::ModelSource;
use upsps_twin::run::estimator::settling::settling_time;
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::scenario::Scenario;

#[path = "support/twin_cli.rs"]
mod twin_cli;
use twin_cli::{simulate_measured, twin};

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/scenarios");

fn proof() -> Scenario {
    Scenario::load(&Path::new(SCENARIOS).join("online_pick.toml")).unwrap()
}

/// The run of `s` with the controller `kind` makes of it: its series and summary.
fn run_with_summary(s: &Scenario, kind: &str) -> (Vec<SeriesSample>, Summary) {
    let robot = RobotParams::default();
    let mut s = s.clone();
    if kind != "online" {
        s.controller.model = ModelSource::Robot;
    }
    let controller: Box<dyn Controller> = match kind {
        "oracle" => build_oracle(&s, &robot),
        _ => build_controller(&s, &robot).unwrap(),
    };
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let summary = run_scenario_controlled(&s, &robot, &robot, controller, &mut rec).unwrap();
    assert!(summary.completed(), "{kind}: {:?}", summary.error());
    (rec.samples, summary)
}

fn run(s: &Scenario, kind: &str) -> Vec<SeriesSample> {
    run_with_summary(s, kind).0
}

/// max |e| per axis over t >= from.
fn max_error_from(series: &[SeriesSample], from: f64) -> [f64; 4] {
    let mut m = [0.0f64; 4];
    for s in series.iter().filter(|s| s.t >= from - 1e-9) {
        for i in 0..4 {
            m[i] = m[i].max(s.e[i].abs());
        }
    }
    m
}

/// The plant's platform mass and centre of mass with the payload `mass` at `at`.
fn truth(s: &Scenario, mass: f64, at: [f64; 3]) -> (f64, [f64; 3]) {
    let p = s.mismatch.apply(&RobotParams::default());
    let m = p.platform.mass + mass;
    let com = std::array::from_fn(|i| (p.platform.mass * p.platform.com[i] + mass * at[i]) / m);
    (m, com)
}

/// Seconds after `t0` until the online mass stays within 2 % of the truth, and until the centre
/// of mass stays within 2 mm on the axes `axes`, to the end of `series`.
fn settles(
    series: &[SeriesSample],
    t0: f64,
    truth: (f64, [f64; 3]),
    axes: std::ops::Range<usize>,
) -> [Option<f64>; 2] {
    let span = || {
        series
            .iter()
            .filter(move |s| s.t >= t0)
            .map(|s| (s.t, s.estimate.unwrap()))
    };
    let mass = settling_time(span().map(|(t, e)| (t, e.mass)), t0, truth.0, 0.02);
    let com_err = |e: &EstimateSample| {
        axes.clone()
            .map(|i| (e.com[i] - truth.1[i]).abs())
            .fold(0.0, f64::max)
    };
    let com = settling_time(span().map(|(t, e)| (t, 1.0 + com_err(&e))), t0, 1.0, 2e-3);
    [mass, com]
}

/// The proof with a pick at 2 s and a place at 6 s.
fn pick_and_place() -> Scenario {
    let mut s = proof();
    let mut place = s.events[0];
    s.events[0].time = 2.0;
    place.time = 6.0;
    place.payload_mass = 0.0;
    s.events.push(place);
    s
}

#[test]
fn the_online_mass_follows_a_pick_and_a_place_within_a_second() {
    for (s, truth) in [
        (proof(), {
            let p = proof().events[0];
            truth(&proof(), p.payload_mass, p.payload_position)
        }),
        (pick_and_place(), truth(&proof(), 0.0, [0.0; 3])),
    ] {
        let t0 = s.events.last().unwrap().time;
        let (series, summary) = run_with_summary(&s, "online");
        let [mass, xy] = settles(&series, t0, truth, 0..2);
        // The summary measures the same, per event.
        let last = summary.events.last().unwrap();
        assert_eq!(last.mass_settled_after, mass, "{last:?}");
        println!(
            "after the event at {t0} s: mass within 2 % after {mass:?} s, COM (x, y) within 2 mm \
             after {xy:?} s"
        );
        // Measured: 0.064 s after the pick and after the place (docs/online.md, Following
        // a payload).
        assert!(mass.is_some_and(|t| t <= 1.0), "{mass:?}");
        // Each event is one change, found within 30 ms (19 ms after the pick; the filter's
        // delay is 23.5 ms).
        let e = series.last().unwrap().estimate.unwrap();
        assert_eq!(e.changes as usize, s.events.len(), "{e:?}");
        assert!(
            e.last_change_at.is_some_and(|t| t > t0 && t < t0 + 0.03),
            "{e:?}"
        );
    }
}

#[test]
fn the_online_centre_of_mass_follows_a_pick_within_2_mm_in_a_second() {
    let s = proof();
    let p = s.events[0];
    let series = run(&s, "online");
    let [_, com] = settles(
        &series,
        p.time,
        truth(&s, p.payload_mass, p.payload_position),
        0..3,
    );
    // Measured: 0.031 s (0.91 s from no friction known: docs/online.md, Following a payload).
    println!("after the pick: COM within 2 mm after {com:?} s");
    assert!(com.is_some_and(|t| t <= 1.0), "{com:?}");
}

/// max |e| from 1 s after the last event: online, oracle, nominal.
fn contenders(s: &Scenario) -> [[f64; 4]; 3] {
    let from = s.events.last().unwrap().time + 1.0;
    let m = ["online", "oracle", "nominal"].map(|k| max_error_from(&run(s, k), from));
    println!(
        "{} events, max |e| from {from} s: online {:?}, oracle {:?}, nominal {:?}",
        s.events.len(),
        m[0],
        m[1],
        m[2]
    );
    m
}

/// Every axis of `online` within `k` times `reference` (named `what`).
fn within(k: f64, online: &[f64; 4], reference: &[f64; 4], what: &str) {
    for i in 0..4 {
        assert!(
            online[i] <= k * reference[i],
            "axis {i}: online {} vs {what} {}",
            online[i],
            reference[i]
        );
    }
}

fn within_2x_of_the_oracle(online: &[f64; 4], oracle: &[f64; 4]) {
    within(2.0, online, oracle, "oracle");
}

#[test]
fn after_a_pick_ctc_on_the_online_model_tracks_within_2x_of_the_oracle_and_5x_below_nominal() {
    // Measured: z 1.18x the oracle, the rotations 0.41-0.49x; z 64x below nominal.
    let [online, oracle, nominal] = contenders(&proof());
    within_2x_of_the_oracle(&online, &oracle);
    assert!(
        nominal[0] >= 5.0 * online[0],
        "z: nominal {} vs online {}",
        nominal[0],
        online[0]
    );
}

#[test]
fn after_a_place_ctc_on_the_online_model_tracks_within_2x_of_the_oracle() {
    // Measured: 1.09, 0.78, 1.33, 1.05 (z, phi_x, phi_y, phi_z).
    let [online, oracle, _] = contenders(&pick_and_place());
    within_2x_of_the_oracle(&online, &oracle);
}

#[test]
fn the_proof_starts_from_the_robot_identify_finds_on_its_plant() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = Path::new(SCENARIOS).join("online_identify.toml");
    let excitation = Scenario::load(&scenario).unwrap();
    let s = proof();
    // The identification's plant is the proof's.
    assert_eq!(excitation.plant.kind, s.plant.kind);
    assert_eq!(excitation.friction, s.friction);
    assert_eq!(excitation.mismatch, s.mismatch);
    let measured = simulate_measured(&scenario, &dir.path().join("excite.mcap"));
    let robot = RobotParams::default();
    let id = identify(&measured, &robot, &IdentifyOptions::default()).unwrap();
    let used = s.controller.friction_compensation.unwrap();
    let found = &id.friction;
    println!(
        "identified on the proof's plant: platform {:.4} kg, Coulomb {:?} N, viscous {:?} N s/m",
        id.params.platform.mass, found.coulomb, found.viscous
    );
    // The scenario holds the identified friction to four digits, and the robot file is the
    // identified platform within the identification's own accuracy.
    for i in 0..4 {
        assert!(
            (used.coulomb[i] / found.coulomb[i] - 1.0).abs() < 1e-3,
            "{used:?}"
        );
        assert!(
            (used.viscous[i] / found.viscous[i] - 1.0).abs() < 1e-3,
            "{used:?}"
        );
    }
    assert_eq!(used.coulomb_velocity, id.coulomb_velocity);
    assert!((id.params.platform.mass / robot.platform.mass - 1.0).abs() < 1e-3);
}

#[test]
fn without_an_event_the_online_model_costs_nothing() {
    // The proof without its event; the fixed contender is the identified robot the online
    // model starts from.
    let mut s = proof();
    s.events.clear();
    let online = max_error_from(&run(&s, "online"), 1.0);
    let fixed = max_error_from(&run(&s, "fixed"), 1.0);
    println!(
        "max |e| after 1 s without an event: online {online:?}, fixed identified robot {fixed:?}"
    );
    // Measured: 1.02, 0.99, 0.99, 1.02 (z, phi_x, phi_y, phi_z); the data agree with the robot
    // file, so the guard keeps it, and the gains' stability margin costs the few per cent.
    within(1.1, &online, &fixed, "fixed");
}

#[test]
fn on_the_analytic_plant_the_proof_holds_too() {
    // The analytic plant has no friction at the Nyquist rate to lend the paper's marginal gains
    // a margin: the online run diverged there until the gains kept one (docs/online.md, The
    // stability margin).
    let mut s = proof();
    s.plant.kind = upsps_twin::run::scenario::PlantKind::Analytic;
    let from = s.events[0].time + 1.0;
    let [online, nominal] = ["online", "nominal"].map(|k| max_error_from(&run(&s, k), from));
    println!("analytic, max |e| from {from} s: online {online:?}, nominal {nominal:?}");
    for i in 0..4 {
        assert!(
            online[i] < nominal[i],
            "axis {i}: {online:?} vs {nominal:?}"
        );
    }
}

/// `study report --bound`'s row for the one plant and controller: (met, runs, interval).
fn bound_row(report: &str) -> (usize, usize, [f64; 2]) {
    let row = report
        .lines()
        .find(|l| l.starts_with("| rapier | ctc |"))
        .unwrap_or_else(|| panic!("no probability row in\n{report}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let (met, runs) = cells[3].split_once(" / ").unwrap();
    let interval: Vec<f64> = cells[5]
        .trim_matches(['[', ']'])
        .split(", ")
        .map(|v| v.parse().unwrap())
        .collect();
    (
        met.parse().unwrap(),
        runs.parse().unwrap(),
        [interval[0], interval[1]],
    )
}

#[test]
fn a_study_gives_the_probability_of_a_tracking_bound_with_and_without_adaptation() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(SCENARIOS).join("../studies/online_pick.toml"))
        .unwrap()
        .replace("\"../scenarios/", &format!("\"{SCENARIOS}/"));
    let mut rows = Vec::new();
    for model in ["online", "robot"] {
        let config = dir.path().join(format!("{model}.toml"));
        let body = text.replace("model = \"online\"", &format!("model = \"{model}\""));
        std::fs::write(&config, body).unwrap();
        let out = dir.path().join(model);
        let (c, o) = (config.display().to_string(), out.display().to_string());
        twin(&[
            "study",
            "--config",
            &c,
            "--out",
            &o,
            "--no-mcap",
            "--jobs",
            "1",
        ]);
        twin(&["study", "report", &o, "--bound", "1.5e-4"]);
        let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
        rows.push(bound_row(&report));
    }
    println!(
        "P(max |e| after 1 s < 1.5e-4): online {:?}, nominal {:?}",
        rows[0], rows[1]
    );
    // Measured: 12 of 12 on the online model, [0.758, 1] (worst run 1.2e-4); none on the
    // nominal one (best run 1.9e-4).
    let [(met_online, runs, ci_online), (met_nominal, _, ci_nominal)] = [rows[0], rows[1]];
    assert_eq!(runs, 12);
    assert!(met_online >= 10 && met_nominal == 0, "{rows:?}");
    assert!(
        ci_online[0] > ci_nominal[1],
        "the intervals separate: {rows:?}"
    );
}
