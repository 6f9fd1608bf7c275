//! Accuracy beside speed: the open-loop forces of models/scenarios/open_loop_fast.toml drive
//! every timed plant setting for [`ACCURACY_HORIZON`]; the "exact" solution is the analytic
//! plant at [`EXACT_SUBSTEPS`] RK4 steps per period. The feedforward controller ignores the
//! measured state, so every plant receives the same force history.

use std::path::Path;

use serde::Serialize;

use super::config::{run_err, BenchError, Unavailable};
use crate::plant::rapier::RapierSettings;
use crate::record::series::SeriesRecorder;
use crate::record::trace::TraceRecorder;
use crate::robot::RobotParams;
use crate::run::build::{build_plant, run_scenario};
use crate::run::recorder::Tee;
use crate::run::scenario::{PlantKind, Scenario};

/// The open-loop scenario of the accuracy figures (embedded: the bench needs no file).
pub const ACCURACY_SCENARIO_TOML: &str =
    include_str!("../../../models/scenarios/open_loop_fast.toml");
/// RK4 steps per 1-ms control period of the "exact" solution.
pub const EXACT_SUBSTEPS: usize = 100;
/// Horizon of the accuracy comparison (s).
pub const ACCURACY_HORIZON: f64 = 0.5;

/// Per-axis max |x - x_exact| and |x_dot - x_dot_exact| of one plant setting.
#[derive(Debug, Clone, Serialize)]
pub struct Accuracy {
    pub max_abs_x: [f64; 4],
    pub max_abs_xd: [f64; 4],
    /// Largest of max_abs_x over the axes (m and rad; both are tiny here).
    pub max_x: f64,
    /// The plant's loop-closure error, where it has loops to close (m).
    pub max_closure_error: Option<f64>,
}

impl Accuracy {
    pub fn new(max_abs_x: [f64; 4], max_abs_xd: [f64; 4], closure: Option<f64>) -> Self {
        Self {
            max_x: max_abs_x.iter().cloned().fold(0.0, f64::max),
            max_abs_x,
            max_abs_xd,
            max_closure_error: closure,
        }
    }
}

fn accuracy_scenario() -> Scenario {
    let mut s = Scenario::from_toml_str(
        ACCURACY_SCENARIO_TOML,
        "<embedded models/scenarios/open_loop_fast.toml>",
    )
    .expect("embedded scenario is valid (tested)");
    s.duration = ACCURACY_HORIZON;
    s.record.decimation = 1;
    s
}

/// Runs the accuracy scenario on a plant; returns its series and its max closure error.
fn open_loop(
    scenario: &Scenario,
    robot: &RobotParams,
    trace: Option<&Path>,
) -> Result<(SeriesRecorder, f64), BenchError> {
    let what = format!(
        "open-loop run on the {} plant",
        scenario.plant.kind.as_str()
    );
    let mut series = SeriesRecorder::with_capacity(scenario.steps() + 1);
    let result = match trace {
        Some(p) => {
            let mut tr = TraceRecorder::create(p)?;
            run_scenario(scenario, robot, &mut Tee(&mut series, &mut tr))
        }
        None => run_scenario(scenario, robot, &mut series),
    }
    .map_err(|e| run_err(&what, e))?;
    if let Some(e) = result.error() {
        return Err(run_err(&what, e));
    }
    Ok((series, result.max_loop_closure_error))
}

fn divergence(a: &SeriesRecorder, exact: &SeriesRecorder, closure: Option<f64>) -> Accuracy {
    let (mut dx, mut dxd) = ([0.0f64; 4], [0.0f64; 4]);
    for (ra, re) in a.samples.iter().zip(&exact.samples) {
        for j in 0..4 {
            dx[j] = dx[j].max((ra.x[j] - re.x[j]).abs());
            dxd[j] = dxd[j].max((ra.xd[j] - re.xd[j]).abs());
        }
    }
    Accuracy::new(dx, dxd, closure)
}

/// The twin's plants against the exact solution.
pub struct TwinAccuracy {
    pub analytic: Accuracy,
    pub rapier: Result<Accuracy, Unavailable>,
    /// The rapier plant at [`RapierSettings::multibody`].
    pub rapier_multibody: Result<Accuracy, Unavailable>,
}

/// Measures [`TwinAccuracy`]; writes the exact trace for MuJoCo's replay to `exact_trace`.
pub fn twin_accuracy(robot: &RobotParams, exact_trace: &Path) -> Result<TwinAccuracy, BenchError> {
    let base = accuracy_scenario();
    let mut s = base.clone();
    s.plant.substeps = EXACT_SUBSTEPS;
    let (exact, _) = open_loop(&s, robot, Some(exact_trace))?;
    let mut s = base.clone();
    s.plant.substeps = Scenario::default().plant.substeps;
    let (analytic, _) = open_loop(&s, robot, None)?;
    let mut s = base;
    s.plant.kind = PlantKind::Rapier;
    let mut rapier_at =
        |settings: RapierSettings| -> Result<Result<Accuracy, Unavailable>, BenchError> {
            s.rapier = settings;
            Ok(match build_plant(&s, robot) {
                Err(e) => Err(e.into()),
                Ok(_) => {
                    let (series, closure) = open_loop(&s, robot, None)?;
                    Ok(divergence(&series, &exact, Some(closure)))
                }
            })
        };
    Ok(TwinAccuracy {
        analytic: divergence(&analytic, &exact, None),
        rapier: rapier_at(RapierSettings::default())?,
        rapier_multibody: rapier_at(RapierSettings::multibody())?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accuracy_against_the_exact_solution() {
        let dir = tempfile::tempdir().unwrap();
        let trace = dir.path().join("exact.csv");
        let acc = twin_accuracy(&RobotParams::default(), &trace).unwrap();
        // One RK4 step per ms against 100: tiny but not zero (the two runs really differ).
        assert!(
            acc.analytic.max_x > 0.0 && acc.analytic.max_x < 1e-10,
            "{:?}",
            acc.analytic
        );
        // The rapier plant is an independent formulation: within the open-loop bound of its
        // validation (1e-3 over 0.5 s).
        let rapier = acc.rapier.unwrap();
        assert!(
            rapier.max_x > acc.analytic.max_x && rapier.max_x < 1e-3,
            "{rapier:?}"
        );
        let text = std::fs::read_to_string(&trace).unwrap();
        let periods = (ACCURACY_HORIZON / 1e-3).round() as usize;
        assert_eq!(
            text.lines().count(),
            1 + periods + 1,
            "header + one row per period + final"
        );
    }
}
