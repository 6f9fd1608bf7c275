//! The paper's Section 4 comparison: traditional CTC (Table III gains) against GA-CTC on the
//! scenario's trajectory, initial error and disturbance, on one plant or both.
//!
//! "After convergence" means t >= [`CONVERGED_AFTER`] (1 s), as in [`crate::run::metrics`]; the
//! settle time is the time after which |e| stays under [`SETTLE_BOUND`] (1e-4) to the end.

use crate::identify::report_file::{ReportFile, ReportFileError};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::control::ctc::FrictionCompensation;
use crate::experiments::plot::{axis_figure, Curve, PlotError, CTC_COLOR, GA_COLOR, ORACLE_COLOR};
use crate::plant::{PlantBuildError, PlantError};
use crate::record::series::{SeriesRecorder, SeriesSample};
use crate::record::{McapRecorder, RunInfo};
use crate::robot::names::AXIS_NAMES;
use crate::robot::RobotParams;
use crate::run::build::{build_controller, build_oracle, run_scenario_controlled, BuildError};
use crate::run::estimator::settings::ModelSource;
use crate::run::metrics::{CONVERGED_AFTER, SETTLE_BOUND};
use crate::run::outcome::Summary;
use crate::run::recorder::Tee;
use crate::run::recorder::{RecordError, Recorder};
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};

/// Which plants `compare` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantChoice {
    Analytic,
    Rapier,
    Both,
}

impl PlantChoice {
    pub fn plants(self) -> &'static [PlantKind] {
        match self {
            PlantChoice::Analytic => &[PlantKind::Analytic],
            PlantChoice::Rapier => &[PlantKind::Rapier],
            PlantChoice::Both => &[PlantKind::Analytic, PlantKind::Rapier],
        }
    }
}

/// One row of the comparison table (the JSON schema of `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub plant: String,
    /// The contender: `ctc` or `ga-ctc`, or `ctc-nominal` and `ctc-identified`; `oracle`.
    pub controller: String,
    pub axis: String,
    /// RMS of e over the whole run (m or rad).
    pub rms_error: f64,
    /// max |e| for t >= 1 s; null for a run shorter than 1 s.
    pub max_abs_error_after_1s: Option<f64>,
    /// Time after which |e| stays under 1e-4 (s); null if it never does.
    pub settle_time_1e4: Option<f64>,
    /// Standard deviation of e for t >= 1 s (the error fluctuation); null for a run shorter
    /// than 1 s.
    pub std_after_1s: Option<f64>,
    /// Peak |tau_i| over all limbs and the whole run (N): one figure per run, on each axis row.
    pub max_abs_tau: f64,
    pub kp_min: f64,
    pub kp_max: f64,
    pub kd_min: f64,
    pub kd_max: f64,
}

/// One finished run: its summary and trace.
#[derive(Debug, Clone)]
pub struct CompareRun {
    pub plant: PlantKind,
    pub controller: ControllerKind,
    /// The contender's label ([`Contender::label`]).
    pub label: String,
    pub summary: Summary,
    pub trace: Vec<SeriesSample>,
    /// The run's MCAP, when the recorder wrote one.
    pub mcap: Option<PathBuf>,
}

/// Everything `compare` produced.
#[derive(Debug, Clone, Default)]
pub struct CompareReport {
    pub rows: Vec<CompareRow>,
    pub runs: Vec<CompareRun>,
    /// Plants that could not be run, and runs that stopped early, one line each.
    pub notes: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("plant `{plant}` is not available: {error}")]
    PlantUnavailable {
        plant: &'static str,
        error: Box<PlantBuildError>,
    },
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// The per-run MCAP recorder (`<out>/<plant>-<controller>.mcap`).
pub fn mcap_recorder(
    path: &Path,
    scenario: &Scenario,
    robot: &RobotParams,
) -> Result<Box<dyn Recorder>, RecordError> {
    Ok(Box::new(McapRecorder::create(
        path,
        RunInfo::new(scenario, robot),
    )?))
}

/// The two controllers of the comparison, in table order.
pub const CONTROLLERS: [ControllerKind; 2] = [ControllerKind::Ctc, ControllerKind::GaCtc];

/// One side of a comparison: a label (the rows' `controller`, the MCAP's and the figures' name)
/// and the scenario it runs (its plant kind is set per plant).
#[derive(Debug, Clone)]
pub struct Contender {
    pub label: String,
    pub scenario: Scenario,
    /// Where its controller comes from.
    pub controller: ControllerSource,
}

/// How a contender's controller is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerSource {
    /// The scenario's `[controller]` (`run::build::build_controller`), the online model's
    /// included (`[controller] model = "online"`).
    Scenario,
    /// CTC on the plant's true model, switching with its events (`run::build::build_oracle`).
    Oracle,
}

/// The oracle contender (`oracle`): CTC with the scenario's gains on the plant's true
/// parameters (mismatch applied, each event's payload from its step on, the limb friction
/// compensated). Appended to the others by `compare --oracle`.
pub fn oracle(scenario: &Scenario) -> Contender {
    let mut s = scenario.clone();
    s.controller.kind = ControllerKind::Ctc;
    s.controller.robot = None;
    s.controller.friction_compensation = None;
    Contender {
        label: "oracle".into(),
        scenario: s,
        controller: ControllerSource::Oracle,
    }
}

/// The paper's comparison: CTC and GA-CTC on the scenario.
pub fn ctc_vs_ga(scenario: &Scenario) -> Vec<Contender> {
    CONTROLLERS
        .iter()
        .map(|&c| {
            let mut s = scenario.clone();
            s.controller.kind = c;
            Contender {
                label: c.as_str().into(),
                scenario: s,
                controller: ControllerSource::Scenario,
            }
        })
        .collect()
}

/// Model-based control with the nominal model against the identified one: CTC on the run's
/// robot without friction compensation (`ctc-nominal`), and CTC on `identified` (a robot file)
/// with `friction` compensated (`ctc-identified`). Everything else is the scenario's.
pub fn nominal_vs_identified(
    scenario: &Scenario,
    identified: &Path,
    friction: Option<FrictionCompensation>,
) -> Vec<Contender> {
    let mut nominal = scenario.clone();
    nominal.controller.kind = ControllerKind::Ctc;
    nominal.controller.robot = None;
    nominal.controller.friction_compensation = None;
    let mut ident = nominal.clone();
    ident.controller.robot = Some(identified.to_path_buf());
    ident.controller.friction_compensation = friction;
    scenario_pair(("ctc-nominal", nominal), ("ctc-identified", ident))
}

/// Two contenders whose controllers are their scenarios'.
fn scenario_pair(a: (&str, Scenario), b: (&str, Scenario)) -> Vec<Contender> {
    [a, b]
        .into_iter()
        .map(|(label, scenario)| Contender {
            label: label.into(),
            scenario,
            controller: ControllerSource::Scenario,
        })
        .collect()
}

/// CTC on the nominal model against CTC on the online model (`ctc-nominal`, `ctc-online`):
/// the second with `[controller] model = "online"` and the scenario's `[estimator]` (the
/// default one when it has none); both estimate, so both record the estimate (docs/online.md).
pub fn nominal_vs_online(scenario: &Scenario) -> Vec<Contender> {
    let mut nominal = scenario.clone();
    nominal.controller.kind = ControllerKind::Ctc;
    nominal.controller.model = ModelSource::Robot;
    nominal.estimator.get_or_insert_with(Default::default);
    let mut online = nominal.clone();
    online.controller.model = ModelSource::Online;
    scenario_pair(("ctc-nominal", nominal), ("ctc-online", online))
}

/// The limb friction of an identification report (`upsps-twin identify --json`): its
/// `limb_coulomb_n` and `limb_viscous_ns_per_m`, four values each, as a feedforward. `origin`
/// names the file in the one-line error.
pub fn friction_of_report(
    text: &str,
    origin: &str,
) -> Result<FrictionCompensation, ReportFileError> {
    let report = ReportFile::parse(text, origin)?;
    Ok(FrictionCompensation {
        coulomb: report.four("limb_coulomb_n")?,
        viscous: report.four("limb_viscous_ns_per_m")?,
        ..Default::default()
    })
}

/// Runs CTC and GA-CTC on each plant of `plants`. A plant that cannot be built is skipped with
/// a note when others remain, and is an error when it is the only one asked for.
pub fn run_compare(
    scenario: &Scenario,
    robot: &RobotParams,
    plants: &[PlantKind],
    out_dir: &Path,
) -> Result<CompareReport, CompareError> {
    run_contenders(&ctc_vs_ga(scenario), robot, plants, out_dir)
}

/// Runs every contender on each plant of `plants` (as [`run_compare`]).
pub fn run_contenders(
    contenders: &[Contender],
    robot: &RobotParams,
    plants: &[PlantKind],
    out_dir: &Path,
) -> Result<CompareReport, CompareError> {
    let mut report = CompareReport::default();
    for &plant in plants {
        for contender in contenders {
            let mut s = contender.scenario.clone();
            s.plant.kind = plant;
            let label = contender.label.as_str();
            let mcap = out_dir.join(format!("{}-{label}.mcap", plant.as_str()));
            let mut writer = mcap_recorder(&mcap, &s, robot)?;
            let mut trace = SeriesRecorder::with_capacity(s.steps() / s.record.decimation + 2);
            let mut tee = Tee(&mut trace, writer.as_mut());
            let built = match contender.controller {
                ControllerSource::Scenario => build_controller(&s, robot),
                ControllerSource::Oracle => Ok(build_oracle(&s, robot)),
            };
            let ran = built.and_then(|c| run_scenario_controlled(&s, robot, robot, c, &mut tee));
            let result = match ran {
                Ok(r) => r,
                Err(BuildError::Plant(PlantError::Build(error))) => {
                    if plants.len() == 1 {
                        return Err(CompareError::PlantUnavailable {
                            plant: plant.as_str(),
                            error,
                        });
                    }
                    report.notes.push(format!(
                        "{} plant not run: it is not available ({error}); no rows for it",
                        plant.as_str()
                    ));
                    break;
                }
                Err(e) => return Err(e.into()),
            };
            if let Some(e) = result.error() {
                report.notes.push(format!(
                    "{} / {label} stopped early at {:.3} s: {e}; its rows cover the part that ran",
                    plant.as_str(),
                    result.simulated_time
                ));
            }
            report.rows.extend(rows_of(&result, plant, label));
            report.runs.push(CompareRun {
                plant,
                controller: s.controller.kind,
                label: label.to_string(),
                summary: result,
                trace: trace.samples,
                mcap: mcap.exists().then_some(mcap),
            });
        }
    }
    Ok(report)
}

/// The four table rows of one run.
pub fn rows_of(s: &Summary, plant: PlantKind, label: &str) -> Vec<CompareRow> {
    (0..4)
        .map(|i| {
            let a = s.axes.get(i);
            CompareRow {
                plant: plant.as_str().into(),
                controller: label.into(),
                axis: AXIS_NAMES[i].into(),
                rms_error: a.rms_error,
                max_abs_error_after_1s: a.max_abs_error_after_1s,
                settle_time_1e4: a.settle_time_1e4,
                std_after_1s: a.std_after_1s,
                max_abs_tau: s.max_abs_tau,
                kp_min: a.kp_min,
                kp_max: a.kp_max,
                kd_min: a.kd_min,
                kd_max: a.kd_max,
            }
        })
        .collect()
}

/// A figure in `{:.3e}` form, or `n/a` when the run gave none.
fn sci_or_na(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".into(), |v| format!("{v:.3e}"))
}

fn settle_text(t: Option<f64>) -> String {
    t.map(|t| format!("{t:.3} s"))
        .unwrap_or_else(|| "never".into())
}

/// The table as Markdown, one block per plant, with the definitions and the notes.
pub fn markdown(report: &CompareReport) -> String {
    let mut out = format!(
        "Errors in m (z) and rad (phi_x, phi_y, phi_z). \"After convergence\": t >= {CONVERGED_AFTER} s. \
         Settle: the time after which |e| stays under {SETTLE_BOUND:e}. \
         Peak |tau|: largest actuator force of the run (N).\n"
    );
    let mut plants: Vec<&str> = report.rows.iter().map(|r| r.plant.as_str()).collect();
    plants.dedup();
    for plant in plants {
        out += &format!(
            "\n### {plant} plant\n\n\
             | controller | axis | RMS e | max abs e (t >= 1 s) | settle < 1e-4 | std e (t >= 1 s) | peak abs tau (N) | Kp range | Kd range |\n\
             |---|---|---|---|---|---|---|---|---|\n"
        );
        for r in report.rows.iter().filter(|r| r.plant == plant) {
            out += &format!(
                "| {} | {} | {:.3e} | {} | {} | {} | {:.1} | {:.0} .. {:.0} | {:.1} .. {:.1} |\n",
                r.controller,
                r.axis,
                r.rms_error,
                sci_or_na(r.max_abs_error_after_1s),
                settle_text(r.settle_time_1e4),
                sci_or_na(r.std_after_1s),
                r.max_abs_tau,
                r.kp_min,
                r.kp_max,
                r.kd_min,
                r.kd_max
            );
        }
    }
    for n in &report.notes {
        out += &format!("\nNote: {n}\n");
    }
    out
}

/// The table as plain text for the terminal.
pub fn text_table(report: &CompareReport) -> String {
    let mut out = format!(
        "{:<9} {:<14} {:<6} {:>10} {:>12} {:>10} {:>10} {:>10} {:>15} {:>13}\n",
        "plant",
        "ctrl",
        "axis",
        "rms e",
        "max|e|>=1s",
        "settle",
        "std>=1s",
        "peak|tau|",
        "Kp",
        "Kd"
    );
    for r in &report.rows {
        out += &format!(
            "{:<9} {:<14} {:<6} {:>10.3e} {:>12} {:>10} {:>10} {:>10.1} {:>15} {:>13}\n",
            r.plant,
            r.controller,
            r.axis,
            r.rms_error,
            sci_or_na(r.max_abs_error_after_1s),
            settle_text(r.settle_time_1e4),
            sci_or_na(r.std_after_1s),
            r.max_abs_tau,
            format!("{:.0}..{:.0}", r.kp_min, r.kp_max),
            format!("{:.0}..{:.0}", r.kd_min, r.kd_max),
        );
    }
    for n in &report.notes {
        out += &format!("note: {n}\n");
    }
    out
}

/// The rows as pretty JSON (a list), newline-terminated.
pub fn json(report: &CompareReport) -> String {
    serde_json::to_string_pretty(&report.rows).expect("rows serialise") + "\n"
}

/// Writes the per-axis figures of every plant that ran (`<plant>_<axis>.png/.svg`), the
/// contenders' curves in their order (the first in the CTC colour, the second in the GA's, the
/// third in the oracle's).
pub fn write_plots(report: &CompareReport, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    let mut plants: Vec<PlantKind> = report.runs.iter().map(|r| r.plant).collect();
    plants.dedup();
    for plant in plants {
        let runs: Vec<&CompareRun> = report.runs.iter().filter(|r| r.plant == plant).collect();
        let curves: Vec<Curve> = runs
            .iter()
            .zip([CTC_COLOR, GA_COLOR, ORACLE_COLOR].into_iter().cycle())
            .map(|(r, color)| Curve {
                label: display_label(&r.label),
                color,
                samples: &r.trace,
            })
            .collect();
        let names: Vec<&str> = curves.iter().map(|c| c.label).collect();
        for (axis, name) in AXIS_NAMES.iter().enumerate() {
            let title = format!("{name}: {}, {} plant", names.join(" vs "), plant.as_str());
            let base = out_dir.join(format!("{}_{name}", plant.as_str()));
            written.extend(axis_figure(&base, &title, axis, &curves)?);
        }
    }
    Ok(written)
}

/// The name a contender has on a figure.
fn display_label(label: &str) -> &str {
    match label {
        "ctc" => "CTC",
        "ga-ctc" => "GA-CTC",
        "ctc-nominal" => "CTC, nominal model",
        "ctc-identified" => "CTC, identified model",
        "oracle" => "CTC, true model (oracle)",
        "ctc-online" => "CTC, online model",
        other => other,
    }
}
