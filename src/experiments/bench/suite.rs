//! The bench suite: every row of `upsps-twin bench`, measured and collected into a report.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use super::harness::{median, thread_cpu_seconds, Batch, Harness, Timing};
use super::mujoco::{MujocoResult, MujocoSide};
use super::targets::targets;

use nalgebra::Vector4;
use serde::Serialize;

use crate::control::Controller;
use crate::plant::rapier::RapierSettings;
use crate::plant::Plant;
use crate::record::trace::TraceRecorder;
use crate::robot::dynamics::{evaluate, inverse_dynamics};
use crate::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use crate::run::build::{build_controller, build_plant, run_scenario};
use crate::run::outcome::Summary;
use crate::run::recorder::{NullRecorder, RecordError, Recorder, StepSample, Tee};
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};
use crate::trajectory::Reference;

/// The open-loop scenario of the accuracy figures (embedded: the bench needs no file).
pub const ACCURACY_SCENARIO_TOML: &str =
    include_str!("../../../models/scenarios/open_loop_fast.toml");
/// RK4 steps per 1-ms control period of the "exact" solution.
pub const EXACT_SUBSTEPS: usize = 100;
/// Horizon of the accuracy comparison (s).
pub const ACCURACY_HORIZON: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{what}: {msg}")]
    Run { what: String, msg: String },
    #[error("MuJoCo side (`{cmd}`): {msg}")]
    Mujoco { cmd: String, msg: String },
    #[error(transparent)]
    Record(#[from] RecordError),
}

fn run_err(what: &str, e: impl std::fmt::Display) -> BenchError {
    BenchError::Run {
        what: what.to_string(),
        msg: e.to_string(),
    }
}

/// How long and how often to measure.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BenchConfig {
    /// Few repeats (the smoke test): figures exist but are rough.
    pub quick: bool,
    /// Timed batches per figure; the median is reported.
    pub samples: usize,
    /// Untimed calls before the first batch, for at least this long.
    pub warmup_s: f64,
    /// Target duration of one batch (its call count follows from the warm-up).
    pub batch_s: f64,
    /// Repeats of each whole closed-loop run (after one untimed run).
    pub runs: usize,
    /// Simulated duration of the whole closed-loop runs (s).
    pub run_duration_s: f64,
    /// MuJoCo: repeats and calls per sample.
    pub mj_repeats: usize,
    pub mj_calls: usize,
}

impl BenchConfig {
    pub fn new(quick: bool) -> Self {
        if quick {
            Self {
                quick,
                samples: 3,
                warmup_s: 0.01,
                batch_s: 0.002,
                runs: 1,
                run_duration_s: 0.5,
                mj_repeats: 3,
                mj_calls: 300,
            }
        } else {
            Self {
                quick,
                samples: 21,
                warmup_s: 0.3,
                batch_s: 0.02,
                runs: 5,
                run_duration_s: 10.0,
                mj_repeats: 21,
                mj_calls: 5000,
            }
        }
    }

    fn harness(&self) -> Harness {
        Harness {
            warmup: Duration::from_secs_f64(self.warmup_s),
            batch: Duration::from_secs_f64(self.batch_s),
            samples: self.samples,
        }
    }
}

/// Keeps (t, reference, state, tau) of every recorded period (allocates: not for timed code).
#[derive(Default)]
struct Log {
    rows: Vec<(f64, Reference, State, Vector4<f64>)>,
}

impl Recorder for Log {
    fn wants_link_poses(&self) -> bool {
        false
    }
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.rows.push((s.t, s.reference, s.state, s.control.tau));
        Ok(())
    }
    fn finish(&mut self, _summary: &Summary) -> Result<(), RecordError> {
        Ok(())
    }
}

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
    pub(super) fn new(max_abs_x: [f64; 4], max_abs_xd: [f64; 4], closure: Option<f64>) -> Self {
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

/// Runs the accuracy scenario on a plant; returns its log and its max closure error.
fn open_loop(
    scenario: &Scenario,
    robot: &RobotParams,
    trace: Option<&Path>,
) -> Result<(Log, f64), BenchError> {
    let what = format!(
        "open-loop run on the {} plant",
        scenario.plant.kind.as_str()
    );
    let mut log = Log::default();
    let result = match trace {
        Some(p) => {
            let mut tr = TraceRecorder::create(p)?;
            run_scenario(scenario, robot, &mut Tee(&mut log, &mut tr))
        }
        None => run_scenario(scenario, robot, &mut log),
    }
    .map_err(|e| run_err(&what, e))?;
    if let Some(e) = result.error() {
        return Err(run_err(&what, e));
    }
    Ok((log, result.max_loop_closure_error))
}

fn divergence(a: &Log, exact: &Log, closure: Option<f64>) -> Accuracy {
    let (mut dx, mut dxd) = ([0.0f64; 4], [0.0f64; 4]);
    for (ra, re) in a.rows.iter().zip(&exact.rows) {
        for j in 0..4 {
            dx[j] = dx[j].max((ra.2.x[j] - re.2.x[j]).abs());
            dxd[j] = dxd[j].max((ra.2.xd[j] - re.2.xd[j]).abs());
        }
    }
    Accuracy::new(dx, dxd, closure)
}

/// The twin's plants against the exact solution; writes the exact trace for the MuJoCo replay.
struct TwinAccuracy {
    analytic: Accuracy,
    rapier: Result<Accuracy, String>,
    /// The rapier plant at [`RapierSettings::multibody`].
    rapier_multibody: Result<Accuracy, String>,
}

fn twin_accuracy(robot: &RobotParams, exact_trace: &Path) -> Result<TwinAccuracy, BenchError> {
    let base = accuracy_scenario();
    let mut s = base.clone();
    s.plant.substeps = EXACT_SUBSTEPS;
    let (exact, _) = open_loop(&s, robot, Some(exact_trace))?;
    let mut s = base.clone();
    s.plant.substeps = Scenario::default().plant.substeps;
    let (analytic, _) = open_loop(&s, robot, None)?;
    let mut s = base;
    s.plant.kind = PlantKind::Rapier;
    let mut rapier_at = |settings: RapierSettings| -> Result<Result<Accuracy, String>, BenchError> {
        s.rapier = settings;
        Ok(match build_plant(&s, robot) {
            Err(e) => Err(e.to_string()),
            Ok(_) => {
                let (log, closure) = open_loop(&s, robot, None)?;
                Ok(divergence(&log, &exact, Some(closure)))
            }
        })
    };
    Ok(TwinAccuracy {
        analytic: divergence(&analytic, &exact, None),
        rapier: rapier_at(RapierSettings::default())?,
        rapier_multibody: rapier_at(RapierSettings::multibody())?,
    })
}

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
    /// Whole runs per second on one core (CPU time; issue 6 asks for it per plant and controller).
    pub runs_per_s_per_core: Option<f64>,
    /// Why there is no figure.
    pub unavailable: Option<String>,
}

/// The machine and its load.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cpu_model: String,
    pub cpus: usize,
    /// 1-minute load average at the start and the end of the bench.
    pub load_start: Option<f64>,
    pub load_end: Option<f64>,
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// A target of issues 2, 3, 5, 8 and whether this run meets it.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    pub issue: u32,
    pub target: String,
    /// The measured figure, in words.
    pub measured: String,
    /// None when the figure is unavailable.
    pub met: Option<bool>,
}

/// Everything one `bench` invocation measured. The flat `*_us` keys are medians in
/// microseconds (wall clock); `*_cpu_us` the same in CPU time; null = unavailable.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub model_eval_us: f64,
    pub mj_inverse_us: f64,
    pub analytic_period_us: f64,
    pub mj_step_rk4_us: f64,
    pub mj_step_implicitfast_us: f64,
    pub rapier_period_us: Option<f64>,
    pub ctc_step_us: f64,
    pub ga_ctc_period_us: Option<f64>,
    pub ga_tuning_event_us: Option<f64>,
    pub model_eval_cpu_us: f64,
    pub mj_inverse_cpu_us: f64,
    pub analytic_period_cpu_us: f64,
    pub mj_step_rk4_cpu_us: f64,
    pub mj_step_implicitfast_cpu_us: f64,
    pub rapier_period_cpu_us: Option<f64>,
    pub ctc_step_cpu_us: f64,
    pub ga_ctc_period_cpu_us: Option<f64>,
    pub ga_tuning_event_cpu_us: Option<f64>,
    /// Max |x - x_exact| over 0.5 s (largest axis) per plant setting.
    pub analytic_rk4_max_error: f64,
    pub rapier_max_error: Option<f64>,
    pub mj_rk4_max_error: f64,
    pub mj_implicitfast_max_error: f64,
    /// Full figures.
    pub timings: BTreeMap<String, Option<Timing>>,
    pub accuracy: BTreeMap<String, Option<Accuracy>>,
    pub ga_tuning_event: Option<TuningEvent>,
    pub runs: Vec<RunTiming>,
    pub unavailable: BTreeMap<String, String>,
    pub targets: Vec<Target>,
    pub mujoco: MujocoResult,
    pub machine: Machine,
    pub config: BenchConfig,
    /// Wall time of the whole bench (s).
    pub elapsed_s: f64,
}

/// The state and forces every plant timing starts from: the trajectory's start pose at rest,
/// held by the exact static forces (the same state as validation/mj_bench.py's).
fn holding(scenario: &Scenario, robot: &RobotParams) -> Result<(State, Vector4<f64>), BenchError> {
    let model = RobotModel::new(robot, Variant::Exact);
    let mut data = ModelData::new();
    let x = scenario.septic().eval(0.0).x;
    let zero = Vector4::zeros();
    evaluate(&model, &mut data, &x, &zero);
    let tau = inverse_dynamics(&data, &zero, &zero).map_err(|e| run_err("holding forces", e))?;
    Ok((State { x, xd: zero }, tau))
}

/// The scenario of the plant-period timings: the paper's, from rest at the start pose, without
/// friction and disturbance (the MJCF has neither), so that the plants do MuJoCo's work.
/// With `imperfect`, the scenario's default friction and disturbance stay on (what a closed-loop
/// run pays).
fn period_scenario(kind: PlantKind, imperfect: bool, rapier: Option<&RapierSettings>) -> Scenario {
    let mut s = Scenario::default();
    s.plant.kind = kind;
    if let Some(r) = rapier {
        s.rapier = r.clone();
    }
    s.initial.error = [0.0; 4];
    s.initial.velocity = [0.0; 4];
    if !imperfect {
        s.friction.enabled = false;
        s.disturbance.enabled = false;
    }
    s
}

fn time_plant(
    h: &Harness,
    kind: PlantKind,
    imperfect: bool,
    rapier: Option<&RapierSettings>,
    robot: &RobotParams,
) -> Result<Result<Timing, String>, BenchError> {
    let s = period_scenario(kind, imperfect, rapier);
    let (_, tau) = holding(&s, robot)?;
    if let Err(e) = build_plant(&s, robot) {
        return Ok(Err(e.to_string()));
    }
    let what = format!("{} plant period", kind.as_str());
    let t = h.time(
        || build_plant(&s, robot).map_err(|e| run_err(&what, e)),
        |p: &mut Box<dyn Plant>, _| p.step(black_box(&tau)).map_err(|e| run_err(&what, e)),
        Batch::Auto(1000), // 1 s from the start pose: the platform stays put
    )?;
    Ok(Ok(t))
}

/// (t, reference, measured state) of each control period of a closed-loop run.
type Replay = Vec<(f64, Reference, State)>;

/// The measured states a controller saw in its own closed loop on the analytic plant (default
/// scenario), to replay into a fresh controller for timing.
fn closed_loop_states(
    kind: ControllerKind,
    robot: &RobotParams,
    duration: f64,
) -> Result<Result<Replay, String>, BenchError> {
    let mut s = Scenario::default();
    s.controller.kind = kind;
    s.duration = duration;
    if let Err(e) = build_controller(&s, robot) {
        return Ok(Err(e.to_string()));
    }
    let mut log = Log::default();
    let r = run_scenario(&s, robot, &mut log).map_err(|e| run_err("closed-loop run", e))?;
    if let Some(e) = r.error() {
        return Err(run_err(&format!("{} closed-loop run", kind.as_str()), e));
    }
    log.rows.pop(); // the final state is not acted on
    Ok(Ok(log
        .rows
        .into_iter()
        .map(|(t, r, x, _)| (t, r, x))
        .collect()))
}

fn time_controller(
    h: &Harness,
    kind: ControllerKind,
    robot: &RobotParams,
    cfg: &BenchConfig,
) -> Result<Result<Timing, String>, BenchError> {
    let seq = match closed_loop_states(kind, robot, cfg.run_duration_s)? {
        Ok(v) => v,
        Err(e) => return Ok(Err(e)),
    };
    let mut s = Scenario::default();
    s.controller.kind = kind;
    let what = format!("{} step", kind.as_str());
    // A stateless law is timed per call over a batch of states; a tuning controller over the
    // whole replayed run from a fresh start, so the time is amortised over its tuning events.
    let (batch, harness) = match kind {
        ControllerKind::Ctc | ControllerKind::Feedforward => (Batch::Auto(seq.len()), *h),
        ControllerKind::GaCtc => (
            Batch::Fixed(seq.len()),
            Harness {
                samples: cfg.runs,
                ..*h
            },
        ),
    };
    let t = harness.time(
        || build_controller(&s, robot).map_err(|e| run_err(&what, e)),
        |c: &mut Box<dyn Controller>, i| {
            let (t, r, x) = &seq[i % seq.len()];
            black_box(c.compute(*t, black_box(r), black_box(x)))
                .map(|_| ())
                .map_err(|e| run_err(&what, e))
        },
        batch,
    )?;
    Ok(Ok(t))
}

/// One GA tuning event (all four axes) inside the replayed GA-CTC run: the median time of the
/// calls that tune minus the median of those that do not (the CTC law both share), with its
/// share of the tuning period. Each call is timed on its own, so this pass is separate from the
/// amortised one.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TuningEvent {
    pub wall_us: f64,
    pub cpu_us: f64,
    pub events: usize,
    pub tuning_period_ms: f64,
    /// cpu_us as a fraction of the tuning period.
    pub period_fraction_cpu: f64,
}

fn time_tuning_event(
    robot: &RobotParams,
    cfg: &BenchConfig,
) -> Result<Result<TuningEvent, String>, BenchError> {
    let seq = match closed_loop_states(ControllerKind::GaCtc, robot, cfg.run_duration_s)? {
        Ok(v) => v,
        Err(e) => return Ok(Err(e)),
    };
    let mut s = Scenario::default();
    s.controller.kind = ControllerKind::GaCtc;
    let period = s.controller.ga.tuning_period_steps.max(1);
    let mut c = build_controller(&s, robot).map_err(|e| run_err("ga-ctc", e))?;
    let (mut tw, mut tc, mut pw, mut pc) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, (t, r, x)) in seq.iter().enumerate() {
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        black_box(c.compute(*t, black_box(r), black_box(x))).map_err(|e| run_err("ga-ctc", e))?;
        let (w, cpu) = (
            t0.elapsed().as_secs_f64() * 1e6,
            (thread_cpu_seconds() - c0) * 1e6,
        );
        if i % period == 0 {
            tw.push(w);
            tc.push(cpu);
        } else {
            pw.push(w);
            pc.push(cpu);
        }
    }
    let events = tw.len();
    let cpu_us = median(&mut tc) - median(&mut pc);
    let tuning_period_ms = period as f64 * s.control_period * 1e3;
    Ok(Ok(TuningEvent {
        wall_us: median(&mut tw) - median(&mut pw),
        cpu_us,
        events,
        tuning_period_ms,
        period_fraction_cpu: cpu_us * 1e-3 / tuning_period_ms,
    }))
}

fn time_run(
    plant: PlantKind,
    controller: ControllerKind,
    robot: &RobotParams,
    cfg: &BenchConfig,
) -> RunTiming {
    let mut s = Scenario::default();
    s.plant.kind = plant;
    s.controller.kind = controller;
    s.duration = cfg.run_duration_s;
    let mut out = RunTiming {
        plant: plant.as_str().into(),
        controller: controller.as_str().into(),
        duration_s: s.duration,
        wall_ms: None,
        cpu_ms: None,
        real_time_factor: None,
        real_time_factor_cpu: None,
        runs_per_s_per_core: None,
        unavailable: None,
    };
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for k in 0..=cfg.runs {
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        let r = run_scenario(&s, robot, &mut NullRecorder);
        let (w, c) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
        match r {
            Err(e) => {
                out.unavailable = Some(e.to_string());
                return out;
            }
            Ok(r) if r.error().is_some() => {
                out.unavailable = Some(format!("run failed: {}", r.error().unwrap_or_default()));
                return out;
            }
            Ok(_) if k > 0 => {
                wall.push(w);
                cpu.push(c);
            }
            Ok(_) => {} // the first run warms up
        }
    }
    let (w, c) = (median(&mut wall), median(&mut cpu));
    out.wall_ms = Some(w * 1e3);
    out.cpu_ms = Some(c * 1e3);
    out.real_time_factor = Some(s.duration / w);
    out.real_time_factor_cpu = Some(s.duration / c);
    out.runs_per_s_per_core = Some(1.0 / c);
    out
}

fn ok_or_note<T>(
    r: Result<T, String>,
    key: &str,
    unavailable: &mut BTreeMap<String, String>,
) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(e) => {
            unavailable.insert(key.to_string(), e);
            None
        }
    }
}

/// Runs the whole bench: accuracy, MuJoCo, Rust timings, whole runs, targets.
/// `workdir` receives the exact trace.
pub fn run(
    robot: &RobotParams,
    cfg: &BenchConfig,
    mujoco: &MujocoSide,
    workdir: &Path,
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, BenchError> {
    let start = Instant::now();
    let machine_start = load_average();
    let mut unavailable = BTreeMap::new();

    progress("accuracy: exact solution, analytic and rapier plants");
    let exact_trace = workdir.join("exact.csv");
    let acc = twin_accuracy(robot, &exact_trace)?;
    let rapier_acc = ok_or_note(acc.rapier, "rapier_accuracy", &mut unavailable);
    let multibody_acc = ok_or_note(
        acc.rapier_multibody,
        "rapier_multibody_accuracy",
        &mut unavailable,
    );

    progress("MuJoCo: mj_inverse, mj_step (RK4, implicitfast), replay accuracy");
    let mj = mujoco.run(&exact_trace, cfg)?;

    let h = cfg.harness();
    progress("model evaluation (M, C, G, J)");
    let model = RobotModel::new(robot, Variant::Exact);
    let (x0, _) = holding(&Scenario::default(), robot)?;
    let model_eval = h.time(
        || Ok(ModelData::new()),
        |d, _| {
            evaluate(&model, d, black_box(&x0.x), black_box(&x0.xd));
            black_box(d.mass[(0, 0)] + d.coriolis[0] + d.gravity[0] + d.jac[(1, 1)]);
            Ok(())
        },
        Batch::Auto(usize::MAX),
    )?;

    progress("plant periods (analytic, rapier)");
    let analytic = time_plant(&h, PlantKind::Analytic, false, None, robot)?
        .map_err(|e| run_err("analytic plant", e))?;
    let analytic_imperfect = time_plant(&h, PlantKind::Analytic, true, None, robot)?
        .map_err(|e| run_err("analytic plant", e))?;
    let rapier = ok_or_note(
        time_plant(&h, PlantKind::Rapier, false, None, robot)?,
        "rapier_period_us",
        &mut unavailable,
    );
    let rapier_imperfect = ok_or_note(
        time_plant(&h, PlantKind::Rapier, true, None, robot)?,
        "rapier_period_imperfect_us",
        &mut unavailable,
    );
    let rapier_multibody = ok_or_note(
        time_plant(
            &h,
            PlantKind::Rapier,
            false,
            Some(&RapierSettings::multibody()),
            robot,
        )?,
        "rapier_multibody_period_us",
        &mut unavailable,
    );

    progress("controller steps (CTC, GA-CTC)");
    let ctc = time_controller(&h, ControllerKind::Ctc, robot, cfg)?
        .map_err(|e| run_err("ctc controller", e))?;
    let ga = ok_or_note(
        time_controller(&h, ControllerKind::GaCtc, robot, cfg)?,
        "ga_ctc_period_us",
        &mut unavailable,
    );

    let tuning = ok_or_note(
        time_tuning_event(robot, cfg)?,
        "ga_tuning_event_us",
        &mut unavailable,
    );

    progress("whole closed-loop runs");
    let mut runs = Vec::new();
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        for controller in [ControllerKind::Ctc, ControllerKind::GaCtc] {
            let r = time_run(plant, controller, robot, cfg);
            if let Some(e) = &r.unavailable {
                unavailable.insert(
                    format!("run_{}_{}", r.plant, r.controller.replace('-', "_")),
                    e.clone(),
                );
            }
            runs.push(r);
        }
    }

    let timings: BTreeMap<String, Option<Timing>> = [
        ("model_eval", Some(model_eval)),
        ("analytic_period", Some(analytic)),
        ("analytic_period_imperfect", Some(analytic_imperfect)),
        ("rapier_period", rapier),
        ("rapier_period_imperfect", rapier_imperfect),
        ("rapier_multibody_period", rapier_multibody),
        ("ctc_step", Some(ctc)),
        ("ga_ctc_period", ga),
        ("mj_inverse", Some(mj.mj_inverse)),
        ("mj_step_rk4", Some(mj.mj_step_rk4)),
        ("mj_step_implicitfast", Some(mj.mj_step_implicitfast)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let accuracy: BTreeMap<String, Option<Accuracy>> = [
        ("analytic_rk4", Some(acc.analytic.clone())),
        ("rapier", rapier_acc.clone()),
        ("rapier_multibody", multibody_acc),
        ("mj_rk4", Some(mj.accuracy_rk4.clone())),
        ("mj_implicitfast", Some(mj.accuracy_implicitfast.clone())),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();

    let mut report = BenchReport {
        model_eval_us: model_eval.wall_us,
        mj_inverse_us: mj.mj_inverse.wall_us,
        analytic_period_us: analytic.wall_us,
        mj_step_rk4_us: mj.mj_step_rk4.wall_us,
        mj_step_implicitfast_us: mj.mj_step_implicitfast.wall_us,
        rapier_period_us: rapier.map(|t| t.wall_us),
        ctc_step_us: ctc.wall_us,
        ga_ctc_period_us: ga.map(|t| t.wall_us),
        ga_tuning_event_us: tuning.map(|t| t.wall_us),
        model_eval_cpu_us: model_eval.cpu_us,
        mj_inverse_cpu_us: mj.mj_inverse.cpu_us,
        analytic_period_cpu_us: analytic.cpu_us,
        mj_step_rk4_cpu_us: mj.mj_step_rk4.cpu_us,
        mj_step_implicitfast_cpu_us: mj.mj_step_implicitfast.cpu_us,
        rapier_period_cpu_us: rapier.map(|t| t.cpu_us),
        ctc_step_cpu_us: ctc.cpu_us,
        ga_ctc_period_cpu_us: ga.map(|t| t.cpu_us),
        ga_tuning_event_cpu_us: tuning.map(|t| t.cpu_us),
        analytic_rk4_max_error: acc.analytic.max_x,
        rapier_max_error: rapier_acc.as_ref().map(|a| a.max_x),
        mj_rk4_max_error: mj.accuracy_rk4.max_x,
        mj_implicitfast_max_error: mj.accuracy_implicitfast.max_x,
        timings,
        accuracy,
        ga_tuning_event: tuning,
        runs,
        unavailable,
        targets: Vec::new(),
        mujoco: mj,
        machine: Machine {
            cpu_model: cpu_model(),
            cpus: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            load_start: machine_start,
            load_end: load_average(),
        },
        config: *cfg,
        elapsed_s: 0.0,
    };
    report.elapsed_s = start.elapsed().as_secs_f64();
    report.targets = targets(&report);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn harness_honours_the_batch_and_measures_time() {
        let h = Harness {
            warmup: Duration::from_millis(1),
            batch: Duration::from_millis(1),
            samples: 3,
        };
        let work = |acc: &mut f64, i: usize| {
            *acc += black_box((i as f64).sqrt());
            Ok(())
        };
        let fixed = h.time(|| Ok(0.0), work, Batch::Fixed(7)).unwrap();
        assert_eq!((fixed.calls_per_sample, fixed.samples), (7, 3));
        let auto = h.time(|| Ok(0.0), work, Batch::Auto(50)).unwrap();
        assert!(auto.calls_per_sample >= 1 && auto.calls_per_sample <= 50);
        assert!(fixed.wall_us > 0.0 && auto.wall_us > 0.0);
    }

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
        // The rapier plant is an independent formulation: within issue 3's open-loop bound.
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
