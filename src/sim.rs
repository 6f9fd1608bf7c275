//! The closed loop: measure -> control -> actuate -> step -> record, at a fixed control period
//! with zero-order hold. The controller never reaches into the plant.

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::control::Controller;
use crate::error::ModelError;
use crate::metrics::{MetricsAccumulator, Summary};
use crate::plant::{Plant, PlantError};
use crate::record::{Recorder, StepSample};
use crate::robot::State;
use crate::scenario::Scenario;
use crate::trajectory::Septic;

/// Seeded white measurement noise (scenario `[sensor]`); a no-op when every std is zero.
struct SensorNoise {
    rng: ChaCha8Rng,
    pos: Vector4<f64>,
    vel: Vector4<f64>,
    on: bool,
}

impl SensorNoise {
    fn new(s: &Scenario) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(s.seed ^ 0x5E45_0B5E),
            pos: Vector4::from(s.sensor.position_noise_std),
            vel: Vector4::from(s.sensor.velocity_noise_std),
            on: s.sensor.is_noisy(),
        }
    }

    fn measure(&mut self, mut state: State) -> State {
        if self.on {
            for i in 0..4 {
                let (a, b): (f64, f64) = (
                    StandardNormal.sample(&mut self.rng),
                    StandardNormal.sample(&mut self.rng),
                );
                state.x[i] += a * self.pos[i];
                state.xd[i] += b * self.vel[i];
            }
        }
        state
    }
}

/// Why a run stopped early, for study tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    Diverged,
    StrokeLimit,
    ClosureError,
    SingularPose,
    Other,
}

impl FailureKind {
    pub fn of_model(e: &ModelError) -> Self {
        match e {
            ModelError::NonFinite { .. } | ModelError::MassMatrixNotPd => FailureKind::Diverged,
            ModelError::StrokeLimit { .. } => FailureKind::StrokeLimit,
            ModelError::Singular { .. } | ModelError::UJointSingular { .. } => {
                FailureKind::SingularPose
            }
            ModelError::FkNoConvergence { .. } => FailureKind::Other,
        }
    }

    pub fn of_plant(e: &PlantError) -> Self {
        match e {
            PlantError::Model(m) => Self::of_model(m),
            PlantError::Closure { .. } => FailureKind::ClosureError,
            PlantError::Diverged { .. } => FailureKind::Diverged,
            PlantError::Build(_) => FailureKind::Other,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            FailureKind::Diverged => "diverged",
            FailureKind::StrokeLimit => "stroke_limit",
            FailureKind::ClosureError => "closure_error",
            FailureKind::SingularPose => "singular_pose",
            FailureKind::Other => "other",
        }
    }
}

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
    let mut failure: Option<FailureKind> = None;
    let mut done = 0;
    let poses = recorder.wants_link_poses();
    let mut sensor = SensorNoise::new(scenario);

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
        if k == steps {
            // The final state is measured and recorded, but not acted on.
            let sample = StepSample {
                t,
                reference,
                state: truth,
                error: e,
                error_rate: reference.xd - truth.xd,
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
                failure = Some(FailureKind::of_model(&err));
                error = Some(format!("controller at t = {t:.3} s: {err}"));
                break;
            }
        };
        metrics.control(&out.tau, &out.kp, &out.kd, out.jacobian_condition);
        if k % decimation == 0 {
            let sample = StepSample {
                t,
                reference,
                state: truth,
                error: e,
                error_rate: reference.xd - truth.xd,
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
            failure = Some(FailureKind::of_plant(&err));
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
        failure: error
            .as_ref()
            .map(|_| failure.unwrap_or(FailureKind::Other)),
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
            result.summary.failure = Some(FailureKind::Other);
        }
    }
    result
}
