//! The closed loop at a fixed control period with zero-order hold: measure -> control ->
//! actuate -> step -> record. The controller never reaches into the plant.
//!
//! ```text
//!             x_d, x_dot_d, x_dd_d
//!  trajectory ----------------------> controller --tau--> plant --x (true)--+--> recorder
//!                                        ^                                  |
//!                                        +-------- x measured <-- sensor <--+
//! ```
//!
//! The loop knows nothing of scenario files: [`LoopConfig`] is all it reads, and it returns
//! where it stopped ([`LoopEnd`]); [`crate::run::build`] turns that into the run's summary.

use crate::control::Controller;
use crate::plant::Plant;
use crate::run::metrics::MetricsAccumulator;
use crate::run::outcome::{FailureKind, Outcome};
use crate::run::recorder::{Recorder, StepSample};
use crate::run::sensor::Sensor;
use crate::trajectory::Trajectory;

/// What the loop needs to know of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Control period (s).
    pub dt: f64,
    /// Control periods to run.
    pub steps: usize,
    /// Record every n-th period (and always the final state).
    pub decimation: usize,
}

/// Where the loop stopped.
#[derive(Debug, Clone)]
pub struct LoopEnd {
    /// Control periods completed.
    pub steps: usize,
    pub outcome: Outcome,
    pub metrics: MetricsAccumulator,
}

/// Runs the loop. A failure stops it and is returned in [`LoopEnd::outcome`]; the recorder is
/// not finished here (the caller finishes it with the summary).
pub fn run(
    config: &LoopConfig,
    trajectory: &Trajectory,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    sensor: &mut Sensor,
    recorder: &mut dyn Recorder,
) -> LoopEnd {
    let dt = config.dt;
    let steps = config.steps;
    let decimation = config.decimation.max(1);
    let mut metrics = MetricsAccumulator::new(dt);
    let mut outcome = Outcome::Completed;
    let mut done = 0;
    let poses = recorder.wants_link_poses();

    for k in 0..=steps {
        let t = k as f64 * dt;
        // Metrics and records use the true state; the controller sees the measured one.
        let truth = plant.state();
        let measured = sensor.measure(truth);
        let reference = trajectory.eval(t);
        let e = reference.x - truth.x;
        metrics.error(t, &e);
        let telemetry = plant.telemetry();
        metrics.closure(telemetry.closure_error);
        let telemetry = sensor.record_limbs(telemetry);
        let sample = |control| StepSample {
            t,
            reference,
            state: truth,
            error: e,
            error_rate: reference.xd - truth.xd,
            control,
            telemetry,
            link_poses: None,
        };
        if k == steps {
            // The final state is measured and recorded, but not acted on.
            let mut s = sample(Default::default());
            s.link_poses = poses.then(|| plant.link_poses());
            if let Err(err) = recorder.record(&s) {
                outcome = Outcome::failed(FailureKind::Other, err.to_string());
            }
            break;
        }
        let out = match controller.compute(t, &reference, &measured) {
            Ok(o) => o,
            Err(err) => {
                outcome = Outcome::failed(
                    FailureKind::of_model(&err),
                    format!("controller at t = {t:.3} s: {err}"),
                );
                break;
            }
        };
        metrics.control(&out.tau, &out.kp, &out.kd, out.jacobian_condition);
        if k % decimation == 0 {
            let mut s = sample(out);
            s.link_poses = poses.then(|| plant.link_poses());
            if let Err(err) = recorder.record(&s) {
                outcome = Outcome::failed(FailureKind::Other, err.to_string());
                break;
            }
        }
        if let Err(err) = plant.step(&sensor.actuate(&out.tau)) {
            outcome = Outcome::failed(
                FailureKind::of_plant(&err),
                format!("{} plant at t = {:.3} s: {err}", plant.name(), t + dt),
            );
            break;
        }
        done = k + 1;
    }
    LoopEnd {
        steps: done,
        outcome,
        metrics,
    }
}
