//! `upsps-twin bench`: the twin's speed beside MuJoCo's, measured in one invocation on one
//! machine, with the accuracy of every timed plant setting beside its speed.
//!
//! The twin is timed in-process ([`Harness`]: warm-up, batches sized to a target duration), in
//! wall-clock and in this thread's CPU time (ratios and targets use CPU time, which counts no
//! waiting for a core). MuJoCo runs in `validation/bench_mujoco.py`, a server kept alive with
//! the model loaded (a C loop against the wheel's libmujoco, no Python per call), and each row
//! compared with MuJoCo alternates a twin batch and a MuJoCo batch: the ratio is taken per pair
//! and reported as the median with its spread, so that it does not move with the machine's
//! load. Method, figures and the commands that regenerate them: docs/performance.md.
//!
//! The modules, each using only those above it:
//!
//! | module | holds |
//! |---|---|
//! | `config` | [`BenchConfig`] (how long and how often), [`BenchError`] |
//! | `pin` | the bench's thread and the MuJoCo server on one CPU |
//! | `harness` | [`Harness`], [`Sampler`]: warmed-up batches, wall and CPU time, [`Timing`] |
//! | `pairs` | [`interleave`], [`PairRatio`] (median and spread of per-pair ratios), [`Comparison`] |
//! | `accuracy` | the open-loop accuracy of the twin's plants against the exact solution |
//! | `mujoco` | [`MujocoServer`]: the MuJoCo server process, its samples and accuracy |
//! | `model` | the model row (vs `mj_inverse`) and the [`holding`] state |
//! | `plant_periods` | the plant-period rows (vs `mj_step`) |
//! | `controllers` | the CTC and GA-CTC rows, the GA tuning event |
//! | `estimator` | the online estimator's update |
//! | `identify` | one identification of 20 s at 1 kHz |
//! | `runs` | the whole closed-loop runs (vs as many `mj_step`) |
//! | `report` | [`BenchReport`] (the JSON), [`Machine`], [`Target`] |
//! | `targets`, `table` | the targets met or not; the printed table |
//! | `suite` | [`run`]: every group in turn, assembled into the report |

mod accuracy;
mod config;
mod controllers;
mod estimator;
mod harness;
mod identify;
mod model;
mod mujoco;
mod pairs;
mod pin;
mod plant_periods;
mod report;
mod runs;
mod suite;
mod table;
mod targets;

pub use accuracy::{
    twin_accuracy, Accuracy, TwinAccuracy, ACCURACY_HORIZON, ACCURACY_SCENARIO_TOML, EXACT_SUBSTEPS,
};
pub use config::{BenchConfig, BenchError};
pub use controllers::{time_controller, time_tuning_event, TuningEvent};
pub use estimator::{
    estimator_replay, time_estimator_update, warmed_estimator, Measurements, ESTIMATOR_SCENARIO,
    WARMUP_PERIODS,
};
pub use harness::{median, thread_cpu_seconds, Batch, Harness, Sample, Sampler, Timing};
pub use identify::time_identify;
pub use model::{compare_model_eval, holding};
pub use mujoco::{MjCall, MujocoResult, MujocoServer, MujocoSide};
pub use pairs::{interleave, Comparison, PairRatio, Pairs};
pub use plant_periods::{compare_plant, time_plant, PlantRow};
pub use report::*;
pub use runs::{time_run, RunTiming};
pub use suite::run;
pub use table::{format_table, format_targets};
pub use targets::targets;
