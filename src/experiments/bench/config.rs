//! How long and how often the bench measures, and its error type.

use serde::Serialize;

use crate::run::build::BuildError;
use crate::run::recorder::RecordError;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{what}: {msg}")]
    Run { what: String, msg: String },
    #[error("MuJoCo side (`{cmd}`): {msg}")]
    Mujoco { cmd: String, msg: String },
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Why a row of the bench has no figure (noted in the report, not an error of the bench): its
/// plant or controller cannot be built here, or its run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum Unavailable {
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The run's own failure message (its summary's `error`).
    #[error("run failed: {message}")]
    RunFailed { message: String },
}

/// A [`BenchError::Run`] for `what`.
pub fn run_err(what: &str, e: impl std::fmt::Display) -> BenchError {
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
    /// Timed batches per figure (per side, interleaved, where the figure is compared with
    /// MuJoCo); the median is reported.
    pub samples: usize,
    /// Untimed calls before the first batch, for at least this long (each side).
    pub warmup_s: f64,
    /// Target duration of one batch (its call count follows from the warm-up).
    pub batch_s: f64,
    /// Repeats of each whole closed-loop run (after one untimed run), each paired with as many
    /// MuJoCo steps.
    pub runs: usize,
    /// Simulated duration of the whole closed-loop runs (s).
    pub run_duration_s: f64,
}

impl BenchConfig {
    pub fn new(quick: bool) -> Self {
        if quick {
            Self {
                quick,
                samples: 5,
                warmup_s: 0.01,
                batch_s: 0.002,
                runs: 1,
                run_duration_s: 0.5,
            }
        } else {
            Self {
                quick,
                samples: 31,
                warmup_s: 0.3,
                batch_s: 0.02,
                runs: 5,
                run_duration_s: 10.0,
            }
        }
    }
}
