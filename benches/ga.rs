//! GA-CTC speed: one tuning event (all four axes) at the default settings, with its share of the
//! tuning period, and a 10-s GA-CTC run on the analytic plant.
//! Run: `cargo bench --bench ga`.

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;

use upsps_twin::control::ga::{GaSettings, GaTuner, Prediction};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{ControllerKind, Scenario};

/// CPU time of this thread (ns) from /proc/thread-self/schedstat (Linux), so that the figures
/// mean something on a loaded machine, where wall time also counts waiting for a core.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().next().unwrap_or("?").to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Wall and CPU seconds of `f`.
fn timed(f: impl FnOnce()) -> (f64, Option<f64>) {
    let (t0, c0) = (Instant::now(), thread_cpu_ns());
    f();
    let cpu = match (c0, thread_cpu_ns()) {
        (Some(a), Some(b)) => Some((b - a) as f64 * 1e-9),
        _ => None,
    };
    (t0.elapsed().as_secs_f64(), cpu)
}

fn cpu_text(cpu: Option<f64>, scale: f64, unit: &str) -> String {
    cpu.map(|c| format!("{:.3} {unit}", c * scale))
        .unwrap_or_else(|| "n/a".into())
}

/// A steady-state situation like the default run's: small error, N of a few m/s^2 or rad/s^2.
fn predictions(dt: f64) -> [Prediction; 4] {
    let n = [0.3, 4.0, 4.5, 0.6];
    std::array::from_fn(|j| Prediction {
        e: 3e-5 * (j as f64 + 1.0),
        ed: 1e-4,
        n: n[j],
        dt,
        kp_now: 50_000.0,
        kd_now: 300.0,
    })
}

fn tuning_event(c: &mut Criterion) {
    let scenario = Scenario::default();
    let settings = GaSettings::default();
    let period = settings.tuning_period_steps as f64 * scenario.control_period;
    let p = predictions(scenario.control_period);
    let mut tuner = GaTuner::new(settings, scenario.seed);
    let (mut kp, mut kd) = (Vector4::zeros(), Vector4::zeros());
    c.bench_function("ga/tuning_event_4_axes", |b| {
        b.iter(|| tuner.tune(black_box(&p), &mut kp, &mut kd))
    });
    // The event's share of the tuning period, from a plain timing loop.
    let reps = 2000;
    let (wall, cpu) = timed(|| {
        for _ in 0..reps {
            tuner.tune(black_box(&p), &mut kp, &mut kd);
        }
    });
    let event = wall / reps as f64;
    let cpu = cpu.map(|c| c / reps as f64);
    println!(
        "tuning event (4 axes, population 50, {} generations): {:.1} us wall = {:.2} % of the {:.0} ms tuning period; CPU {} = {:.2} %; load average {} (target <= 500 us)",
        GaSettings::default().max_generations,
        event * 1e6,
        100.0 * event / period,
        period * 1e3,
        cpu_text(cpu, 1e6, "us"),
        100.0 * cpu.unwrap_or(f64::NAN) / period,
        load()
    );
}

fn run_10s(c: &mut Criterion) {
    let mut scenario = Scenario::default();
    scenario.controller.kind = ControllerKind::GaCtc;
    let robot = RobotParams::default();
    let mut group = c.benchmark_group("ga");
    group.sample_size(10);
    group.bench_function("run_10s_analytic_ga_ctc", |b| {
        b.iter(|| run_scenario(black_box(&scenario), &robot, &mut NullRecorder).unwrap())
    });
    group.finish();
    let (wall, cpu) = timed(|| {
        run_scenario(&scenario, &robot, &mut NullRecorder).unwrap();
    });
    println!(
        "10-s GA-CTC run on the analytic plant: {wall:.3} s wall, CPU {}; load average {} (target <= 1 s)",
        cpu_text(cpu, 1.0, "s"),
        load()
    );
}

criterion_group!(benches, tuning_event, run_10s);
criterion_main!(benches);
