//! Cost of recording: the default 10-s scenario (10,001 periods) run with no recorder and with
//! the MCAP recorder (a file in a temporary directory). `cargo bench --bench record`.

use criterion::{criterion_group, criterion_main, Criterion};

use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let scenario = Scenario::default();
    let robot = RobotParams::default();
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("run.mcap");
    let mut g = c.benchmark_group("default_10s_run");
    g.sample_size(10);
    g.bench_function("null_recorder", |b| {
        b.iter(|| {
            let r = run_scenario(&scenario, &robot, &mut NullRecorder).expect("runs");
            assert!(r.completed());
        })
    });
    g.bench_function("mcap_recorder", |b| {
        b.iter(|| {
            let mut rec =
                McapRecorder::create(&path, RunInfo::new(&scenario, &robot)).expect("creates");
            let r = run_scenario(&scenario, &robot, &mut rec).expect("runs");
            assert!(r.completed());
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
