//! The controller rows: a CTC step, a GA-CTC step amortised over a whole replayed run, and one
//! GA tuning event on its own. Controllers are timed on the measured states they saw in their
//! own closed loop, replayed into a fresh controller. MuJoCo has no counterpart.

use std::hint::black_box;
use std::time::Instant;

use serde::Serialize;

use super::config::{run_err, BenchConfig, BenchError, Unavailable};
use super::harness::{median, thread_cpu_seconds, Batch, Harness, Timing};
use crate::control::Controller;
use crate::record::series::{SeriesRecorder, SeriesSample};
use crate::robot::RobotParams;
use crate::run::build::{build_controller, run_scenario};
use crate::run::scenario::{ControllerKind, Scenario};

/// The control periods of a closed-loop run of `kind` on the analytic plant (default scenario),
/// without the final sample (which is not acted on); Ok(Err) when the controller does not build.
fn closed_loop_periods(
    kind: ControllerKind,
    robot: &RobotParams,
    duration: f64,
) -> Result<Result<Vec<SeriesSample>, Unavailable>, BenchError> {
    let mut s = Scenario::default();
    s.controller.kind = kind;
    s.duration = duration;
    if let Err(e) = build_controller(&s, robot) {
        return Ok(Err(e.into()));
    }
    let mut series = SeriesRecorder::with_capacity(s.steps() + 1);
    let r = run_scenario(&s, robot, &mut series).map_err(|e| run_err("closed-loop run", e))?;
    if let Some(e) = r.error() {
        return Err(run_err(&format!("{} closed-loop run", kind.as_str()), e));
    }
    series.samples.pop();
    Ok(Ok(series.samples))
}

fn scenario_of(kind: ControllerKind) -> Scenario {
    let mut s = Scenario::default();
    s.controller.kind = kind;
    s
}

/// One `compute` on a replayed period.
fn replay(c: &mut dyn Controller, p: &SeriesSample, what: &str) -> Result<(), BenchError> {
    black_box(c.compute(p.t, black_box(&p.reference()), black_box(&p.state())))
        .map(|_| ())
        .map_err(|e| run_err(what, e))
}

/// A stateless law per call over a batch of states; a tuning controller over the whole replayed
/// run from a fresh start, so that its time is amortised over its tuning events.
pub fn time_controller(
    kind: ControllerKind,
    robot: &RobotParams,
    cfg: &BenchConfig,
) -> Result<Result<Timing, Unavailable>, BenchError> {
    let seq = match closed_loop_periods(kind, robot, cfg.run_duration_s)? {
        Ok(v) => v,
        Err(e) => return Ok(Err(e)),
    };
    let s = scenario_of(kind);
    let what = format!("{} step", kind.as_str());
    let h = Harness::from_config(cfg);
    let (batch, harness) = match kind {
        ControllerKind::Ctc | ControllerKind::Feedforward => (Batch::Auto(seq.len()), h),
        ControllerKind::GaCtc => (
            Batch::Fixed(seq.len()),
            Harness {
                samples: cfg.runs,
                ..h
            },
        ),
    };
    let t = harness.time(
        || build_controller(&s, robot).map_err(|e| run_err(&what, e)),
        |c: &mut Box<dyn Controller>, i| replay(c.as_mut(), &seq[i % seq.len()], &what),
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

pub fn time_tuning_event(
    robot: &RobotParams,
    cfg: &BenchConfig,
) -> Result<Result<TuningEvent, Unavailable>, BenchError> {
    let seq = match closed_loop_periods(ControllerKind::GaCtc, robot, cfg.run_duration_s)? {
        Ok(v) => v,
        Err(e) => return Ok(Err(e)),
    };
    let s = scenario_of(ControllerKind::GaCtc);
    let period = s.controller.ga.tuning_period_steps.max(1);
    let mut c = build_controller(&s, robot).map_err(|e| run_err("ga-ctc", e))?;
    // (wall, cpu) of the calls that tune and of those that do not.
    let (mut tune, mut plain) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for (i, p) in seq.iter().enumerate() {
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        replay(c.as_mut(), p, "ga-ctc")?;
        let (w, cpu) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
        let into = if i % period == 0 {
            &mut tune
        } else {
            &mut plain
        };
        into.0.push(w * 1e6);
        into.1.push(cpu * 1e6);
    }
    let cpu_us = median(&mut tune.1) - median(&mut plain.1);
    let tuning_period_ms = period as f64 * s.control_period * 1e3;
    Ok(Ok(TuningEvent {
        wall_us: median(&mut tune.0) - median(&mut plain.0),
        cpu_us,
        events: tune.0.len(),
        tuning_period_ms,
        period_fraction_cpu: cpu_us * 1e-3 / tuning_period_ms,
    }))
}
