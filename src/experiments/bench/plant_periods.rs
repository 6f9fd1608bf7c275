//! The plant-period rows: one control period of the analytic and the rapier plant from the
//! holding state, beside `mj_step` (RK4, implicitfast), and with the default friction and
//! disturbance on (what a closed-loop run pays; no MuJoCo counterpart).

use std::hint::black_box;

use super::config::{run_err, BenchConfig, BenchError, Unavailable};
use super::harness::{Batch, Harness, Sample, Timing};
use super::model::holding;
use super::mujoco::{MjCall, MujocoServer};
use super::pairs::Comparison;
use crate::plant::rapier::RapierSettings;
use crate::plant::Plant;
use crate::robot::RobotParams;
use crate::run::build::build_plant;
use crate::run::scenario::{PlantKind, Scenario};

/// Periods one plant runs from the start pose (1 s: the platform stays put) before a fresh one.
const PERIODS_PER_PLANT: usize = 1000;

/// One timed plant setting.
#[derive(Debug, Clone, Copy)]
pub struct PlantRow<'a> {
    pub kind: PlantKind,
    /// With the scenario's default friction and disturbance (else without: the MJCF has neither).
    pub imperfect: bool,
    /// Rapier settings other than the default.
    pub rapier: Option<&'a RapierSettings>,
}

impl PlantRow<'_> {
    /// The paper's scenario from rest at the start pose.
    fn scenario(&self) -> Scenario {
        let mut s = Scenario::default();
        s.plant.kind = self.kind;
        if let Some(r) = self.rapier {
            s.rapier = r.clone();
        }
        s.initial.error = [0.0; 4];
        s.initial.velocity = [0.0; 4];
        if !self.imperfect {
            s.friction.enabled = false;
            s.disturbance.enabled = false;
        }
        s
    }
}

/// One sample of `calls` periods (wall and CPU per period).
type SampleFn<'a> = dyn FnMut() -> Result<Sample, BenchError> + 'a;

/// Warms up a sampler of one period held by the static forces (a fresh plant per batch,
/// untimed) and hands it to `use_it` with its calls per sample; Ok(Err) when the plant does not
/// build.
fn with_plant_sampler<T>(
    cfg: &BenchConfig,
    row: PlantRow,
    robot: &RobotParams,
    use_it: impl FnOnce(usize, &mut SampleFn) -> Result<T, BenchError>,
) -> Result<Result<T, Unavailable>, BenchError> {
    let s = row.scenario();
    let (_, tau) = holding(&s, robot)?;
    if let Err(e) = build_plant(&s, robot) {
        return Ok(Err(e.into()));
    }
    let what = format!("{} plant period", s.plant.kind.as_str());
    let mut sampler = Harness::from_config(cfg).prepare(
        || build_plant(&s, robot).map_err(|e| run_err(&what, e)),
        |p: &mut Box<dyn Plant>, _| p.step(black_box(&tau)).map_err(|e| run_err(&what, e)),
        Batch::Auto(PERIODS_PER_PLANT),
    )?;
    let calls = sampler.calls();
    use_it(calls, &mut || sampler.sample()).map(Ok)
}

/// The period's medians on its own (rows without a MuJoCo counterpart).
pub fn time_plant(
    cfg: &BenchConfig,
    row: PlantRow,
    robot: &RobotParams,
) -> Result<Result<Timing, Unavailable>, BenchError> {
    with_plant_sampler(cfg, row, robot, |calls, sample| {
        let samples = (0..cfg.samples.max(1))
            .map(|_| sample())
            .collect::<Result<Vec<Sample>, _>>()?;
        Ok(Timing::from_samples(&samples, calls))
    })
}

/// The period interleaved with MuJoCo's `call`.
pub fn compare_plant(
    cfg: &BenchConfig,
    server: &mut MujocoServer,
    row: PlantRow,
    call: MjCall,
    robot: &RobotParams,
) -> Result<Result<Comparison, Unavailable>, BenchError> {
    with_plant_sampler(cfg, row, robot, |calls, sample| {
        server.compare(cfg, call, calls, sample)
    })
}
