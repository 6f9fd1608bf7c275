//! The whole-run rows: a closed-loop run of the paper's scenario (default friction and
//! disturbance) per plant and controller, each repeat paired with as many bare implicitfast
//! `mj_step` calls as the run has periods.

use std::time::Instant;

use serde::Serialize;

use super::config::{run_err, BenchConfig, BenchError, Unavailable};
use super::harness::{thread_cpu_seconds, Sample, Timing};
use super::mujoco::{MjCall, MujocoServer};
use super::pairs::{interleave, PairRatio, Pairs};
use crate::robot::RobotParams;
use crate::run::build::run_scenario;
use crate::run::recorder::NullRecorder;
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};

/// One whole closed-loop run of a plant and controller.
#[derive(Debug, Clone, Serialize)]
pub struct RunTiming {
    pub plant: String,
    pub controller: String,
    pub duration_s: f64,
    /// Median wall and CPU time of the run (ms); None when unavailable or failed.
    pub wall_ms: Option<f64>,
    pub cpu_ms: Option<f64>,
    /// Simulated time / wall time, and / CPU time.
    pub real_time_factor: Option<f64>,
    pub real_time_factor_cpu: Option<f64>,
    /// Whole runs per second on one core (CPU time).
    pub runs_per_s_per_core: Option<f64>,
    /// The paired MuJoCo samples: this many implicitfast mj_step calls, median wall and CPU
    /// time (ms), and MuJoCo's time over the run's per pair.
    pub mj_steps: usize,
    pub mj_wall_ms: Option<f64>,
    pub mj_cpu_ms: Option<f64>,
    pub ratio_cpu: Option<PairRatio>,
    pub ratio_wall: Option<PairRatio>,
    /// Why there is no figure.
    pub unavailable: Option<String>,
}

/// One run: its wall and CPU time (us), or why it failed.
fn run_once(s: &Scenario, robot: &RobotParams) -> Result<Sample, Unavailable> {
    let (t0, c0) = (Instant::now(), thread_cpu_seconds());
    let r = run_scenario(s, robot, &mut NullRecorder)?;
    let (w, c) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
    match r.error() {
        Some(e) => Err(Unavailable::RunFailed {
            message: e.to_string(),
        }),
        None => Ok(Sample::per_call(w, c, 1)),
    }
}

impl RunTiming {
    fn new(s: &Scenario, mj_steps: usize) -> Self {
        Self {
            plant: s.plant.kind.as_str().into(),
            controller: s.controller.kind.as_str().into(),
            duration_s: s.duration,
            wall_ms: None,
            cpu_ms: None,
            real_time_factor: None,
            real_time_factor_cpu: None,
            runs_per_s_per_core: None,
            mj_steps,
            mj_wall_ms: None,
            mj_cpu_ms: None,
            ratio_cpu: None,
            ratio_wall: None,
            unavailable: None,
        }
    }

    fn fill(&mut self, p: &Pairs) {
        let twin = Timing::from_samples(&p.twin, 1);
        let mj = Timing::from_samples(&p.mujoco, self.mj_steps);
        let (w, c) = (twin.wall_us * 1e-6, twin.cpu_us * 1e-6);
        self.wall_ms = Some(w * 1e3);
        self.cpu_ms = Some(c * 1e3);
        self.real_time_factor = Some(self.duration_s / w);
        self.real_time_factor_cpu = Some(self.duration_s / c);
        self.runs_per_s_per_core = Some(1.0 / c);
        self.mj_wall_ms = Some(mj.wall_us * 1e-3);
        self.mj_cpu_ms = Some(mj.cpu_us * 1e-3);
        self.ratio_cpu = Some(p.ratio_cpu());
        self.ratio_wall = Some(p.ratio_wall());
    }
}

/// One untimed run, then `cfg.runs` pairs of (run, MuJoCo steps).
pub fn time_run(
    plant: PlantKind,
    controller: ControllerKind,
    robot: &RobotParams,
    cfg: &BenchConfig,
    server: &mut MujocoServer,
) -> Result<RunTiming, BenchError> {
    let mut s = Scenario::default();
    s.plant.kind = plant;
    s.controller.kind = controller;
    s.duration = cfg.run_duration_s;
    let steps = s.steps();
    let mut out = RunTiming::new(&s, steps);
    if let Err(e) = run_once(&s, robot) {
        out.unavailable = Some(e.to_string());
        return Ok(out);
    }
    server.sample(MjCall::StepImplicitfast, steps)?; // MuJoCo's warm-up
    let what = format!("{} + {} run", out.plant, out.controller);
    let pairs = interleave(
        cfg.runs,
        || run_once(&s, robot).map_err(|e| run_err(&what, e)),
        || {
            Ok(server
                .sample(MjCall::StepImplicitfast, steps)?
                .scaled(steps as f64))
        },
    )?;
    out.fill(&pairs);
    Ok(out)
}
