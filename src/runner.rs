//! Assembles a run from a scenario: the controller's model (nominal parameters), the plant
//! (mismatched parameters, imperfections), the trajectory, and runs the loop.

use nalgebra::Vector4;

use crate::control::ctc::Ctc;
use crate::control::feedforward::Feedforward;
use crate::control::ga::GaCtc;
use crate::control::Controller;
use crate::plant::analytic::AnalyticPlant;
use crate::plant::imperfections::Disturbance;
use crate::plant::rapier::{RapierConfig, RapierPlant};
use crate::plant::{Plant, PlantError};
use crate::record::Recorder;
use crate::robot::{RobotModel, RobotParams};
use crate::scenario::{ControllerKind, PlantKind, Scenario};
use crate::sim::{run, RunResult};

#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error("controller `{0}` is not available yet")]
    Controller(&'static str),
}

/// The controller the scenario asks for, on the nominal model.
pub fn build_controller(
    scenario: &Scenario,
    nominal: &RobotParams,
) -> Result<Box<dyn Controller>, BuildError> {
    let mut model = RobotModel::new(nominal, scenario.controller.variant);
    model.cond_limit = scenario.limits.max_jacobian_condition;
    let limit = scenario.controller.force_limit.map(Vector4::from);
    match scenario.controller.kind {
        ControllerKind::Ctc => Ok(Box::new(Ctc::new(model, scenario.gains(), limit))),
        ControllerKind::GaCtc => Ok(Box::new(GaCtc::new(
            model,
            scenario.controller.ga.clone(),
            scenario.control_period,
            scenario.seed,
            limit,
        ))),
        ControllerKind::Feedforward => Ok(Box::new(Feedforward::new(model))),
    }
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
    let params = scenario.mismatch.apply(nominal);
    let x0 = scenario.initial_state();
    match scenario.plant.kind {
        PlantKind::Analytic => {
            let mut model = RobotModel::new(&params, scenario.plant.variant);
            model.cond_limit = f64::INFINITY; // the plant moves wherever physics takes it
            Ok(Box::new(AnalyticPlant::new(
                model,
                scenario.friction,
                build_disturbance(scenario),
                x0,
                scenario.control_period,
                scenario.plant.substeps,
            )?))
        }
        PlantKind::Rapier => {
            if scenario.rapier.urdf.is_some() && !scenario.mismatch.is_identity() {
                return Err(BuildError::Plant(PlantError::Build(
                    "[rapier] urdf names a file, which cannot take the scenario's [mismatch]; \
                     leave rapier.urdf out to build from the (mismatched) parameters"
                        .into(),
                )));
            }
            Ok(Box::new(RapierPlant::new(RapierConfig {
                params: &params,
                settings: &scenario.rapier,
                friction: scenario.friction,
                disturbance: build_disturbance(scenario),
                initial: x0,
                dt: scenario.control_period,
                closure_bound: scenario.limits.max_closure_error,
            })?))
        }
    }
}

/// Builds and runs the scenario.
pub fn run_scenario(
    scenario: &Scenario,
    nominal: &RobotParams,
    recorder: &mut dyn Recorder,
) -> Result<RunResult, BuildError> {
    let mut controller = build_controller(scenario, nominal)?;
    let mut plant = build_plant(scenario, nominal)?;
    Ok(run(
        scenario,
        &scenario.septic(),
        plant.as_mut(),
        controller.as_mut(),
        recorder,
    ))
}
