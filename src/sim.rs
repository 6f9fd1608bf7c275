//! The closed loop: measure -> control -> actuate -> step -> record, at a fixed control period
//! with zero-order hold. The controller never reaches into the plant.

use crate::control::Controller;
use crate::metrics::{MetricsAccumulator, Summary};
use crate::plant::Plant;
use crate::record::{Recorder, StepSample};
use crate::scenario::Scenario;
use crate::trajectory::Septic;

/// How a run ended.
#[derive(Debug)]
pub struct RunResult {
    pub summary: Summary,
    /// Set when the run stopped early (singular pose, stroke limit, divergence...).
    pub error: Option<String>,
}

/// Runs `scenario` with `controller` on `plant`, recording every `decimation`-th period.
/// A failure stops the loop, is stored in the summary, and the recorder is still finished.
pub fn run(
    scenario: &Scenario,
    trajectory: &Septic,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    recorder: &mut dyn Recorder,
) -> RunResult {
    let dt = scenario.control_period;
    let steps = scenario.steps();
    let decimation = scenario.record.decimation.max(1);
    let mut metrics = MetricsAccumulator::new(dt);
    let mut error: Option<String> = None;
    let mut done = 0;
    let poses = recorder.wants_link_poses();

    for k in 0..=steps {
        let t = k as f64 * dt;
        let measured = plant.state();
        let reference = trajectory.eval(t);
        let e = reference.x - measured.x;
        metrics.error(t, &e);
        let telemetry = plant.telemetry();
        metrics.closure(telemetry.closure_error);
        if k == steps {
            // The final state is measured and recorded, but not acted on.
            let sample = StepSample {
                t,
                reference,
                state: measured,
                error: e,
                error_rate: reference.xd - measured.xd,
                control: Default::default(),
                telemetry,
                link_poses: poses.then(|| plant.link_poses()),
            };
            if let Err(err) = recorder.record(&sample) {
                error = Some(err.to_string());
            }
            break;
        }
        let out = match controller.compute(t, &reference, &measured) {
            Ok(o) => o,
            Err(err) => {
                error = Some(format!("controller at t = {t:.3} s: {err}"));
                break;
            }
        };
        metrics.control(&out.tau, &out.kp, &out.kd, out.jacobian_condition);
        if k % decimation == 0 {
            let sample = StepSample {
                t,
                reference,
                state: measured,
                error: e,
                error_rate: reference.xd - measured.xd,
                control: out,
                telemetry,
                link_poses: poses.then(|| plant.link_poses()),
            };
            if let Err(err) = recorder.record(&sample) {
                error = Some(err.to_string());
                break;
            }
        }
        if let Err(err) = plant.step(&out.tau) {
            error = Some(format!(
                "{} plant at t = {:.3} s: {err}",
                plant.name(),
                t + dt
            ));
            break;
        }
        done = k + 1;
    }

    let summary = Summary {
        scenario: scenario.name.clone(),
        plant: plant.name().to_string(),
        controller: controller.name().to_string(),
        variant: scenario.controller.variant.as_str().to_string(),
        seed: scenario.seed,
        simulated_time: done as f64 * dt,
        steps: done,
        completed: error.is_none(),
        error: error.clone(),
        axes: metrics.axes(),
        max_abs_tau: metrics.max_abs_tau(),
        max_jacobian_condition: metrics.max_jacobian_condition(),
        max_loop_closure_error: metrics.max_loop_closure_error(),
    };
    let mut result = RunResult { summary, error };
    if let Err(err) = recorder.finish(&result.summary) {
        if result.error.is_none() {
            result.error = Some(err.to_string());
            result.summary.completed = false;
            result.summary.error = result.error.clone();
        }
    }
    result
}
