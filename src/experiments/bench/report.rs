//! Everything one `bench` invocation measured ([`BenchReport`], the `--json` output), and the
//! machine it ran on.

use std::collections::BTreeMap;

use serde::Serialize;

use super::accuracy::Accuracy;
use super::config::BenchConfig;
use super::controllers::TuningEvent;
use super::harness::Timing;
use super::mujoco::MujocoResult;
use super::pairs::{Comparison, PairRatio};
use super::runs::RunTiming;

/// Keys of [`BenchReport::comparisons`]: the rows timed against MuJoCo in interleaved pairs.
pub const MODEL_VS_INVERSE: &str = "model_eval_vs_mj_inverse";
pub const ANALYTIC_VS_RK4: &str = "analytic_period_vs_mj_step_rk4";
pub const ANALYTIC_VS_IMPLICITFAST: &str = "analytic_period_vs_mj_step_implicitfast";
pub const RAPIER_VS_IMPLICITFAST: &str = "rapier_period_vs_mj_step_implicitfast";
pub const MULTIBODY_VS_IMPLICITFAST: &str = "rapier_multibody_period_vs_mj_step_implicitfast";

/// The machine and its load.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cpu_model: String,
    pub cpus: usize,
    /// 1-minute load average at the start and the end of the bench.
    pub load_start: Option<f64>,
    pub load_end: Option<f64>,
    /// The CPU the bench's thread and the MuJoCo server were pinned to (None: not pinned).
    pub pinned_cpu: Option<usize>,
}

impl Machine {
    /// This machine, with the load at the start (the end is filled in by [`Machine::end`]).
    pub fn start() -> Self {
        Self {
            cpu_model: cpu_model(),
            cpus: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            load_start: load_average(),
            load_end: None,
            pinned_cpu: None,
        }
    }

    pub fn end(mut self) -> Self {
        self.load_end = load_average();
        self
    }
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

/// A speed target and whether this run meets it.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    /// What the target is about: "analytic model", "rapier plant", "GA-CTC", "vs MuJoCo".
    pub area: String,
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
    /// One update of the online estimator (docs/online.md).
    pub estimator_update_us: f64,
    /// One identification of 20 s at 1 kHz, default options (docs/identification.md; ms).
    pub identify_ms: f64,
    pub ga_ctc_period_us: Option<f64>,
    pub ga_tuning_event_us: Option<f64>,
    pub model_eval_cpu_us: f64,
    pub mj_inverse_cpu_us: f64,
    pub analytic_period_cpu_us: f64,
    pub mj_step_rk4_cpu_us: f64,
    pub mj_step_implicitfast_cpu_us: f64,
    pub rapier_period_cpu_us: Option<f64>,
    pub ctc_step_cpu_us: f64,
    pub estimator_update_cpu_us: f64,
    pub identify_cpu_ms: f64,
    pub ga_ctc_period_cpu_us: Option<f64>,
    pub ga_tuning_event_cpu_us: Option<f64>,
    /// Max |x - x_exact| over 0.5 s (largest axis) per plant setting.
    pub analytic_rk4_max_error: f64,
    pub rapier_max_error: Option<f64>,
    pub mj_rk4_max_error: f64,
    pub mj_implicitfast_max_error: f64,
    /// The rows timed against MuJoCo in interleaved pairs: both timings and the median and
    /// spread of the per-pair ratios (keys: the `*_VS_*` constants).
    pub comparisons: BTreeMap<String, Option<Comparison>>,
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

impl BenchReport {
    pub fn comparison(&self, key: &str) -> Option<&Comparison> {
        self.comparisons.get(key).and_then(|c| c.as_ref())
    }

    /// The CPU-time pair ratio of a compared row.
    pub fn ratio_cpu(&self, key: &str) -> Option<PairRatio> {
        self.comparison(key).map(|c| c.ratio_cpu)
    }

    pub fn timing(&self, key: &str) -> Option<&Timing> {
        self.timings.get(key).and_then(|t| t.as_ref())
    }

    pub fn run_of(&self, plant: &str, controller: &str) -> Option<&RunTiming> {
        self.runs
            .iter()
            .find(|x| x.plant == plant && x.controller == controller)
    }
}
