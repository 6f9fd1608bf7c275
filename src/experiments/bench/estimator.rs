//! The online estimator row: one update (filters, forward kinematics, regressor, Kalman step,
//! consistent copy, guard) on the limb lengths and commanded forces of a closed-loop run of the
//! payload case (docs/online.md). MuJoCo has no counterpart.

use nalgebra::Vector4;

use super::config::{run_err, BenchConfig, BenchError};
use super::harness::{Batch, Harness, Timing};
use crate::record::series::{SeriesRecorder, SeriesSample};
use crate::robot::kinematics::inverse_kinematics;
use crate::robot::{RobotModel, RobotParams};
use crate::run::build::{build_estimator, run_scenario};
use crate::run::estimator::online::OnlineEstimator;
use crate::run::scenario::Scenario;

/// The scenario of the row: the paper's move away from the yaw singularity, a heavier platform
/// with an off-centre payload, the controller on the online model.
pub const ESTIMATOR_SCENARIO: &str = concat!(
    include_str!("../../../models/scenarios/online_payload.toml"),
    "[controller]\nmodel = \"online\"\n[estimator]\n"
);

/// Periods an estimator is run untimed before a batch: past its filters' start-up, where an
/// update is only the filtering.
pub const WARMUP_PERIODS: usize = 200;

/// What the estimator sees of a run: (t, limb lengths, the command of the period before, the
/// reference's task rates).
pub type Measurements = Vec<(f64, Vector4<f64>, Vector4<f64>, Vector4<f64>)>;

/// A fresh estimator and the measurements of a `duration`-second run, the limb lengths from
/// the recorded state by inverse kinematics.
pub fn estimator_replay(
    robot: &RobotParams,
    duration: f64,
) -> Result<(Scenario, Measurements), BenchError> {
    let mut s = Scenario::from_toml_str(ESTIMATOR_SCENARIO, "<estimator bench>")
        .map_err(|e| run_err("estimator scenario", e))?;
    s.duration = duration.max(2.0 * WARMUP_PERIODS as f64 * s.control_period);
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let r = run_scenario(&s, robot, &mut rec).map_err(|e| run_err("estimator run", e))?;
    if let Some(e) = r.error() {
        return Err(run_err("estimator run", e));
    }
    let model = RobotModel::new(robot, s.controller.variant);
    let trajectory = s.trajectory();
    let m = rec
        .samples
        .windows(2)
        .map(|w: &[SeriesSample]| {
            let q = inverse_kinematics(&model, &Vector4::from(w[1].x));
            let xd = trajectory.eval(w[1].t).xd;
            (w[1].t, q, Vector4::from(w[0].tau), xd)
        })
        .collect();
    Ok((s, m))
}

/// An estimator past the filters' start-up: `WARMUP_PERIODS` updates of `m` done.
pub fn warmed_estimator(
    s: &Scenario,
    robot: &RobotParams,
    m: &Measurements,
) -> Result<OnlineEstimator, BenchError> {
    let mut e = build_estimator(s, robot)
        .map_err(|e| run_err("estimator", e))?
        .ok_or_else(|| run_err("estimator", "the scenario has none"))?;
    for (t, q, tau, xd) in &m[..WARMUP_PERIODS] {
        e.update(*t, q, tau, xd);
    }
    Ok(e)
}

/// One estimator update, per call, over the replayed run.
pub fn time_estimator_update(robot: &RobotParams, cfg: &BenchConfig) -> Result<Timing, BenchError> {
    let (s, m) = estimator_replay(robot, cfg.run_duration_s)?;
    let n = m.len() - WARMUP_PERIODS;
    Harness::from_config(cfg).time(
        || warmed_estimator(&s, robot, &m),
        |e, i| {
            let (t, q, tau, xd) = &m[WARMUP_PERIODS + i % n];
            std::hint::black_box(e.update(*t, std::hint::black_box(q), tau, xd));
            Ok(())
        },
        Batch::Auto(n),
    )
}
