//! Assembles a run from a scenario: the controller on the nominal model (or the scenario's
//! `controller.robot`, with its friction compensation), the plant with
//! mismatched parameters and imperfections, the sensor, the trajectory; runs the closed loop
//! and writes the run's [`Summary`].

use nalgebra::Vector4;

use crate::config::{Checker, ConfigError};
use crate::control::ctc::{Ctc, CtcLaw, FrictionCompensation, RateSource};
use crate::control::feedforward::Feedforward;
use crate::control::ga::GaCtc;
use crate::control::oracle::Oracle;
use crate::control::Controller;
use crate::plant::analytic::{AnalyticConfig, AnalyticPlant};
use crate::plant::imperfections::Disturbance;
use crate::plant::payload::{
    check_event_robots, schedule, with_point_mass, PayloadEvent, Scheduled,
};
use crate::plant::rapier::{RapierConfig, RapierPlant};
use crate::plant::{Plant, PlantBuildError, PlantError};
use crate::robot::{RobotModel, RobotParams};
use crate::run::bounds::mismatched_params;
use crate::run::budget::{Budget, Outputs};
use crate::run::closed_loop::{run, LoopConfig, LoopEnd};
use crate::run::estimator::online::{EstimatorInput, OnlineEstimator};
use crate::run::estimator::settings::ModelSource;
use crate::run::outcome::{EventRecord, FailureKind, Outcome, Summary};
use crate::run::recorder::Recorder;
use crate::run::reference_check::check_reference;
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};
use crate::run::sensor::Sensor;

/// A run that cannot be assembled.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The controller's robot file (`controller.robot`) cannot be read.
    #[error("controller.robot: {0}")]
    ControllerRobot(ConfigError),
}

/// The checks of a run before it starts (docs/model.md, Checks): its budget against the limits
/// of [`crate::run::budget`] (`max_mcap_bytes` for its MCAP), the plant's mismatched robot, and
/// the reference sampled along its whole length against the controller model's strokes, U
/// joints and cond(J) limit. Errors name `origin` (the scenario file) and the key.
pub fn check_run(
    scenario: &Scenario,
    nominal: &RobotParams,
    origin: &str,
    outputs: &Outputs,
    max_mcap_bytes: f64,
) -> Result<Budget, ConfigError> {
    let budget = Budget::of(scenario, outputs);
    budget.check(scenario, origin, max_mcap_bytes)?;
    let plant_robot = mismatched_params(&scenario.mismatch, nominal, origin)?;
    check_event_robots(&Checker::new(origin), &scenario.events, &plant_robot)?;
    let mut model = RobotModel::new(nominal, scenario.controller.variant);
    model.cond_limit = scenario.limits.max_jacobian_condition;
    let reference = scenario.trajectory();
    check_reference(
        &model,
        scenario.duration,
        scenario.control_period,
        origin,
        |t| reference.eval(t),
    )?;
    Ok(budget)
}

/// The controller's robot: `controller.robot`, or the nominal one.
fn controller_robot(scenario: &Scenario, nominal: &RobotParams) -> Result<RobotParams, BuildError> {
    match &scenario.controller.robot {
        Some(path) => RobotParams::load(path).map_err(BuildError::ControllerRobot),
        None => Ok(nominal.clone()),
    }
}

/// The online estimator of the scenario's `[estimator]`, on the controller's robot (its prior)
/// and friction compensation; none without the section.
pub fn build_estimator(
    scenario: &Scenario,
    nominal: &RobotParams,
) -> Result<Option<OnlineEstimator>, BuildError> {
    let Some(config) = &scenario.estimator else {
        return Ok(None);
    };
    let robot = controller_robot(scenario, nominal)?;
    let mut model = RobotModel::new(&robot, scenario.controller.variant);
    model.cond_limit = scenario.limits.max_jacobian_condition;
    Ok(Some(OnlineEstimator::new(
        config,
        EstimatorInput {
            robot: &robot,
            model,
            friction: scenario.controller.friction_compensation,
            start_pose: scenario.trajectory().eval(0.0).x,
            control_period: scenario.control_period,
            hand_on: scenario.controller.model == ModelSource::Online,
        },
    )))
}

/// The controller the scenario asks for, on the nominal model or on `controller.robot`, with
/// `controller.friction_compensation` (CTC and GA-CTC; the open loop has no friction term).
pub fn build_controller(
    scenario: &Scenario,
    nominal: &RobotParams,
) -> Result<Box<dyn Controller>, BuildError> {
    let own = controller_robot(scenario, nominal)?;
    let params = &own;
    let mut model = RobotModel::new(params, scenario.controller.variant);
    model.cond_limit = scenario.limits.max_jacobian_condition;
    let limit = scenario.controller.force_limit.map(Vector4::from);
    let friction = scenario.controller.friction_compensation;
    match scenario.controller.kind {
        ControllerKind::Ctc => {
            let mut c = Ctc::new(model, scenario.gains(), limit);
            c.law.friction = friction;
            Ok(Box::new(c))
        }
        ControllerKind::GaCtc => {
            let mut c = GaCtc::new(
                model,
                scenario.controller.ga.clone(),
                scenario.control_period,
                scenario.seed,
                limit,
            );
            c.law.friction = friction;
            Ok(Box::new(c))
        }
        ControllerKind::Feedforward => Ok(Box::new(Feedforward::new(model))),
    }
}

/// The oracle ([`Oracle`]): CTC with the scenario's gains and force limit on the plant's true
/// model, `plant_robot` with `[mismatch]` applied in the plant's variant, each event's payload
/// from the event's step on, and the plant's limb friction compensated at the measured rates
/// (the passive-joint damping and the disturbance stay unknown to it).
pub fn build_oracle(scenario: &Scenario, plant_robot: &RobotParams) -> Box<dyn Controller> {
    let (truth, robots) = plant_robots(scenario, plant_robot);
    let limit = scenario.controller.force_limit.map(Vector4::from);
    let f = &scenario.friction;
    let friction = f.enabled.then_some(FrictionCompensation {
        coulomb: f.coulomb.0,
        viscous: f.viscous.0,
        coulomb_velocity: f.coulomb_velocity,
        rates: RateSource::Measured,
    });
    let law = |p: &RobotParams| {
        let mut model = RobotModel::new(p, scenario.plant.variant);
        model.cond_limit = scenario.limits.max_jacobian_condition;
        let mut law = CtcLaw::new(model, limit);
        law.friction = friction;
        law
    };
    let events = robots.into_iter().map(|r| r.map(|p| law(&p))).collect();
    Box::new(Oracle::new(
        law(&truth),
        events,
        scenario.gains(),
        scenario.control_period,
    ))
}

/// The plant's true robot (`plant_robot` with `[mismatch]` applied) and, per event, that robot
/// with the event's payload, from the event's step on.
pub fn plant_robots(
    scenario: &Scenario,
    plant_robot: &RobotParams,
) -> (RobotParams, Vec<Scheduled<RobotParams>>) {
    let truth = scenario.mismatch.apply(plant_robot);
    let events = schedule(&scenario.events, scenario.control_period, |e| {
        with_point_mass(&truth, &e.payload())
    });
    (truth, events)
}

/// The disturbance signal of the scenario (seeded), shared by every plant.
pub fn build_disturbance(scenario: &Scenario) -> Disturbance {
    Disturbance::new(
        scenario.disturbance,
        scenario.duration,
        scenario.control_period,
        scenario.seed,
    )
}

/// The plant the scenario asks for, with mismatched parameters and imperfections.
pub fn build_plant(
    scenario: &Scenario,
    nominal: &RobotParams,
) -> Result<Box<dyn Plant>, BuildError> {
    let (params, robots) = plant_robots(scenario, nominal);
    let x0 = scenario.initial_state();
    let dt = scenario.control_period;
    match scenario.plant.kind {
        PlantKind::Analytic => {
            let model_of = |p: &RobotParams| {
                let mut model = RobotModel::new(p, scenario.plant.variant);
                model.cond_limit = f64::INFINITY; // the plant moves wherever physics takes it
                model
            };
            let events = robots
                .into_iter()
                .map(|r| r.map(|p| model_of(&p)))
                .collect();
            let plant = AnalyticPlant::new(AnalyticConfig {
                model: model_of(&params),
                friction: scenario.friction,
                disturbance: build_disturbance(scenario),
                initial: x0,
                dt,
                substeps: scenario.plant.substeps,
            })?;
            Ok(Box::new(plant.with_events(events)))
        }
        PlantKind::Rapier => {
            if scenario.rapier.urdf.is_some() && !scenario.mismatch.is_identity() {
                return Err(BuildError::Plant(PlantBuildError::UrdfWithMismatch.into()));
            }
            let plant = RapierPlant::new(RapierConfig {
                params: &params,
                settings: &scenario.rapier,
                friction: scenario.friction,
                disturbance: build_disturbance(scenario),
                initial: x0,
                dt,
                closure_bound: scenario.limits.max_closure_error,
            })?;
            let events = schedule(&scenario.events, dt, PayloadEvent::payload);
            Ok(Box::new(plant.with_events(&events)))
        }
    }
}

/// The closed loop's view of the scenario.
pub fn loop_config(scenario: &Scenario) -> LoopConfig {
    LoopConfig {
        dt: scenario.control_period,
        steps: scenario.steps(),
        decimation: scenario.record.decimation,
        event_masses: Vec::new(),
    }
}

/// Each plant event's effective time and the plant's platform mass from then on (the robot the
/// plant is built on, its mismatch applied, plus the event's payload).
fn event_masses(scenario: &Scenario, plant_robot: &RobotParams) -> Vec<(f64, f64)> {
    let dt = scenario.control_period;
    plant_robots(scenario, plant_robot)
        .1
        .iter()
        .map(|s| (s.start(dt), s.value.platform.mass))
        .collect()
}

/// The summary of a run that ended at `end`.
pub fn summarize(
    scenario: &Scenario,
    plant: &dyn Plant,
    controller: &dyn Controller,
    end: LoopEnd,
) -> Summary {
    let m = &end.metrics;
    Summary {
        scenario: scenario.name.clone(),
        plant: plant.name().to_string(),
        controller: controller.name().to_string(),
        variant: scenario.controller.variant.as_str().to_string(),
        seed: scenario.seed,
        simulated_time: end.steps as f64 * scenario.control_period,
        steps: end.steps,
        axes: m.axes(),
        max_abs_tau: m.max_abs_tau(),
        max_jacobian_condition: m.max_jacobian_condition(),
        max_loop_closure_error: m.max_loop_closure_error(),
        events: applied_events(scenario, end.steps, &end.mass_settled_after),
        outcome: end.outcome,
        estimate: end.estimate,
    }
}

/// The scenario's plant events with the time each took effect, whether the run got there (the
/// step of the event ran), and when the online mass estimate settled after it.
fn applied_events(scenario: &Scenario, steps: usize, settled: &[Option<f64>]) -> Vec<EventRecord> {
    let dt = scenario.control_period;
    schedule(&scenario.events, dt, |e| *e)
        .into_iter()
        .enumerate()
        .map(|(i, s)| EventRecord {
            time: s.value.time,
            applied_at: s.start(dt),
            applied: s.step < steps,
            payload_mass: s.value.payload_mass,
            payload_position: s.value.payload_position,
            mass_settled_after: settled.get(i).copied().flatten(),
        })
        .collect()
}

/// Builds and runs the scenario; the recorder is finished with the summary, which says so when
/// finishing the record is what failed.
pub fn run_scenario(
    scenario: &Scenario,
    nominal: &RobotParams,
    recorder: &mut dyn Recorder,
) -> Result<Summary, BuildError> {
    run_scenario_with(scenario, nominal, nominal, recorder)
}

/// [`run_scenario`] with the plant built on other parameters than the controller's model
/// (studies drawing the true robot from an identification report).
pub fn run_scenario_with(
    scenario: &Scenario,
    nominal: &RobotParams,
    plant_robot: &RobotParams,
    recorder: &mut dyn Recorder,
) -> Result<Summary, BuildError> {
    let controller = build_controller(scenario, nominal)?;
    run_scenario_controlled(scenario, nominal, plant_robot, controller, recorder)
}

/// [`run_scenario_with`] with a controller built by the caller (the oracle, [`build_oracle`]).
pub fn run_scenario_controlled(
    scenario: &Scenario,
    nominal: &RobotParams,
    plant_robot: &RobotParams,
    mut controller: Box<dyn Controller>,
    recorder: &mut dyn Recorder,
) -> Result<Summary, BuildError> {
    let mut estimator = build_estimator(scenario, nominal)?;
    let mut plant = build_plant(scenario, plant_robot)?;
    let mut sensor = Sensor::new(&scenario.sensor, scenario.seed);
    let mut config = loop_config(scenario);
    config.event_masses = event_masses(scenario, plant_robot);
    let end = run(
        &config,
        &scenario.trajectory(),
        plant.as_mut(),
        controller.as_mut(),
        &mut sensor,
        recorder,
        estimator.as_mut(),
    );
    let mut summary = summarize(scenario, plant.as_ref(), controller.as_ref(), end);
    if let Err(err) = recorder.finish(&summary) {
        if summary.completed() {
            summary.outcome = Outcome::failed(FailureKind::Other, err.to_string());
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::recorder::NullRecorder;

    #[test]
    fn controller_robot_is_read_relative_to_the_scenario_and_changes_the_forces() {
        use crate::record::series::SeriesRecorder;
        use crate::robot::params::DEFAULT_ROBOT_TOML;
        let dir = tempfile::tempdir().unwrap();
        let heavy = DEFAULT_ROBOT_TOML.replacen("mass = 5.5\n", "mass = 7.0\n", 1);
        assert_ne!(heavy, DEFAULT_ROBOT_TOML);
        std::fs::write(dir.path().join("heavy.toml"), heavy).unwrap();
        let text = "duration = 0.01\n[initial]\nerror = [0.0, 0.0, 0.0, 0.0]\n[friction]\nenabled = false\n[disturbance]\nenabled = false\n";
        std::fs::write(dir.path().join("a.toml"), text).unwrap();
        let with = format!("{text}[controller]\nrobot = \"heavy.toml\"\n");
        std::fs::write(dir.path().join("b.toml"), with).unwrap();
        let first_tau = |name: &str| {
            let s = Scenario::load(&dir.path().join(name)).unwrap();
            let mut rec = SeriesRecorder::default();
            let r = run_scenario(&s, &Default::default(), &mut rec).unwrap();
            assert!(r.completed(), "{:?}", r.error());
            rec.samples[0].tau
        };
        let (a, b) = (first_tau("a.toml"), first_tau("b.toml"));
        // At rest on the reference the central limb carries the platform's weight: 1.5 kg more.
        assert!((b[0] - a[0] - 1.5 * 9.81).abs() < 1e-6, "{a:?} vs {b:?}");
    }

    #[test]
    fn open_loop_scenario_file_runs() {
        let s = Scenario::from_toml_str(
            include_str!("../../models/scenarios/open_loop.toml"),
            "open_loop.toml",
        )
        .unwrap();
        assert_eq!(s.controller.kind, ControllerKind::Feedforward);
        assert!(!s.friction.enabled && !s.disturbance.enabled);
        let r = run_scenario(&s, &Default::default(), &mut NullRecorder).unwrap();
        assert!(r.completed(), "{:?}", r.error());
        assert_eq!(r.steps, 500);
    }

    #[test]
    fn a_run_under_1_s_has_no_error_after_1_s_and_says_null() {
        let s = Scenario::from_toml_str(
            "duration = 0.5
",
            "s.toml",
        )
        .unwrap();
        let r = run_scenario(&s, &Default::default(), &mut NullRecorder).unwrap();
        assert!(r.completed(), "{:?}", r.error());
        let json = serde_json::to_value(&r).unwrap();
        for axis in ["z", "phi_x", "phi_y", "phi_z"] {
            assert!(json[axis]["max_abs_error_after_1s"].is_null(), "{json}");
            assert!(json[axis]["rms_error"].as_f64().unwrap() > 0.0);
        }
        let table = crate::run::outcome::format_table(&r);
        assert!(table.lines().nth(1).unwrap().contains("n/a"), "{table}");
        // Over 1 s the figure is there.
        let s = Scenario::from_toml_str(
            "duration = 1.5
",
            "s.toml",
        )
        .unwrap();
        let r = run_scenario(&s, &Default::default(), &mut NullRecorder).unwrap();
        assert!(r.axes.z.max_abs_error_after_1s.is_some_and(|e| e > 0.0));
    }

    fn refusal(text: &str) -> String {
        Scenario::from_toml_str(text, "s.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn scenario_numbers_are_bounded_and_named_with_their_range() {
        let e = refusal("[mismatch]\nplatform_com_offset = [nan, 0.0, 0.0]\n");
        assert!(
            e.contains("`mismatch.platform_com_offset[0]` is NaN; allowed range [-1, 1]"),
            "{e}"
        );
        let e = refusal("[friction]\ncoulomb = 1e300\n");
        assert!(
            e.contains("`friction.coulomb` is 1e300; allowed range [0, 100000]"),
            "{e}"
        );
        let e = refusal("[initial]\nvelocity = [0.0, 0.0, 11.0, 0.0]\n");
        assert!(
            e.contains("`initial.velocity[2]` is 11; allowed range [-10, 10]"),
            "{e}"
        );
        let e = refusal("[sensor]\nposition_noise_std = [0.0, 2.0, 0.0, 0.0]\n");
        assert!(e.contains("`sensor.position_noise_std[1]`"), "{e}");
        let e = refusal("[controller]\nkp = [1e300, 1.0, 1.0, 1.0]\n");
        assert!(
            e.contains("`controller.kp[0]` is 1e300; allowed range (0, 1e9]"),
            "{e}"
        );
    }

    #[test]
    fn check_run_refuses_before_anything_is_built() {
        let nominal = RobotParams::default();
        let s = Scenario::from_toml_str(
            "[trajectory]
end = [0.9, 0.0, 0.0, -10.0]
",
            "s.toml",
        )
        .unwrap();
        let e = check_run(&s, &nominal, "s.toml", &Outputs::default(), 1e9).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("s.toml: trajectory leaves the strokes"),
            "{e}"
        );
        let b = check_run(
            &Scenario::default(),
            &nominal,
            "s.toml",
            &Outputs::default(),
            1e9,
        )
        .unwrap();
        assert_eq!(b.control_steps, 1e4);
    }
}
