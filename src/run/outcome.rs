//! How a run ended, stated once: [`Outcome`] (completed, or failed with a kind and a message)
//! inside the run's [`Summary`], the JSON that `simulate --summary` writes and studies tabulate.

use serde::{Deserialize, Serialize};

use crate::plant::PlantError;
use crate::robot::names::AXIS_NAMES;
use crate::robot::ModelError;
use crate::run::estimator::sample::EstimateSample;
use crate::run::metrics::AxesMetrics;

/// Why a run stopped early, for study tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    Diverged,
    StrokeLimit,
    ClosureError,
    SingularPose,
    Other,
}

impl FailureKind {
    pub fn of_model(e: &ModelError) -> Self {
        match e {
            ModelError::NonFinite { .. } | ModelError::MassMatrixNotPd => FailureKind::Diverged,
            ModelError::StrokeLimit { .. } => FailureKind::StrokeLimit,
            ModelError::Singular { .. }
            | ModelError::SingularJacobian
            | ModelError::UJointSingular { .. } => FailureKind::SingularPose,
            ModelError::FkNoConvergence { .. } => FailureKind::Other,
        }
    }

    pub fn of_plant(e: &PlantError) -> Self {
        match e {
            PlantError::Model(m) => Self::of_model(m),
            PlantError::Closure { .. } => FailureKind::ClosureError,
            PlantError::Diverged { .. } => FailureKind::Diverged,
            PlantError::Build(_) => FailureKind::Other,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            FailureKind::Diverged => "diverged",
            FailureKind::StrokeLimit => "stroke_limit",
            FailureKind::ClosureError => "closure_error",
            FailureKind::SingularPose => "singular_pose",
            FailureKind::Other => "other",
        }
    }
}

/// How a run ended. In JSON it reads as the three fields `completed`, `error` and `failure`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "OutcomeFields", try_from = "OutcomeFields")]
pub enum Outcome {
    Completed,
    Failed { kind: FailureKind, message: String },
}

impl Outcome {
    pub fn failed(kind: FailureKind, message: impl Into<String>) -> Self {
        Outcome::Failed {
            kind,
            message: message.into(),
        }
    }
}

/// The JSON form of [`Outcome`].
#[derive(Serialize, Deserialize)]
struct OutcomeFields {
    completed: bool,
    error: Option<String>,
    failure: Option<FailureKind>,
}

impl From<Outcome> for OutcomeFields {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Completed => Self {
                completed: true,
                error: None,
                failure: None,
            },
            Outcome::Failed { kind, message } => Self {
                completed: false,
                error: Some(message),
                failure: Some(kind),
            },
        }
    }
}

/// A summary whose `completed` and `error` disagree.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutcomeFieldsError {
    #[error("`completed` is true but `error` is set")]
    CompletedWithError,
    #[error("`completed` is false but `error` is missing")]
    FailedWithoutError,
}

impl TryFrom<OutcomeFields> for Outcome {
    type Error = OutcomeFieldsError;
    fn try_from(f: OutcomeFields) -> Result<Self, OutcomeFieldsError> {
        match (f.completed, f.error) {
            (true, None) => Ok(Outcome::Completed),
            (false, Some(message)) => Ok(Outcome::Failed {
                kind: f.failure.unwrap_or(FailureKind::Other),
                message,
            }),
            (true, Some(_)) => Err(OutcomeFieldsError::CompletedWithError),
            (false, None) => Err(OutcomeFieldsError::FailedWithoutError),
        }
    }
}

/// The summary of one run (`--summary summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub plant: String,
    pub controller: String,
    pub variant: String,
    pub seed: u64,
    /// Simulated time reached (s) and control periods run.
    pub simulated_time: f64,
    pub steps: usize,
    #[serde(flatten)]
    pub outcome: Outcome,
    #[serde(flatten)]
    pub axes: AxesMetrics,
    pub max_abs_tau: f64,
    pub max_jacobian_condition: f64,
    pub max_loop_closure_error: f64,
    /// The plant events of the scenario (`[[event]]`), in time order; absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventRecord>,
    /// The online estimator's final estimate, when the scenario has an `[estimator]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<EstimateSample>,
}

/// A plant event as a run's summary lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// The scenario's `time` (s).
    pub time: f64,
    /// The start of the control step at which it took effect (s; `plant::payload`, When).
    pub applied_at: f64,
    /// False when the run stopped before that step.
    pub applied: bool,
    pub payload_mass: f64,
    pub payload_position: [f64; 3],
    /// Seconds after `applied_at` from which the online mass estimate stayed within 2 % of the
    /// plant's until the next event (`run::closed_loop::MASS_SETTLED`); absent without an
    /// estimator, or when it never did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_settled_after: Option<f64>,
}

impl Summary {
    /// True when the run reached its duration.
    pub fn completed(&self) -> bool {
        self.outcome == Outcome::Completed
    }
    /// Why the run stopped early.
    pub fn error(&self) -> Option<&str> {
        match &self.outcome {
            Outcome::Completed => None,
            Outcome::Failed { message, .. } => Some(message),
        }
    }
    pub fn failure(&self) -> Option<FailureKind> {
        match &self.outcome {
            Outcome::Completed => None,
            Outcome::Failed { kind, .. } => Some(*kind),
        }
    }
}

/// The per-axis table `simulate` prints.
pub fn format_table(s: &Summary) -> String {
    let mut out = format!(
        "{:<7} {:>12} {:>14} {:>12} {:>13}\n",
        "axis", "rms |e|", "max |e| >1 s", "final |e|", "settle <1e-4"
    );
    for (i, name) in AXIS_NAMES.iter().enumerate() {
        let a = s.axes.get(i);
        let settle = a
            .settle_time_1e4
            .map(|t| format!("{t:.3} s"))
            .unwrap_or_else(|| "never".into());
        out += &format!(
            "{:<7} {:>12.3e} {:>14} {:>12.3e} {:>13}\n",
            name,
            a.rms_error,
            a.max_abs_error_after_1s
                .map_or_else(|| "n/a".into(), |v| format!("{v:.3e}")),
            a.final_abs_error,
            settle
        );
    }
    out += &format!(
        "peak |tau| = {:.3} N, max cond(J) = {:.3e}",
        s.max_abs_tau, s.max_jacobian_condition
    );
    if s.max_loop_closure_error > 0.0 {
        out += &format!(
            ", max loop-closure error = {:.3e} m",
            s.max_loop_closure_error
        );
    }
    out += "\n";
    for e in &s.events {
        let [x, y, z] = e.payload_position;
        out += &format!(
            "event at t = {:.3} s: payload {:.3} kg at [{x:.3}, {y:.3}, {z:.3}] m{}{}\n",
            e.applied_at,
            e.payload_mass,
            if e.applied { "" } else { " (not reached)" },
            e.mass_settled_after.map_or_else(String::new, |t| format!(
                "; online mass within 2 % after {t:.3} s"
            ))
        );
    }
    if let Some(e) = &s.estimate {
        let mm = |v: &[f64; 3]| v.map(|c| format!("{:.2}", c * 1e3)).join(", ");
        out += &format!(
            "online estimate: platform mass {:.4} +- {:.4} kg, centre of mass [{}] +- [{}] mm, \
             {}\n",
            e.mass,
            e.mass_std,
            mm(&e.com),
            mm(&e.com_std),
            e.started_at.filter(|_| e.handed_on).map_or_else(
                || "not handed on".into(),
                |t| format!("handed on from t = {t:.3} s")
            )
        );
        if let Some(t) = e.last_change_at {
            out.pop();
            out += &format!(
                "; {} payload change(s) found, the last at t = {t:.3} s\n",
                e.changes
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcome_round_trips_through_its_three_json_fields() {
        for o in [
            Outcome::Completed,
            Outcome::failed(FailureKind::StrokeLimit, "leg 1 past its stroke"),
        ] {
            let json = serde_json::to_value(&o).unwrap();
            assert_eq!(json["completed"], o == Outcome::Completed);
            assert_eq!(serde_json::from_value::<Outcome>(json).unwrap(), o);
        }
        let bad = serde_json::json!({"completed": true, "error": "x", "failure": null});
        assert!(serde_json::from_value::<Outcome>(bad).is_err());
    }
}
