//! The online twin proven on the rapier plant (docs/online.md, Following a payload): the paper's
//! move shifted in yaw away from the yaw singularity, the disturbance off, no initial error,
//! sensor noise on (1e-5 m, 0.2 N), a 1 kg payload picked off-centre at 4 s
//! (`models/scenarios/online_pick.toml`), the controller not told. Bounds: the online mass
//! within 2 % and the centre of mass within 2 mm of the truth within 1 s of the pick and from
//! then on; CTC on the online model within 2x of the oracle (CTC on the plant's true parameters,
//! its friction compensated) on every axis from 1 s after the pick, and 5x below CTC on the
//! nominal model on z; without an event, within 10 % of CTC on the fixed true robot; a place
//! followed the same way. `--nocapture` prints the figures.

use std::path::Path;

use upsps_twin::control::Controller;
use upsps_twin::record::series::{SeriesRecorder, SeriesSample};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_controller, build_oracle, run_scenario_controlled};
use upsps_twin::run::estimator::settling::settling_time;
use upsps_twin::run::estimator::settings::ModelSource;
use upsps_twin::run::scenario::Scenario;

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/scenarios");

fn proof() -> Scenario {
    Scenario::load(&Path::new(SCENARIOS).join("online_pick.toml")).unwrap()
}

/// The run of `s` with the controller `kind` makes of it: its series.
fn run(s: &Scenario, kind: &str) -> Vec<SeriesSample> {
    let robot = RobotParams::default();
    let controller: Box<dyn Controller> = match kind {
        "oracle" => build_oracle(s, &robot),
        "nominal" => {
            let mut n = s.clone();
            n.controller.model = ModelSource::Robot;
            build_controller(&n, &robot).unwrap()
        }
        _ => build_controller(s, &robot).unwrap(),
    };
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let summary = run_scenario_controlled(s, &robot, &robot, controller, &mut rec).unwrap();
    assert!(summary.completed(), "{kind}: {:?}", summary.error());
    rec.samples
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

/// Seconds after `t0` until the online mass stays within 2 % and the centre of mass within
/// 2 mm of the truth, to the end of `series` (or to `until`).
fn settles(series: &[SeriesSample], t0: f64, until: f64, truth: (f64, [f64; 3])) -> [Option<f64>; 2] {
    let span = || {
        series
            .iter()
            .filter(move |s| s.t >= t0 && s.t < until)
            .map(|s| (s.t, s.estimate.unwrap()))
    };
    let mass = settling_time(span().map(|(t, e)| (t, e.mass)), t0, truth.0, 0.02);
    let com_err = |e: &upsps_twin::run::estimator::sample::EstimateSample| {
        (0..3)
            .map(|i| (e.com[i] - truth.1[i]).abs())
            .fold(0.0, f64::max)
    };
    let com = settling_time(span().map(|(t, e)| (t, 1.0 + com_err(&e))), t0, 1.0, 2e-3);
    [mass, com]
}

#[test]
fn the_online_estimate_follows_a_pick_within_a_second() {
    let s = proof();
    let pick = s.events[0];
    let series = run(&s, "online");
    let truth = truth(&s, pick.payload_mass, pick.payload_position);
    let [mass, com] = settles(&series, pick.time, f64::INFINITY, truth);
    println!("after the pick: mass within 2 % after {mass:?} s, COM within 2 mm after {com:?} s");
    assert!(mass.is_some_and(|t| t <= 1.0), "{mass:?}");
    assert!(com.is_some_and(|t| t <= 1.0), "{com:?}");
}

#[test]
fn ctc_on_the_online_model_tracks_within_2x_of_the_oracle_and_5x_below_the_nominal_model() {
    let s = proof();
    let from = s.events[0].time + 1.0;
    let [online, oracle, nominal] =
        ["online", "oracle", "nominal"].map(|k| max_error_from(&run(&s, k), from));
    println!("max |e| from {from} s: online {online:?}, oracle {oracle:?}, nominal {nominal:?}");
    for i in 0..4 {
        assert!(
            online[i] <= 2.0 * oracle[i],
            "axis {i}: online {} vs oracle {}",
            online[i],
            oracle[i]
        );
    }
    assert!(nominal[0] >= 5.0 * online[0], "z: nominal {} vs online {}", nominal[0], online[0]);
}

#[test]
fn without_an_event_the_online_model_costs_nothing() {
    let mut s = proof();
    s.events.clear();
    let online = max_error_from(&run(&s, "online"), 1.0);
    let fixed = max_error_from(&run(&s, "oracle"), 1.0);
    println!("max |e| after 1 s without an event: online {online:?}, fixed true robot {fixed:?}");
    for i in 0..4 {
        assert!(online[i] <= 1.1 * fixed[i], "axis {i}: online {} vs fixed {}", online[i], fixed[i]);
    }
}

#[test]
fn a_place_is_followed_the_same_way() {
    let mut s = proof();
    let mut place = s.events[0];
    s.events[0].time = 2.0;
    place.time = 6.0;
    place.payload_mass = 0.0;
    s.events.push(place);
    let series = run(&s, "online");
    let truth = truth(&s, 0.0, [0.0; 3]);
    let [mass, com] = settles(&series, place.time, f64::INFINITY, truth);
    println!("after the place: mass within 2 % after {mass:?} s, COM within 2 mm after {com:?} s");
    assert!(mass.is_some_and(|t| t <= 1.0), "{mass:?}");
    assert!(com.is_some_and(|t| t <= 1.0), "{com:?}");
    let from = place.time + 1.0;
    let (online, oracle) = (max_error_from(&series, from), max_error_from(&run(&s, "oracle"), from));
    println!("max |e| from {from} s: online {online:?}, oracle {oracle:?}");
    for i in 0..4 {
        assert!(online[i] <= 2.0 * oracle[i], "axis {i}: {} vs {}", online[i], oracle[i]);
    }
}
