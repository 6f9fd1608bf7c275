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

use nalgebra::Vector4;

use crate::control::Controller;
use crate::plant::{Plant, PlantError};
use crate::run::estimator::online::OnlineEstimator;
use crate::run::estimator::sample::EstimateSample;
use crate::run::estimator::settling::Settling;
use crate::run::metrics::MetricsAccumulator;
use crate::run::outcome::{FailureKind, Outcome};
use crate::run::recorder::{Recorder, StepSample};
use crate::run::sensor::Sensor;
use crate::trajectory::Trajectory;

/// What the loop needs to know of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopConfig {
    /// Control period (s).
    pub dt: f64,
    /// Control periods to run.
    pub steps: usize,
    /// Record every n-th period (and always the final state).
    pub decimation: usize,
    /// Each plant event's time and the plant's platform mass from then on: how long after it
    /// the online mass estimate takes to stay within [`MASS_SETTLED`] of it, until the next
    /// event (a measurement of the run, never seen by the estimator).
    pub event_masses: Vec<(f64, f64)>,
}

/// The relative band of [`LoopEnd::mass_settled_after`].
pub const MASS_SETTLED: f64 = 0.02;

/// Where the loop stopped.
#[derive(Debug, Clone)]
pub struct LoopEnd {
    /// Control periods completed.
    pub steps: usize,
    pub outcome: Outcome,
    pub metrics: MetricsAccumulator,
    /// The online estimator's last estimate, when there is one.
    pub estimate: Option<EstimateSample>,
    /// Per event of [`LoopConfig::event_masses`], the time after it from which the online mass
    /// estimate stayed within [`MASS_SETTLED`] of the plant's until the next event or the end
    /// (`None`: never, or no estimator).
    pub mass_settled_after: Vec<Option<f64>>,
}

/// Runs the loop. A failure stops it and is returned in [`LoopEnd::outcome`]; the recorder is
/// not finished here (the caller finishes it with the summary). An online `estimator` sees the
/// measured limb lengths and the last command each period, before the controller, and hands
/// it its model when the scenario asks.
pub fn run(
    config: &LoopConfig,
    trajectory: &Trajectory,
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    sensor: &mut Sensor,
    recorder: &mut dyn Recorder,
    mut estimator: Option<&mut OnlineEstimator>,
) -> LoopEnd {
    let dt = config.dt;
    let steps = config.steps;
    let decimation = config.decimation.max(1);
    let mut metrics = MetricsAccumulator::new(dt);
    let mut outcome = Outcome::Completed;
    let mut done = 0;
    let poses = recorder.wants_link_poses();
    let mut last_tau = None;
    let mut settling = settlings(&config.event_masses);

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
        let estimate = estimator.as_deref_mut().map(|est| {
            let seen = (&telemetry.q, last_tau.as_ref(), &reference.xd);
            estimate(est, t, seen, controller)
        });
        if let Some(e) = &estimate {
            settle(&config.event_masses, &mut settling, t, e.mass);
        }
        let sample = |control| StepSample {
            t,
            reference,
            state: truth,
            error: e,
            error_rate: reference.xd - truth.xd,
            control,
            telemetry,
            link_poses: None,
            estimate,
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
        // Overflowing feedback shows here first: name it, not what it would break downstream.
        if let Some(i) = (0..4).find(|&i| !out.tau[i].is_finite()) {
            outcome = Outcome::failed(
                FailureKind::Diverged,
                format!("diverged at t = {t:.3} s: tau{i} is not finite (controller output)"),
            );
            break;
        }
        metrics.control(&out.tau, &out.kp, &out.kd, out.jacobian_condition);
        last_tau = Some(out.tau);
        if k % decimation == 0 {
            let mut s = sample(out);
            s.link_poses = poses.then(|| plant.link_poses());
            if let Err(err) = recorder.record(&s) {
                outcome = Outcome::failed(FailureKind::Other, err.to_string());
                break;
            }
        }
        if let Err(err) = plant.step(&sensor.actuate(&out.tau)) {
            outcome = plant_failure(plant.name(), &err, t + dt);
            break;
        }
        done = k + 1;
    }
    LoopEnd {
        steps: done,
        outcome,
        metrics,
        mass_settled_after: settling
            .iter()
            .map(|s| s.time().filter(|_| estimator.is_some()))
            .collect(),
        estimate: estimator.map(|e| e.sample()),
    }
}

/// A plant's failure in the step that ends at `t_end`, as the run's outcome.
fn plant_failure(plant: &str, err: &PlantError, t_end: f64) -> Outcome {
    let message = match err {
        PlantError::Diverged { what, t } => {
            format!("diverged at t = {t:.3} s: {what} is not finite ({plant} plant)")
        }
        _ => format!("{plant} plant at t = {t_end:.3} s: {err}"),
    };
    Outcome::failed(FailureKind::of_plant(err), message)
}

/// One [`Settling`] of the online mass per event.
fn settlings(event_masses: &[(f64, f64)]) -> Vec<Settling> {
    event_masses
        .iter()
        .map(|&(t0, m)| Settling::new(t0, m, MASS_SETTLED))
        .collect()
}

/// The online mass at time t, for the settling of the event in force (the last one at or
/// before t).
fn settle(event_masses: &[(f64, f64)], settling: &mut [Settling], t: f64, mass: f64) {
    let now = event_masses.iter().rposition(|&(t0, _)| t0 <= t);
    if let Some(s) = now.and_then(|i| settling.get_mut(i)) {
        s.push(t, mass);
    }
}

/// The estimator's period: its update from the limb lengths `q` measured now, the command of
/// the period that ended (none in the first period, which has no command behind it) and the
/// reference's rates, the model it hands the controller, and what it shows of the period.
fn estimate(
    est: &mut OnlineEstimator,
    t: f64,
    (q, last_tau, xd_desired): (&Vector4<f64>, Option<&Vector4<f64>>, &Vector4<f64>),
    controller: &mut dyn Controller,
) -> EstimateSample {
    if let Some(tau) = last_tau {
        if let Some(model) = est.update(t, q, tau, xd_desired) {
            controller.adopt(model);
        }
    }
    est.sample()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControlOutput;
    use crate::plant::analytic::{AnalyticConfig, AnalyticPlant};
    use crate::plant::imperfections::{Disturbance, Friction};
    use crate::robot::{ModelError, RobotModel, RobotParams, State, Variant};
    use crate::run::recorder::NullRecorder;
    use crate::run::scenario::Scenario;
    use crate::trajectory::Reference;

    /// A controller whose output overflows after a while.
    struct Overflowing;

    impl Controller for Overflowing {
        fn name(&self) -> &'static str {
            "overflowing"
        }
        fn compute(
            &mut self,
            t: f64,
            _: &Reference,
            _: &State,
        ) -> Result<ControlOutput, ModelError> {
            let f = if t > 0.0995 { f64::MAX * 10.0 } else { 0.0 };
            Ok(ControlOutput {
                tau: nalgebra::Vector4::repeat(f),
                ..Default::default()
            })
        }
    }

    #[test]
    fn a_non_finite_output_ends_the_run_naming_the_time_and_the_value() {
        let s = Scenario::from_toml_str("duration = 0.5\n", "s.toml").unwrap();
        let mut plant = AnalyticPlant::new(AnalyticConfig {
            model: RobotModel::new(&RobotParams::default(), Variant::Exact),
            friction: Friction::default(),
            disturbance: Disturbance::none(),
            initial: s.initial_state(),
            dt: s.control_period,
            substeps: 1,
        })
        .unwrap();
        let config = LoopConfig {
            dt: s.control_period,
            steps: s.steps(),
            decimation: 1,
            event_masses: Vec::new(),
        };
        let end = run(
            &config,
            &s.trajectory(),
            &mut plant,
            &mut Overflowing,
            &mut Sensor::new(&s.sensor, 1),
            &mut NullRecorder,
            None,
        );
        let Outcome::Failed { kind, message } = end.outcome else {
            panic!("the run completed");
        };
        assert_eq!(kind, FailureKind::Diverged);
        assert_eq!(
            message,
            "diverged at t = 0.100 s: tau0 is not finite (controller output)"
        );
        assert_eq!(end.steps, 100);
    }
}
