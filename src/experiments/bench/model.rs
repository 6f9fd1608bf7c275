//! The model rows: one evaluation of M, C, G, J beside MuJoCo's `mj_inverse`, and the state
//! every plant timing starts from.

use std::hint::black_box;

use nalgebra::Vector4;

use super::config::{run_err, BenchConfig, BenchError};
use super::harness::{Batch, Harness};
use super::mujoco::{MjCall, MujocoServer};
use super::pairs::Comparison;
use crate::robot::dynamics::{evaluate, inverse_dynamics};
use crate::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use crate::run::scenario::Scenario;

/// The trajectory's start pose at rest and the exact static forces that hold it there (the
/// state validation/bench_mujoco.py times MuJoCo in).
pub fn holding(
    scenario: &Scenario,
    robot: &RobotParams,
) -> Result<(State, Vector4<f64>), BenchError> {
    let model = RobotModel::new(robot, Variant::Exact);
    let mut data = ModelData::new();
    let x = scenario.septic().eval(0.0).x;
    let zero = Vector4::zeros();
    evaluate(&model, &mut data, &x, &zero);
    let tau = inverse_dynamics(&data, &zero, &zero).map_err(|e| run_err("holding forces", e))?;
    Ok((State { x, xd: zero }, tau))
}

/// `robot::dynamics::evaluate` at the holding state, interleaved with `mj_inverse`.
pub fn compare_model_eval(
    robot: &RobotParams,
    cfg: &BenchConfig,
    server: &mut MujocoServer,
) -> Result<Comparison, BenchError> {
    let model = RobotModel::new(robot, Variant::Exact);
    let (x0, _) = holding(&Scenario::default(), robot)?;
    let mut twin = Harness::from_config(cfg).prepare(
        || Ok(ModelData::new()),
        |d, _| {
            evaluate(&model, d, black_box(&x0.x), black_box(&x0.xd));
            black_box(d.mass[(0, 0)] + d.coriolis[0] + d.gravity[0] + d.jac[(1, 1)]);
            Ok(())
        },
        Batch::Auto(usize::MAX),
    )?;
    let calls = twin.calls();
    server.compare(cfg, MjCall::Inverse, calls, || twin.sample())
}
