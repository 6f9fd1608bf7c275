//! The whole bench: starts the MuJoCo server, measures every group of rows, and assembles the
//! [`BenchReport`].

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use super::accuracy::{twin_accuracy, Accuracy};
use super::config::{run_err, BenchConfig, BenchError, Unavailable};
use super::controllers::{time_controller, time_tuning_event, TuningEvent};
use super::estimator::time_estimator_update;
use super::harness::Timing;
use super::identify::time_identify;
use super::model::compare_model_eval;
use super::mujoco::{MjCall, MujocoResult, MujocoServer, MujocoSide};
use super::pairs::Comparison;
use super::pin::pin_to_current_cpu;
use super::plant_periods::{compare_plant, time_plant, PlantRow};
use super::report::*;
use super::runs::{time_run, RunTiming};
use super::targets::targets;
use crate::plant::rapier::RapierSettings;
use crate::robot::RobotParams;
use crate::run::scenario::{ControllerKind, PlantKind};

type UnavailableRows = BTreeMap<String, String>;
type AccuracyMap = BTreeMap<String, Option<Accuracy>>;

/// Ok(v) as Some(v); an Err as None, with its reason noted under `key`.
fn ok_or_note<T>(
    r: Result<T, Unavailable>,
    key: &str,
    unavailable: &mut UnavailableRows,
) -> Option<T> {
    r.map_err(|e| unavailable.insert(key.to_string(), e.to_string()))
        .ok()
}

/// The accuracy of every plant setting, the twin's and MuJoCo's (the latter replaying the exact
/// trace written into `workdir`).
fn measure_accuracy(
    robot: &RobotParams,
    workdir: &Path,
    server: &mut MujocoServer,
    unavailable: &mut UnavailableRows,
) -> Result<(AccuracyMap, Accuracy, Accuracy), BenchError> {
    let exact_trace = workdir.join("exact.csv");
    let twin = twin_accuracy(robot, &exact_trace)?;
    let (rk4, implicitfast) = server.accuracy(&exact_trace)?;
    let map = [
        ("analytic_rk4", Some(twin.analytic)),
        (
            "rapier",
            ok_or_note(twin.rapier, "rapier_accuracy", unavailable),
        ),
        (
            "rapier_multibody",
            ok_or_note(
                twin.rapier_multibody,
                "rapier_multibody_accuracy",
                unavailable,
            ),
        ),
        ("mj_rk4", Some(rk4.clone())),
        ("mj_implicitfast", Some(implicitfast.clone())),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    Ok((map, rk4, implicitfast))
}

/// The rows timed against MuJoCo, each in interleaved pairs.
fn measure_compared(
    robot: &RobotParams,
    cfg: &BenchConfig,
    server: &mut MujocoServer,
    unavailable: &mut UnavailableRows,
) -> Result<BTreeMap<String, Option<Comparison>>, BenchError> {
    let multibody = RapierSettings::multibody();
    let row = |kind, rapier| PlantRow {
        kind,
        imperfect: false,
        rapier,
    };
    let mut out = BTreeMap::new();
    out.insert(
        MODEL_VS_INVERSE.to_string(),
        Some(compare_model_eval(robot, cfg, server)?),
    );
    for (key, r, call) in [
        (
            ANALYTIC_VS_RK4,
            row(PlantKind::Analytic, None),
            MjCall::StepRk4,
        ),
        (
            ANALYTIC_VS_IMPLICITFAST,
            row(PlantKind::Analytic, None),
            MjCall::StepImplicitfast,
        ),
        (
            RAPIER_VS_IMPLICITFAST,
            row(PlantKind::Rapier, None),
            MjCall::StepImplicitfast,
        ),
        (
            MULTIBODY_VS_IMPLICITFAST,
            row(PlantKind::Rapier, Some(&multibody)),
            MjCall::StepImplicitfast,
        ),
    ] {
        let c = compare_plant(cfg, server, r, call, robot)?;
        if r.kind == PlantKind::Analytic {
            if let Err(e) = &c {
                return Err(run_err("analytic plant", e));
            }
        }
        out.insert(key.to_string(), ok_or_note(c, key, unavailable));
    }
    Ok(out)
}

/// The twin's rows without a MuJoCo counterpart.
struct OwnRows {
    analytic_imperfect: Timing,
    rapier_imperfect: Option<Timing>,
    ctc: Timing,
    ga: Option<Timing>,
    tuning: Option<TuningEvent>,
    estimator: Timing,
    identify: Timing,
}

fn measure_own(
    robot: &RobotParams,
    cfg: &BenchConfig,
    unavailable: &mut UnavailableRows,
) -> Result<OwnRows, BenchError> {
    let imperfect = |kind| PlantRow {
        kind,
        imperfect: true,
        rapier: None,
    };
    let analytic_imperfect = time_plant(cfg, imperfect(PlantKind::Analytic), robot)?
        .map_err(|e| run_err("analytic plant", e))?;
    let rapier_imperfect = ok_or_note(
        time_plant(cfg, imperfect(PlantKind::Rapier), robot)?,
        "rapier_period_imperfect_us",
        unavailable,
    );
    let ctc = time_controller(ControllerKind::Ctc, robot, cfg)?
        .map_err(|e| run_err("ctc controller", e))?;
    let ga = ok_or_note(
        time_controller(ControllerKind::GaCtc, robot, cfg)?,
        "ga_ctc_period_us",
        unavailable,
    );
    let tuning = ok_or_note(
        time_tuning_event(robot, cfg)?,
        "ga_tuning_event_us",
        unavailable,
    );
    let estimator = time_estimator_update(robot, cfg)?;
    let identify = time_identify(robot, cfg)?;
    Ok(OwnRows {
        analytic_imperfect,
        rapier_imperfect,
        ctc,
        ga,
        tuning,
        estimator,
        identify,
    })
}

fn measure_runs(
    robot: &RobotParams,
    cfg: &BenchConfig,
    server: &mut MujocoServer,
    unavailable: &mut UnavailableRows,
) -> Result<Vec<RunTiming>, BenchError> {
    let mut runs = Vec::new();
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        for controller in [ControllerKind::Ctc, ControllerKind::GaCtc] {
            let r = time_run(plant, controller, robot, cfg, server)?;
            if let Some(e) = &r.unavailable {
                let key = format!("run_{}_{}", r.plant, r.controller.replace('-', "_"));
                unavailable.insert(key, e.clone());
            }
            runs.push(r);
        }
    }
    Ok(runs)
}

/// The `timings` map: both sides of the compared rows (MuJoCo's from the first row it appears
/// in) and the twin's own rows.
fn timings_map(
    comparisons: &BTreeMap<String, Option<Comparison>>,
    own: &OwnRows,
) -> BTreeMap<String, Option<Timing>> {
    let side = |key: &str, mujoco: bool| {
        comparisons
            .get(key)
            .and_then(|c| c.as_ref())
            .map(|c| if mujoco { c.mujoco } else { c.twin })
    };
    [
        ("model_eval", side(MODEL_VS_INVERSE, false)),
        ("analytic_period", side(ANALYTIC_VS_RK4, false)),
        ("analytic_period_imperfect", Some(own.analytic_imperfect)),
        ("rapier_period", side(RAPIER_VS_IMPLICITFAST, false)),
        ("rapier_period_imperfect", own.rapier_imperfect),
        (
            "rapier_multibody_period",
            side(MULTIBODY_VS_IMPLICITFAST, false),
        ),
        ("ctc_step", Some(own.ctc)),
        ("ga_ctc_period", own.ga),
        ("estimator_update", Some(own.estimator)),
        ("identify", Some(own.identify)),
        ("mj_inverse", side(MODEL_VS_INVERSE, true)),
        ("mj_step_rk4", side(ANALYTIC_VS_RK4, true)),
        ("mj_step_implicitfast", side(ANALYTIC_VS_IMPLICITFAST, true)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Everything measured, before the flat keys are derived.
struct Measured {
    accuracy: AccuracyMap,
    comparisons: BTreeMap<String, Option<Comparison>>,
    own: OwnRows,
    runs: Vec<RunTiming>,
    unavailable: UnavailableRows,
    mujoco: MujocoResult,
}

fn assemble(m: Measured, machine: Machine, cfg: &BenchConfig) -> BenchReport {
    let timings = timings_map(&m.comparisons, &m.own);
    let t = |k: &str| timings.get(k).copied().flatten();
    let need = |k: &str| t(k).expect("the analytic rows are always measured");
    let err = |k: &str| m.accuracy.get(k).cloned().flatten().map(|a| a.max_x);
    let tuning = m.own.tuning;
    BenchReport {
        model_eval_us: need("model_eval").wall_us,
        mj_inverse_us: need("mj_inverse").wall_us,
        analytic_period_us: need("analytic_period").wall_us,
        mj_step_rk4_us: need("mj_step_rk4").wall_us,
        mj_step_implicitfast_us: need("mj_step_implicitfast").wall_us,
        rapier_period_us: t("rapier_period").map(|t| t.wall_us),
        ctc_step_us: m.own.ctc.wall_us,
        estimator_update_us: m.own.estimator.wall_us,
        identify_ms: 1e-3 * m.own.identify.wall_us,
        ga_ctc_period_us: m.own.ga.map(|t| t.wall_us),
        ga_tuning_event_us: tuning.map(|t| t.wall_us),
        model_eval_cpu_us: need("model_eval").cpu_us,
        mj_inverse_cpu_us: need("mj_inverse").cpu_us,
        analytic_period_cpu_us: need("analytic_period").cpu_us,
        mj_step_rk4_cpu_us: need("mj_step_rk4").cpu_us,
        mj_step_implicitfast_cpu_us: need("mj_step_implicitfast").cpu_us,
        rapier_period_cpu_us: t("rapier_period").map(|t| t.cpu_us),
        ctc_step_cpu_us: m.own.ctc.cpu_us,
        estimator_update_cpu_us: m.own.estimator.cpu_us,
        identify_cpu_ms: 1e-3 * m.own.identify.cpu_us,
        ga_ctc_period_cpu_us: m.own.ga.map(|t| t.cpu_us),
        ga_tuning_event_cpu_us: tuning.map(|t| t.cpu_us),
        analytic_rk4_max_error: err("analytic_rk4").unwrap_or(f64::NAN),
        rapier_max_error: err("rapier"),
        mj_rk4_max_error: m.mujoco.accuracy_rk4.max_x,
        mj_implicitfast_max_error: m.mujoco.accuracy_implicitfast.max_x,
        comparisons: m.comparisons,
        timings,
        accuracy: m.accuracy,
        ga_tuning_event: tuning,
        runs: m.runs,
        unavailable: m.unavailable,
        targets: Vec::new(),
        mujoco: m.mujoco,
        machine,
        config: *cfg,
        elapsed_s: 0.0,
    }
}

/// MuJoCo's version, its rollout figures (for reference) and its accuracy.
fn mujoco_result(
    server: &mut MujocoServer,
    cfg: &BenchConfig,
    accuracy_rk4: Accuracy,
    accuracy_implicitfast: Accuracy,
) -> MujocoResult {
    let (calls, samples) = if cfg.quick { (100, 1) } else { (2000, 5) };
    MujocoResult {
        version: server.version.clone(),
        rollout_rk4_wall_us: server.rollout_wall_us(MjCall::StepRk4, calls, samples),
        rollout_implicitfast_wall_us: server.rollout_wall_us(
            MjCall::StepImplicitfast,
            calls,
            samples,
        ),
        accuracy_rk4,
        accuracy_implicitfast,
    }
}

/// Runs the whole bench: accuracy, the rows compared with MuJoCo, the twin's own rows, whole
/// runs, targets. `workdir` receives the exact trace.
pub fn run(
    robot: &RobotParams,
    cfg: &BenchConfig,
    mujoco: &MujocoSide,
    workdir: &Path,
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, BenchError> {
    let start = Instant::now();
    let mut machine = Machine::start();
    let mut unavailable = UnavailableRows::new();
    progress("MuJoCo: starting its server (model, C loop)");
    let mut server = MujocoServer::start(mujoco)?;
    // Both sides on one CPU, or neither pinned (dropping the guard restores this thread).
    let pinned = pin_to_current_cpu().filter(|p| server.pin(p.cpu));
    machine.pinned_cpu = pinned.as_ref().map(|p| p.cpu);
    progress("accuracy: exact solution, analytic and rapier plants, MuJoCo's replay");
    let (accuracy, acc_rk4, acc_implicitfast) =
        measure_accuracy(robot, workdir, &mut server, &mut unavailable)?;
    progress("model evaluation and plant periods, interleaved with MuJoCo");
    let comparisons = measure_compared(robot, cfg, &mut server, &mut unavailable)?;
    progress("plant periods with friction + disturbance; controller steps (CTC, GA-CTC)");
    let own = measure_own(robot, cfg, &mut unavailable)?;
    progress("whole closed-loop runs, interleaved with mj_step");
    let runs = measure_runs(robot, cfg, &mut server, &mut unavailable)?;
    let measured = Measured {
        accuracy,
        comparisons,
        own,
        runs,
        unavailable,
        mujoco: mujoco_result(&mut server, cfg, acc_rk4, acc_implicitfast),
    };
    drop(pinned);
    let mut report = assemble(measured, machine.end(), cfg);
    report.elapsed_s = start.elapsed().as_secs_f64();
    report.targets = targets(&report);
    Ok(report)
}
