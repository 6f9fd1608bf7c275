//! The results table: one row per run (run id, factor values, per-axis metrics, failure), as
//! CSV with round-trip float formatting so that equal runs give equal bytes. Written
//! streaming, row by row, into a temporary file renamed at the end.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::expand::RunSpec;
use super::files::{io_err, StudyError};
use super::keys::FIXED_COLUMNS;
use crate::robot::names::AXIS_NAMES;
use crate::run::outcome::Summary;

/// The failure kind of a run whose drawn values are outside the allowed range (never run).
pub const INVALID: &str = "invalid";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRow {
    pub run_id: String,
    pub index: u64,
    pub sample: u64,
    pub plant: String,
    pub controller: String,
    pub seed: u64,
    pub factors: Vec<f64>,
    /// The run's summary; None when its values were invalid and it did not run.
    pub summary: Option<Summary>,
    /// Why the values were invalid.
    #[serde(default)]
    pub invalid: Option<String>,
}

impl RunRow {
    pub fn new(run: &RunSpec, summary: Option<Summary>, invalid: Option<String>) -> Self {
        Self {
            run_id: run.run_id.clone(),
            index: run.index,
            sample: run.sample,
            plant: run.plant.as_str().into(),
            controller: run.controller.as_str().into(),
            seed: run.seed,
            factors: run.factor_values.clone(),
            summary,
            invalid,
        }
    }

    pub fn completed(&self) -> bool {
        self.summary.as_ref().is_some_and(|s| s.completed())
    }

    /// The failure kind (`invalid` for values outside the allowed range).
    pub fn failure(&self) -> Option<&'static str> {
        match &self.summary {
            Some(s) => s.failure().map(|f| f.as_str()),
            None => Some(INVALID),
        }
    }

    pub fn error(&self) -> Option<&str> {
        match &self.summary {
            Some(s) => s.error(),
            None => self.invalid.as_deref().or(Some("invalid values")),
        }
    }

    /// Each axis's max |error| after 1 s (None: not run). Every read of the metric goes here.
    pub fn max_abs_error_after_1s(&self) -> Vec<Option<f64>> {
        (0..AXIS_NAMES.len())
            .map(|i| {
                self.summary
                    .as_ref()
                    .and_then(|s| s.axes.get(i).max_abs_error_after_1s)
            })
            .collect()
    }

    /// The named metric columns and their values (None: empty cell).
    pub fn metrics(&self) -> Vec<(String, Option<f64>)> {
        let s = self.summary.as_ref();
        let max_after = self.max_abs_error_after_1s();
        let mut out = Vec::new();
        for (i, axis) in AXIS_NAMES.iter().enumerate() {
            let a = s.map(|s| s.axes.get(i));
            out.push((format!("{axis}_rms_error"), a.map(|a| a.rms_error)));
            out.push((format!("{axis}_max_abs_error_after_1s"), max_after[i]));
            out.push((
                format!("{axis}_final_abs_error"),
                a.map(|a| a.final_abs_error),
            ));
            out.push((
                format!("{axis}_settle_time_1e4"),
                a.and_then(|a| a.settle_time_1e4),
            ));
            out.push((
                format!("{axis}_std_after_1s"),
                a.and_then(|a| a.std_after_1s),
            ));
        }
        out.push(("max_abs_tau".into(), s.map(|s| s.max_abs_tau)));
        out.push((
            "max_jacobian_condition".into(),
            s.map(|s| s.max_jacobian_condition),
        ));
        out.push((
            "max_loop_closure_error".into(),
            s.map(|s| s.max_loop_closure_error),
        ));
        out
    }
}

fn cell(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:?}"),
        Some(v) => format!("{v}"),
        None => String::new(),
    }
}

/// Metric column names (the same for every row).
fn metric_names() -> Vec<String> {
    let probe = RunRow {
        run_id: String::new(),
        index: 0,
        sample: 0,
        plant: String::new(),
        controller: String::new(),
        seed: 0,
        factors: Vec::new(),
        summary: None,
        invalid: None,
    };
    probe.metrics().into_iter().map(|(n, _)| n).collect()
}

/// Streams rows into `path` (a temporary file renamed by [`TableWriter::finish`]), so a
/// reader never sees a half-written table and memory does not grow with the row count.
pub struct TableWriter {
    w: csv::Writer<std::io::BufWriter<std::fs::File>>,
    tmp: std::path::PathBuf,
    path: std::path::PathBuf,
    pub rows: u64,
}

impl TableWriter {
    pub fn create(path: &Path, factor_keys: &[String]) -> Result<Self, StudyError> {
        let tmp = path.with_extension(format!("csv.tmp-{}", std::process::id()));
        let f = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(f));
        let mut header: Vec<String> = FIXED_COLUMNS[..5].iter().map(|s| s.to_string()).collect();
        header.extend(factor_keys.iter().cloned());
        header.extend(metric_names());
        header.extend(FIXED_COLUMNS[5..].iter().map(|s| s.to_string()));
        w.write_record(&header).map_err(|e| io_err(&tmp, e))?;
        Ok(Self {
            w,
            tmp,
            path: path.to_path_buf(),
            rows: 0,
        })
    }

    pub fn push(&mut self, r: &RunRow) -> Result<(), StudyError> {
        let mut rec = vec![
            r.run_id.clone(),
            r.sample.to_string(),
            r.plant.clone(),
            r.controller.clone(),
            r.seed.to_string(),
        ];
        rec.extend(r.factors.iter().map(|v| cell(Some(*v))));
        rec.extend(r.metrics().into_iter().map(|(_, v)| cell(v)));
        rec.push(r.completed().to_string());
        rec.push(r.failure().unwrap_or_default().to_string());
        rec.push(r.error().unwrap_or_default().to_string());
        self.rows += 1;
        self.w.write_record(&rec).map_err(|e| io_err(&self.tmp, e))
    }

    pub fn finish(self) -> Result<u64, StudyError> {
        let mut inner = self.w.into_inner().map_err(|e| io_err(&self.tmp, e))?;
        inner.flush().map_err(|e| io_err(&self.tmp, e))?;
        drop(inner);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| io_err(&self.path, e))?;
        Ok(self.rows)
    }
}

/// Why a run's row file cannot be used (the caller names the file).
#[derive(Debug, thiserror::Error)]
pub enum RowError {
    #[error("{0}")]
    Read(std::io::Error),
    #[error("{0}")]
    Json(serde_json::Error),
    #[error("holds run {found} (index {found_index}), not {run_id} (index {index})")]
    OtherRun {
        found: String,
        found_index: u64,
        run_id: String,
        index: u64,
    },
}

/// A run's row file: Ok(None) when absent, Err(why) when damaged.
pub fn read_row(runs_dir: &Path, run_id: &str, index: u64) -> Result<Option<RunRow>, RowError> {
    let p = runs_dir.join(format!("{run_id}.json"));
    let bytes = match std::fs::read(&p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(RowError::Read(e)),
    };
    let row: RunRow = serde_json::from_slice(&bytes).map_err(RowError::Json)?;
    if row.run_id != run_id || row.index != index {
        return Err(RowError::OtherRun {
            found: row.run_id,
            found_index: row.index,
            run_id: run_id.to_string(),
            index,
        });
    }
    Ok(Some(row))
}
