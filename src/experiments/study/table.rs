//! The results table: one row per run (run id, factor values, per-axis metrics, failure), as
//! CSV with round-trip float formatting so that equal runs give equal bytes; and the merge of
//! shard outputs.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::files::{io_err, sha256_hex, write_atomic, StudyError};
use super::spec::{RunSpec, Study};
use crate::robot::names::AXIS_NAMES;
use crate::run::outcome::Summary;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub run_id: String,
    pub index: usize,
    pub sample: usize,
    pub plant: String,
    pub controller: String,
    pub seed: u64,
    pub factors: Vec<f64>,
    pub summary: Summary,
}

impl RunRow {
    pub fn new(run: &RunSpec, _study: &Study, summary: Summary) -> Self {
        Self {
            run_id: run.run_id.clone(),
            index: run.index,
            sample: run.sample,
            plant: run.plant.as_str().into(),
            controller: run.controller.as_str().into(),
            seed: run.scenario.seed,
            factors: run.factor_values.clone(),
            summary,
        }
    }

    /// The named metric columns and their values (None: empty cell).
    pub fn metrics(&self) -> Vec<(String, Option<f64>)> {
        let mut out = Vec::new();
        for (i, axis) in AXIS_NAMES.iter().enumerate() {
            let a = self.summary.axes.get(i);
            out.push((format!("{axis}_rms_error"), Some(a.rms_error)));
            out.push((
                format!("{axis}_max_abs_error_after_1s"),
                a.max_abs_error_after_1s,
            ));
            out.push((format!("{axis}_final_abs_error"), Some(a.final_abs_error)));
            out.push((format!("{axis}_settle_time_1e4"), a.settle_time_1e4));
            out.push((format!("{axis}_std_after_1s"), Some(a.std_after_1s)));
        }
        out.push(("max_abs_tau".into(), Some(self.summary.max_abs_tau)));
        out.push((
            "max_jacobian_condition".into(),
            Some(self.summary.max_jacobian_condition),
        ));
        out.push((
            "max_loop_closure_error".into(),
            Some(self.summary.max_loop_closure_error),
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

/// Writes the table atomically: a reader never sees a half-written file.
pub fn write_table(path: &Path, factor_keys: &[String], rows: &[RunRow]) -> Result<(), StudyError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let metric_names: Vec<String> = match rows.first() {
        Some(r) => r.metrics().into_iter().map(|(n, _)| n).collect(),
        None => Vec::new(),
    };
    let mut header = vec![
        "run_id".to_string(),
        "sample".into(),
        "plant".into(),
        "controller".into(),
        "seed".into(),
    ];
    header.extend(factor_keys.iter().cloned());
    header.extend(metric_names);
    header.extend(["completed".to_string(), "failure".into(), "error".into()]);
    w.write_record(&header).map_err(|e| io_err(path, e))?;
    for r in rows {
        let mut rec = vec![
            r.run_id.clone(),
            r.sample.to_string(),
            r.plant.clone(),
            r.controller.clone(),
            r.seed.to_string(),
        ];
        rec.extend(r.factors.iter().map(|v| cell(Some(*v))));
        rec.extend(r.metrics().into_iter().map(|(_, v)| cell(v)));
        rec.push(r.summary.completed().to_string());
        rec.push(
            r.summary
                .failure()
                .map(|f| f.as_str().to_string())
                .unwrap_or_default(),
        );
        rec.push(r.summary.error().map(String::from).unwrap_or_default());
        w.write_record(&rec).map_err(|e| io_err(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| io_err(path, e))?;
    write_atomic(path, &bytes)
}

/// Reads the rows of the given run ids that exist in `runs_dir`, in the given order.
pub fn read_rows<'a>(
    runs_dir: &Path,
    ids: impl Iterator<Item = &'a str>,
) -> Result<Vec<RunRow>, StudyError> {
    let mut rows = Vec::new();
    for id in ids {
        let p = runs_dir.join(format!("{id}.json"));
        if let Ok(text) = std::fs::read(&p) {
            rows.push(serde_json::from_slice(&text).map_err(|e| io_err(&p, e))?);
        }
    }
    Ok(rows)
}

/// All rows of a study directory, in expansion order.
pub fn read_dir_rows(dir: &Path) -> Result<Vec<RunRow>, StudyError> {
    let runs = dir.join("runs");
    let mut rows: Vec<RunRow> = Vec::new();
    for entry in std::fs::read_dir(&runs)
        .map_err(|e| io_err(&runs, e))?
        .flatten()
    {
        let p = entry.path();
        if p.extension().is_some_and(|e| e == "json") {
            let text = std::fs::read(&p).map_err(|e| io_err(&p, e))?;
            rows.push(serde_json::from_slice(&text).map_err(|e| io_err(&p, e))?);
        }
    }
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}

/// Joins shard outputs into one directory, refusing different studies, overlapping runs
/// and missing runs.
pub fn merge(dirs: &[&Path], out: &Path) -> Result<usize, StudyError> {
    let mut text: Option<(String, &Path)> = None;
    for d in dirs {
        let p = d.join("study.toml");
        let t = std::fs::read_to_string(&p).map_err(|e| io_err(&p, e))?;
        match &text {
            None => text = Some((t, d)),
            Some((t0, d0)) if *t0 != t => {
                return Err(StudyError::Refused(format!(
                    "{} and {} hold different studies; refusing to merge",
                    d0.display(),
                    d.display()
                )));
            }
            _ => {}
        }
    }
    let Some((text, first)) = text else {
        return Err(StudyError::Refused("no directories to merge".into()));
    };
    let study = Study::from_toml_str(
        &text,
        &first.join("study.toml").display().to_string(),
        first,
    )?;
    let expected = study.expand()?;
    let mut by_id: BTreeMap<String, (RunRow, &Path)> = BTreeMap::new();
    for d in dirs {
        for row in read_dir_rows(d)? {
            if let Some((_, other)) = by_id.get(&row.run_id) {
                return Err(StudyError::Refused(format!(
                    "run {} is in both {} and {}; shards overlap",
                    row.run_id,
                    other.display(),
                    d.display()
                )));
            }
            by_id.insert(row.run_id.clone(), (row, d));
        }
    }
    let missing: Vec<&str> = expected
        .iter()
        .map(|r| r.run_id.as_str())
        .filter(|id| !by_id.contains_key(*id))
        .collect();
    if !missing.is_empty() {
        return Err(StudyError::Refused(format!(
            "{} of {} runs are missing (first: {}); run the missing shards first",
            missing.len(),
            expected.len(),
            missing
                .iter()
                .take(3)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| io_err(&runs, e))?;
    write_atomic(&out.join("study.toml"), text.as_bytes())?;
    write_atomic(
        &out.join("study.sha256"),
        format!("{}\n", sha256_hex(&text)).as_bytes(),
    )?;
    let mut rows: Vec<RunRow> = by_id.into_values().map(|(r, _)| r).collect();
    rows.sort_by_key(|r| r.index);
    for r in &rows {
        write_atomic(
            &runs.join(format!("{}.json", r.run_id)),
            &serde_json::to_vec_pretty(r).expect("serialises"),
        )?;
    }
    write_table(&out.join("results.csv"), &study.factor_keys(), &rows)?;
    Ok(rows.len())
}
