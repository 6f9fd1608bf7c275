//! Solver-settings sweep for the rapier plant: runs each scenario file given on the command
//! line on the rapier plant, without recording, and prints one line per file: wall time per
//! control period, whether the run completed (and why not), max |e| after 1 s per axis, peak
//! |tau| and the largest loop-closure error. The table "Rapier solver settings" of
//! docs/performance.md was measured with it (and with callgrind on a 1-s run for the
//! instruction counts):
//!
//! ```text
//! cargo build --release --example rapier_sweep
//! printf '[rapier]\nsolver_iterations = 4\npgs_iterations = 4\n' > /tmp/s.toml
//! target/release/examples/rapier_sweep /tmp/s.toml
//! ```

use std::path::Path;
use std::time::Instant;

use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{PlantKind, Scenario};

fn main() {
    let params = RobotParams::default();
    let mut failed = false;
    for path in std::env::args().skip(1) {
        let mut s = match Scenario::load(Path::new(&path)) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{e}");
                failed = true;
                continue;
            }
        };
        s.plant.kind = PlantKind::Rapier;
        let t = Instant::now();
        let r = match run_scenario(&s, &params, &mut NullRecorder) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{path}: {e}");
                failed = true;
                continue;
            }
        };
        let us = t.elapsed().as_secs_f64() / r.steps.max(1) as f64 * 1e6;
        let a = &r.axes;
        let e: Vec<String> = (0..4)
            .map(|i| {
                format!(
                    "{:.2e}",
                    a.get(i).max_abs_error_after_1s.unwrap_or(f64::NAN)
                )
            })
            .collect();
        println!(
            "{path:30} {us:7.1} us/period  completed {:5}  max|e|>1s [{}]  peak|tau| {:.0} N  closure {:.1e} m{}",
            r.completed(),
            e.join(" "),
            r.max_abs_tau,
            r.max_loop_closure_error,
            r.error().map(|e| format!("  ({e})")).unwrap_or_default(),
        );
    }
    if failed {
        std::process::exit(1);
    }
}
