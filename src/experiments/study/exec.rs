//! Running a study: worker threads claiming run indices in order, resumable (one atomically
//! written row file per run, the run's commit point), shardable (run index mod N), locked
//! against a second process, with progress. No run list is held: memory does not grow with
//! the study's size.
//!
//! Output directory layout (docs/studies.md):
//! - `study.lock`: the lock (holder's pid); `study.json`: fingerprint and shard;
//!   `resolved/`: the study, base scenario, robot and report files as read.
//! - `runs/<run_id>.json`: one finished run's row; `runs/<run_id>.mcap`: its recording.
//! - `results.csv`: every finished row of this directory, in expansion order.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use super::budget::{free_disk_bytes, Budget};
use super::expand::{run_id, RunSetup, RunSpec};
use super::files::{io_err, write_atomic, ShardError, StudyError};
use super::lock::StudyLock;
use super::progress::Progress;
use super::resolved::{refuse_foreign, DirMeta, Fingerprint};
use super::spec::Study;
use super::table::{read_row, RunRow, TableWriter};
use crate::config::memory::available_memory_bytes;
use crate::run::build::run_scenario_with;

/// Most worker threads (`--jobs`).
pub const MAX_JOBS: usize = 256;

/// Slice I of N of the expansion: the runs whose index is I mod N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(s: &str) -> Result<Self, ShardError> {
        let text = || s.to_string();
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::Form { text: text() })?;
        let (i, n): (u64, u64) = (
            i.trim()
                .parse()
                .map_err(|_| ShardError::Index { text: text() })?,
            n.trim()
                .parse()
                .map_err(|_| ShardError::Count { text: text() })?,
        );
        if n == 0 || i >= n {
            return Err(ShardError::Range { index: i, count: n });
        }
        Ok(Self { index: i, count: n })
    }

    /// From the batch system: Slurm array (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX`, with the count in `UPSPS_SHARD_COUNT`).
    /// An index without its count is refused: running everything in every task would repeat
    /// the whole study N times.
    pub fn from_env() -> Result<Option<Self>, ShardError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    pub fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, ShardError> {
        let get = |k: &str| get(k).filter(|v| !v.trim().is_empty());
        for (id, count) in [
            ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"),
            ("JOB_COMPLETION_INDEX", "UPSPS_SHARD_COUNT"),
        ] {
            match (get(id), get(count)) {
                (Some(i), Some(n)) => {
                    let num = |var: &'static str, v: &str| {
                        v.trim().parse::<u64>().map_err(|_| ShardError::Variable {
                            var,
                            value: v.to_string(),
                        })
                    };
                    let (i, n) = (num(id, &i)?, num(count, &n)?);
                    if n == 0 || i >= n {
                        return Err(ShardError::VariableRange {
                            index_var: id,
                            index: i,
                            count_var: count,
                            count: n,
                        });
                    }
                    return Ok(Some(Self { index: i, count: n }));
                }
                (Some(_), None) => {
                    return Err(ShardError::Unpaired {
                        set: id,
                        unset: count,
                    })
                }
                (None, Some(_)) => {
                    return Err(ShardError::Unpaired {
                        set: count,
                        unset: id,
                    })
                }
                (None, None) => {}
            }
        }
        Ok(None)
    }

    /// Runs of a study of `total` runs in this shard.
    pub fn len(&self, total: u64) -> u64 {
        total.saturating_sub(self.index).div_ceil(self.count)
    }

    pub fn is_empty(&self, total: u64) -> bool {
        self.len(total) == 0
    }

    /// The study index of this shard's k-th run.
    pub fn nth(&self, k: u64) -> u64 {
        k * self.count + self.index
    }

    pub fn label(&self) -> String {
        format!("{}/{}", self.index, self.count)
    }
}

/// Options of `study run`.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub out: PathBuf,
    /// Worker threads, [1, MAX_JOBS]; None: all cores.
    pub jobs: Option<usize>,
    pub shard: Shard,
    /// Accept a changed study for an existing directory (its old runs are discarded).
    pub force: bool,
    /// Write an MCAP per run, every n-th control period (None: no MCAP).
    pub mcap_decimation: Option<usize>,
    /// Stop after this many new runs (the rest resume later).
    pub max_runs: Option<u64>,
    pub progress: bool,
}

/// What a finished `study run` did.
#[derive(Debug)]
pub struct StudyOutcome {
    pub total_in_shard: u64,
    pub skipped: u64,
    pub ran: u64,
    pub failed_runs: u64,
    /// Rows in the table (fewer than the shard's runs after --max-runs).
    pub rows: u64,
    pub budget: Budget,
    pub table: PathBuf,
}

/// A factory for each run's recorder, given its MCAP path (None: no MCAP).
pub type RecorderFactory<'a> = dyn Fn(&RunSpec, &RunSetup, Option<&Path>) -> Box<dyn crate::run::recorder::Recorder>
    + Sync
    + 'a;

/// Prepares the locked output directory: new, the same study and shard (resume), or refused.
fn prepare_dir(study: &Study, opts: &StudyOptions) -> Result<(StudyLock, PathBuf), StudyError> {
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    let lock = StudyLock::acquire(out)?;
    let new = DirMeta {
        fingerprint: Fingerprint::of(&study.resolved),
        shard: opts.shard.label(),
    };
    let runs = out.join("runs");
    match DirMeta::read(out)? {
        Some(old) if old == new => {}
        Some(old) => {
            let why = old
                .fingerprint
                .difference(&new.fingerprint)
                .unwrap_or_else(|| format!("it holds shard {}, not {}", old.shard, new.shard));
            if !opts.force {
                return Err(StudyError::DifferentStudy {
                    dir: out.to_path_buf(),
                    why,
                });
            }
            for p in [runs.clone(), out.join("report")] {
                let _ = std::fs::remove_dir_all(p);
            }
            let _ = std::fs::remove_file(out.join("results.csv"));
        }
        None => refuse_foreign(out, "use an empty or new --out")?,
    }
    // Temporaries of a killed process (table, metadata): never read, dropped.
    for e in std::fs::read_dir(out)
        .map_err(|e| io_err(out, e))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.contains(".tmp-") || crate::config::outputs::is_temporary(&name) {
            let _ = std::fs::remove_file(e.path());
        }
    }
    std::fs::create_dir_all(&runs).map_err(|e| io_err(&runs, e))?;
    study.resolved.write(out)?;
    new.write(out)?;
    Ok((lock, runs))
}

/// Drops partial files of an interrupted study (temporaries, MCAPs without their row) and
/// damaged row files (with a warning; the run is redone). Returns (valid rows, highest index).
fn scan_runs(study: &Study, runs: &Path) -> Result<(u64, Option<u64>), StudyError> {
    let (mut valid, mut max) = (0u64, None::<u64>);
    for entry in std::fs::read_dir(runs)
        .map_err(|e| io_err(runs, e))?
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        if name.contains(".tmp-") || crate::config::outputs::is_temporary(&name) {
            let _ = std::fs::remove_file(&path);
        } else if let Some(id) = name.strip_suffix(".mcap") {
            if !runs.join(format!("{id}.json")).exists() {
                let _ = std::fs::remove_file(&path);
            }
        } else if let Some(id) = name.strip_suffix(".json") {
            let row = std::fs::read(&path)
                .map_err(|e| e.to_string())
                .and_then(|b| serde_json::from_slice::<RunRow>(&b).map_err(|e| e.to_string()));
            match row {
                Ok(r) if r.index < study.run_count() && run_id(study, r.index) == id => {
                    valid += 1;
                    max = max.max(Some(r.index));
                }
                other => {
                    let why = other
                        .err()
                        .unwrap_or_else(|| "not a row of this study".into());
                    eprintln!(
                        "warning: {} is damaged ({}); redoing run {id}",
                        path.display(),
                        why.lines().next().unwrap_or("")
                    );
                    let _ = std::fs::remove_file(&path);
                    let _ = std::fs::remove_file(runs.join(format!("{id}.mcap")));
                }
            }
        }
    }
    Ok((valid, max))
}

/// Runs one run into its files: the MCAP through a temporary renamed into place, then the
/// row, written last and atomically: the run's commit point.
fn execute(
    run: &RunSpec,
    runs: &Path,
    opts: &StudyOptions,
    recorder: &RecorderFactory,
) -> Result<RunRow, StudyError> {
    let row = match &run.setup {
        Err(e) => RunRow::new(run, None, Some(e.to_string())),
        Ok(setup) => {
            let mcap = runs.join(format!("{}.mcap", run.run_id));
            let tmp = runs.join(format!("{}.mcap.tmp-{}", run.run_id, std::process::id()));
            let mut scenario = setup.scenario.clone();
            if let Some(d) = opts.mcap_decimation {
                scenario.record.decimation = d;
            }
            let mut rec = recorder(run, setup, opts.mcap_decimation.map(|_| tmp.as_path()));
            let result = run_scenario_with(
                &scenario,
                &setup.controller_robot,
                &setup.plant_robot,
                rec.as_mut(),
            );
            drop(rec);
            let row = match result {
                Ok(summary) => RunRow::new(run, Some(summary), None),
                Err(e) => RunRow::new(run, None, Some(e.to_string())),
            };
            if row.summary.is_some() && tmp.exists() {
                std::fs::rename(&tmp, &mcap).map_err(|e| io_err(&mcap, e))?;
            } else {
                let _ = std::fs::remove_file(&tmp);
            }
            row
        }
    };
    let json = serde_json::to_vec_pretty(&row).expect("a row serialises");
    write_atomic(&runs.join(format!("{}.json", run.run_id)), &json)?;
    Ok(row)
}

/// Runs (or resumes) the study's slice `opts.shard` into `opts.out`.
pub fn run_study(
    study: &Study,
    opts: &StudyOptions,
    recorder: &RecorderFactory,
) -> Result<StudyOutcome, StudyError> {
    let jobs = match opts.jobs {
        Some(n) if !(1..=MAX_JOBS).contains(&n) => {
            return Err(StudyError::Jobs {
                jobs: n,
                max: MAX_JOBS,
            })
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let total = opts.shard.len(study.run_count());
    let planned = opts.max_runs.map_or(total, |m| m.min(total));
    let budget = Budget::estimate(study, planned, opts.mcap_decimation, jobs);
    budget.check(free_disk_bytes(&opts.out), available_memory_bytes())?;
    let (_lock, runs) = prepare_dir(study, opts)?;
    if opts.progress {
        eprintln!(
            "study `{}`: {} runs ({} samples x {} plants x {} controllers), shard {}; estimate {:.1} MB of output for {} runs, {:.0} MB of memory with {jobs} workers",
            study.file.name,
            study.run_count(),
            study.sample_count(),
            study.file.plants.len(),
            study.file.controllers.len(),
            opts.shard.label(),
            budget.output_bytes as f64 / 1e6,
            budget.runs,
            budget.memory_bytes as f64 / 1e6
        );
    }
    let (valid, scan_max) = scan_runs(study, &runs)?;
    if opts.progress && valid > 0 {
        eprintln!("resuming: {valid} of {total} runs already done");
    }
    let todo = total.saturating_sub(valid);
    let progress = Progress::new(opts.progress, opts.max_runs.map_or(todo, |m| m.min(todo)));
    let pool = Pool {
        study,
        opts,
        recorder,
        runs: &runs,
        total,
        jobs,
    };
    let done = pool.run(&progress, scan_max.map_or(0, |m| m + 1));
    progress.finish();
    let done = done?;
    let table = opts.out.join("results.csv");
    let (rows, failed_runs) = write_table(study, opts, &runs, &table, done.end)?;
    Ok(StudyOutcome {
        total_in_shard: total,
        skipped: done.skipped,
        ran: done.ran,
        failed_runs,
        rows,
        budget,
        table,
    })
}

/// The worker threads of one `study run`: each claims the next index of the shard in order.
struct Pool<'a> {
    study: &'a Study,
    opts: &'a StudyOptions,
    recorder: &'a RecorderFactory<'a>,
    runs: &'a Path,
    total: u64,
    jobs: usize,
}

/// What the workers did: runs made, runs found done, and one past the highest index done.
struct Done {
    ran: u64,
    skipped: u64,
    end: u64,
}

impl Pool<'_> {
    /// Runs the shard's missing runs (at most `--max-runs`), stopping at the first error.
    fn run(&self, progress: &Progress, end: u64) -> Result<Done, StudyError> {
        let (study, opts) = (self.study, self.opts);
        let next = AtomicU64::new(0);
        let (claimed, ran, skipped) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
        let max_index = AtomicU64::new(end);
        let stop = AtomicBool::new(false);
        let error: Mutex<Option<StudyError>> = Mutex::new(None);
        let worker = || {
            while !stop.load(Ordering::Relaxed) {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= self.total {
                    break;
                }
                let index = opts.shard.nth(k);
                let id = run_id(study, index);
                if self.runs.join(format!("{id}.json")).exists() {
                    skipped.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
                if opts
                    .max_runs
                    .is_some_and(|m| claimed.fetch_add(1, Ordering::Relaxed) >= m)
                {
                    break;
                }
                match execute(&study.run(index), self.runs, opts, self.recorder) {
                    Ok(_) => {
                        ran.fetch_add(1, Ordering::Relaxed);
                        max_index.fetch_max(index + 1, Ordering::Relaxed);
                        progress.inc();
                    }
                    Err(e) => {
                        stop.store(true, Ordering::Relaxed);
                        error.lock().expect("not poisoned").get_or_insert(e);
                    }
                }
            }
        };
        std::thread::scope(|s| {
            for _ in 0..self.jobs {
                s.spawn(worker);
            }
        });
        if let Some(e) = error.into_inner().expect("not poisoned") {
            return Err(e);
        }
        Ok(Done {
            ran: ran.into_inner(),
            skipped: skipped.into_inner(),
            end: max_index.into_inner(),
        })
    }
}

/// The table, streaming: every row of the shard up to index `end` (exclusive); the rows
/// written and how many of them are failed runs.
fn write_table(
    study: &Study,
    opts: &StudyOptions,
    runs: &Path,
    table: &Path,
    end: u64,
) -> Result<(u64, u64), StudyError> {
    let mut w = TableWriter::create(table, &study.factor_keys())?;
    let mut failed_rows = 0;
    for k in 0..opts.shard.len(end) {
        let index = opts.shard.nth(k);
        let id = run_id(study, index);
        match read_row(runs, &id, index) {
            Ok(Some(row)) => {
                failed_rows += u64::from(!row.completed());
                w.push(&row)?;
            }
            Ok(None) => {}
            Err(e) => return Err(io_err(&runs.join(format!("{id}.json")), e)),
        }
    }
    Ok((w.finish()?, failed_rows))
}
