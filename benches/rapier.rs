//! Speed of the rapier plant: one control period (1 ms) of the plant alone, and a
//! 10-s closed-loop CTC run of the paper scenario on it (target: >= 30x real time, <= 333 ms).
//! Each is measured with the default solver settings and with the cheaper/dearer variants the
//! trade-off table of docs/performance.md compares.
//!
//! `cargo bench --bench rapier` (add `-- period` or `-- closed_loop` to pick one group).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use upsps_twin::plant::rapier::{Articulation, RapierSettings};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_controller, build_plant, run_scenario};
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{PlantKind, Scenario};

/// (label, substeps, solver_iterations, pgs_iterations, articulation)
const VARIANTS: [(&str, usize, usize, usize, Articulation); 4] = [
    ("default_1x6x2", 1, 6, 2, Articulation::Impulse),
    ("1x4x4", 1, 4, 4, Articulation::Impulse),
    ("1x8x1", 1, 8, 1, Articulation::Impulse),
    ("multibody_1x6x2", 1, 6, 2, Articulation::Multibody),
];

fn scenario(v: &(&str, usize, usize, usize, Articulation)) -> Scenario {
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.rapier = RapierSettings {
        substeps: v.1,
        solver_iterations: v.2,
        pgs_iterations: v.3,
        articulation: v.4,
        ..Default::default()
    };
    s
}

/// One plant step (1 ms) under CTC, timing the step only; the loop restarts from t = 0
/// every 2000 periods so that the robot stays on the trajectory's first seconds.
fn period(c: &mut Criterion) {
    let params = RobotParams::default();
    let mut g = c.benchmark_group("rapier_period");
    for v in &VARIANTS {
        let s = scenario(v);
        let tr = s.septic();
        g.bench_function(v.0, |b| {
            let mut plant = build_plant(&s, &params).unwrap();
            let mut ctc = build_controller(&s, &params).unwrap();
            let mut k = 0usize;
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    if k == 2000 {
                        plant = build_plant(&s, &params).unwrap();
                        ctc = build_controller(&s, &params).unwrap();
                        k = 0;
                    }
                    let t = k as f64 * s.control_period;
                    let out = ctc.compute(t, &tr.eval(t), &plant.state()).unwrap();
                    let start = Instant::now();
                    plant.step(black_box(&out.tau)).unwrap();
                    total += start.elapsed();
                    k += 1;
                }
                total
            });
        });
    }
    g.finish();
}

/// The whole 10-s closed loop (10 000 periods of measure, CTC, step, record to nothing).
fn closed_loop(c: &mut Criterion) {
    let params = RobotParams::default();
    let mut g = c.benchmark_group("rapier_closed_loop_10s");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    for v in &VARIANTS[..2] {
        let s = scenario(v);
        g.bench_function(v.0, |b| {
            b.iter(|| {
                let r = run_scenario(&s, &params, &mut NullRecorder).unwrap();
                assert!(r.completed(), "{:?}", r.error());
                black_box(r.max_loop_closure_error)
            })
        });
    }
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Analytic;
    g.bench_function("analytic_reference", |b| {
        b.iter(|| black_box(run_scenario(&s, &params, &mut NullRecorder).unwrap().steps))
    });
    g.finish();
}

criterion_group!(benches, period, closed_loop);
criterion_main!(benches);
