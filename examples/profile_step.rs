//! A fixed workload for instruction-count profiling (valgrind --tool=callgrind), where wall-clock
//! benchmarks are too noisy: `cargo build --release --example profile_step` then
//! `valgrind --tool=callgrind target/release/examples/profile_step eval|run`.

use nalgebra::Vector4;
use upsps_twin::robot::dynamics::evaluate;
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::Scenario;

fn main() {
    let what = std::env::args().nth(1).unwrap_or_else(|| "eval".into());
    let params = RobotParams::default();
    match what.as_str() {
        "eval" => {
            let model = RobotModel::new(&params, Variant::Exact);
            let mut data = ModelData::new();
            let mut acc = 0.0;
            for k in 0..100_000 {
                let x = Vector4::new(0.317, 0.08, 0.09, -0.09 + 1e-9 * k as f64);
                evaluate(
                    &model,
                    &mut data,
                    &x,
                    &Vector4::new(0.002, 0.03, 0.03, 0.03),
                );
                acc += data.mass[(0, 0)];
            }
            println!("{acc}");
        }
        _ => {
            let r = run_scenario(&Scenario::default(), &params, &mut NullRecorder).unwrap();
            println!("{}", r.max_abs_tau);
        }
    }
}
