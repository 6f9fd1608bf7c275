//! Speed of the analytic twin: one evaluation of M, C, G and J, one CTC step, one
//! analytic-plant period, one online-estimator update, and a whole 10-s closed-loop run. `cargo bench --bench model`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;

use upsps_twin::control::ctc::Ctc;
use upsps_twin::control::Controller;
use upsps_twin::robot::dynamics::evaluate;
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use upsps_twin::run::build::{build_plant, run_scenario};
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::Scenario;

fn model_eval(c: &mut Criterion) {
    let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let mut data = ModelData::new();
    let x = Vector4::new(0.317, 0.08, 0.09, -0.09);
    let xd = Vector4::new(0.002, 0.03, 0.03, 0.03);
    c.bench_function("model M,C,G,J (exact)", |b| {
        b.iter(|| {
            evaluate(&model, &mut data, black_box(&x), black_box(&xd));
            black_box(data.mass[(0, 0)] + data.coriolis[0] + data.gravity[0] + data.jac[(1, 1)])
        })
    });
    let paper = RobotModel::new(&RobotParams::default(), Variant::Paper);
    c.bench_function("model M,C,G,J (paper)", |b| {
        b.iter(|| {
            evaluate(&paper, &mut data, black_box(&x), black_box(&xd));
            black_box(data.mass[(0, 0)])
        })
    });
}

fn estimator_update(c: &mut Criterion) {
    use upsps_twin::experiments::bench::{estimator_replay, warmed_estimator, WARMUP_PERIODS};
    let robot = RobotParams::default();
    let (s, m) = estimator_replay(&robot, 10.0).unwrap();
    let mut e = warmed_estimator(&s, &robot, &m).unwrap();
    // Round the run past the filters' start-up; a new lap's warm-up (200 updates per ~10^4)
    // is timed with it.
    let mut i = WARMUP_PERIODS;
    c.bench_function("online estimator update", |b| {
        b.iter(|| {
            if i == m.len() {
                e = warmed_estimator(&s, &robot, &m).unwrap();
                i = WARMUP_PERIODS;
            }
            let (t, q, tau, xd) = &m[i];
            i += 1;
            black_box(e.update(*t, black_box(q), tau, xd).is_some())
        })
    });
}

fn control_and_plant(c: &mut Criterion) {
    let scenario = Scenario::default();
    let params = RobotParams::default();
    let mut ctc = Ctc::new(
        RobotModel::new(&params, Variant::Exact),
        scenario.gains(),
        None,
    );
    let reference = scenario.septic().eval(3.0);
    let measured = State {
        x: reference.x,
        xd: reference.xd,
    };
    c.bench_function("ctc step", |b| {
        b.iter(|| {
            black_box(
                ctc.compute(3.0, black_box(&reference), black_box(&measured))
                    .unwrap(),
            )
        })
    });

    let mut plant = build_plant(&scenario, &params).unwrap();
    let tau = ctc
        .compute(0.0, &scenario.septic().eval(0.0), &scenario.initial_state())
        .unwrap()
        .tau;
    c.bench_function("analytic plant period (RK4, 1 substep)", |b| {
        b.iter_batched(
            || build_plant(&scenario, &params).unwrap(),
            |mut p| {
                p.step(black_box(&tau)).unwrap();
                p
            },
            criterion::BatchSize::SmallInput,
        )
    });
    let _ = plant.step(&tau);
}

fn whole_run(c: &mut Criterion) {
    let scenario = Scenario::default();
    let params = RobotParams::default();
    let mut g = c.benchmark_group("10-s closed loop");
    g.sample_size(20);
    g.bench_function("ctc on analytic plant", |b| {
        b.iter(|| {
            let r = run_scenario(&scenario, &params, &mut NullRecorder).unwrap();
            assert!(r.completed());
            black_box(r.max_abs_tau)
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    model_eval,
    estimator_update,
    control_and_plant,
    whole_run
);
criterion_main!(benches);
