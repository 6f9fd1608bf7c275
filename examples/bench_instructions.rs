//! The twin's side of the instruction counts in docs/performance.md: fixed workloads matching
//! `upsps-twin bench`'s timings, each in its own `workload_*` function so that
//! `valgrind --tool=callgrind --toggle-collect='*workload_*'` counts only the timed calls
//! (setup, plant builds and start-up excluded). Run by scripts/instructions.sh.
//!
//!     bench_instructions eval|analytic|rapier|rapier-multibody|ctc N

use std::hint::black_box;

use nalgebra::Vector4;
use upsps_twin::control::Controller;
use upsps_twin::plant::rapier::RapierSettings;
use upsps_twin::plant::Plant;
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use upsps_twin::run::build::{build_controller, build_plant};
use upsps_twin::run::scenario::{PlantKind, Scenario};
use upsps_twin::trajectory::Reference;

/// Periods a plant runs from its start pose before the next fresh plant takes over.
const PERIODS_PER_PLANT: usize = 1000;

#[inline(never)]
fn workload_eval(model: &RobotModel, data: &mut ModelData, s: &State, n: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..n {
        evaluate(model, data, black_box(&s.x), black_box(&s.xd));
        acc += data.mass[(0, 0)];
    }
    acc
}

#[inline(never)]
fn workload_plant(plants: &mut [Box<dyn Plant>], tau: &Vector4<f64>, n: usize) {
    for k in 0..n {
        plants[k / PERIODS_PER_PLANT]
            .step(black_box(tau))
            .expect("the plant holds still");
    }
}

#[inline(never)]
fn workload_ctc(c: &mut dyn Controller, refs: &[(f64, Reference)], n: usize) -> f64 {
    let mut acc = 0.0;
    for k in 0..n {
        let (t, r) = &refs[k % refs.len()];
        let m = State { x: r.x, xd: r.xd };
        acc += c
            .compute(*t, r, black_box(&m))
            .expect("on the trajectory")
            .tau[0];
    }
    acc
}

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "eval".into());
    let n: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let params = RobotParams::default();
    // The bench's plant state: the trajectory's start pose at rest, held by the static forces,
    // no friction, no disturbance (the MJCF has neither).
    let mut s = Scenario::default();
    s.initial.error = [0.0; 4];
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    let model = RobotModel::new(&params, Variant::Exact);
    let mut data = ModelData::new();
    let x0 = State {
        x: s.septic().eval(0.0).x,
        xd: Vector4::zeros(),
    };
    evaluate(&model, &mut data, &x0.x, &x0.xd);
    let tau = inverse_dynamics(&data, &Vector4::zeros(), &Vector4::zeros()).unwrap();
    match what.as_str() {
        "eval" => println!("{}", workload_eval(&model, &mut data, &x0, n)),
        "analytic" | "rapier" | "rapier-multibody" => {
            if what != "analytic" {
                s.plant.kind = PlantKind::Rapier;
            }
            if what == "rapier-multibody" {
                s.rapier = RapierSettings::multibody();
            }
            let mut plants: Vec<Box<dyn Plant>> = (0..n.div_ceil(PERIODS_PER_PLANT))
                .map(|_| build_plant(&s, &params).expect("plant builds"))
                .collect();
            workload_plant(&mut plants, &tau, n);
            println!("{:?}", plants[0].state().x);
        }
        "ctc" => {
            let mut c = build_controller(&Scenario::default(), &params).unwrap();
            let tr = s.septic();
            let refs: Vec<(f64, Reference)> = (0..n.min(10_000))
                .map(|k| (k as f64 * 1e-3, tr.eval(k as f64 * 1e-3)))
                .collect();
            println!("{}", workload_ctc(c.as_mut(), &refs, n));
        }
        other => {
            eprintln!("unknown workload {other}: eval|analytic|rapier|rapier-multibody|ctc");
            std::process::exit(2);
        }
    }
}
