//! No heap allocation inside the CTC step or the analytic-plant step (a rule of
//! CONTRIBUTING.md), counted with a global allocator wrapper over many periods of the paper's
//! run with friction, disturbance and sensor noise on.

use upsps_twin::control::ctc::Ctc;
use upsps_twin::control::Controller;
use upsps_twin::robot::{RobotModel, RobotParams, Variant};
use upsps_twin::run::build::build_plant;
use upsps_twin::run::scenario::Scenario;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

/// Heap allocations over 2000 control periods of 1 ms, `period(t)` each.
fn allocations_in(mut period: impl FnMut(f64)) -> usize {
    let before = allocations();
    for k in 0..2000 {
        period(k as f64 * 1e-3);
    }
    allocations() - before
}

#[test]
fn ctc_and_analytic_plant_steps_do_not_allocate() {
    let scenario = Scenario::default();
    let params = RobotParams::default();
    let mut plant = build_plant(&scenario, &params).unwrap();
    let mut ctc = Ctc::new(
        RobotModel::new(&params, Variant::Exact),
        scenario.gains(),
        None,
    );
    let traj = scenario.septic();
    let n = allocations_in(|t| {
        let out = ctc.compute(t, &traj.eval(t), &plant.state()).unwrap();
        plant.step(&out.tau).unwrap();
        std::hint::black_box(plant.telemetry());
    });
    assert_eq!(n, 0, "{n} heap allocations in 2000 control periods");
}

#[test]
fn the_oracle_and_the_analytic_plant_switch_models_at_events_without_allocating() {
    let text =
        "[[event]]\ntime = 0.5\npayload_mass = 1.0\npayload_position = [0.03, -0.02, 0.01]\n\
                [[event]]\ntime = 1.2\npayload_mass = 0.0\n";
    let scenario = Scenario::from_toml_str(text, "events.toml").unwrap();
    let params = RobotParams::default();
    let mut plant = build_plant(&scenario, &params).unwrap();
    let mut oracle = upsps_twin::run::build::build_oracle(&scenario, &params);
    let traj = scenario.septic();
    let n = allocations_in(|t| {
        let out = oracle.compute(t, &traj.eval(t), &plant.state()).unwrap();
        plant.step(&out.tau).unwrap();
        std::hint::black_box(plant.telemetry());
    });
    assert_eq!(
        n, 0,
        "{n} heap allocations in 2000 control periods across two events"
    );
}
