//! Running a study: parallel (rayon), resumable (one atomically written result file per run),
//! shardable (deterministic slices of the expansion), with progress.
//!
//! Output directory layout:
//! - `study.toml`: the study text; `study.sha256`: its hash (a changed study is refused).
//! - `runs/<run_id>.json`: one finished run's row; `runs/<run_id>.mcap`: its recording.
//! - `results.csv`: every finished row of this directory, in expansion order.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::files::{io_err, sha256_hex, write_atomic, StudyError};
use super::spec::{RunSpec, Study};
use super::table::{write_table, RunRow};
use crate::robot::RobotParams;
use crate::run::build::run_scenario;

/// Slice I of N of the expansion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or(format!("--shard `{s}`: expected I/N, e.g. 0/4"))?;
        let (i, n): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| format!("--shard `{s}`: I is not a whole number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("--shard `{s}`: N is not a whole number"))?,
        );
        if n == 0 || i >= n {
            return Err(format!("--shard {i}/{n}: need 0 <= I < N"));
        }
        Ok(Self { index: i, count: n })
    }

    /// From the batch system: Slurm array (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX`, with the count in `UPSPS_SHARD_COUNT`).
    pub fn from_env() -> Result<Option<Self>, String> {
        let get = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        let pair = match (get("SLURM_ARRAY_TASK_ID"), get("SLURM_ARRAY_TASK_COUNT")) {
            (Some(i), Some(n)) => Some((i, n, "SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT")),
            _ => match (get("JOB_COMPLETION_INDEX"), get("UPSPS_SHARD_COUNT")) {
                (Some(i), Some(n)) => Some((i, n, "JOB_COMPLETION_INDEX/UPSPS_SHARD_COUNT")),
                (Some(_), None) => return Err("JOB_COMPLETION_INDEX is set but UPSPS_SHARD_COUNT (the Job's completions) is not".into()),
                _ => None,
            },
        };
        match pair {
            None => Ok(None),
            Some((i, n, src)) => Self::parse(&format!("{i}/{n}"))
                .map(Some)
                .map_err(|e| format!("{src}: {e}")),
        }
    }

    pub fn contains(&self, run: &RunSpec) -> bool {
        run.index % self.count == self.index
    }
}

/// A bar on a terminal; elsewhere (CI logs) a line at every tenth of the runs.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    done: AtomicUsize,
    total: usize,
    start: std::time::Instant,
}

impl Progress {
    fn new(on: bool, total: usize) -> Self {
        use std::io::IsTerminal;
        let bar = (on && std::io::stderr().is_terminal()).then(|| {
            let pb = indicatif::ProgressBar::new(total as u64);
            pb.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}",
                )
                .expect("a valid template"),
            );
            pb
        });
        let total = if on { total } else { 0 };
        Self {
            bar,
            done: AtomicUsize::new(0),
            total,
            start: std::time::Instant::now(),
        }
    }

    fn inc(&self) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match &self.bar {
            Some(b) => b.inc(1),
            None if self.total > 0
                && (n * 10 / self.total != (n - 1) * 10 / self.total || n == self.total) =>
            {
                let rate = n as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                let eta = (self.total - n) as f64 / rate;
                eprintln!(
                    "study: {n}/{} runs done, {rate:.1} runs/s, ETA {eta:.0} s",
                    self.total
                );
            }
            None => {}
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Options of `study run`.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub out: PathBuf,
    pub jobs: Option<usize>,
    pub shard: Shard,
    /// Accept a changed study file for an existing directory (its old runs are discarded).
    pub force: bool,
    /// Write an MCAP per run, every n-th control period (None: no MCAP).
    pub mcap_decimation: Option<usize>,
    pub progress: bool,
}

/// What a finished `study run` did.
#[derive(Debug)]
pub struct StudyOutcome {
    pub total_in_shard: usize,
    pub skipped: usize,
    pub ran: usize,
    pub failed_runs: usize,
    pub table: PathBuf,
}

/// Prepares the output directory: new, the same study (resume), or refused.
fn prepare_dir(study: &Study, opts: &StudyOptions) -> Result<PathBuf, StudyError> {
    let runs = opts.out.join("runs");
    let hash_path = opts.out.join("study.sha256");
    let hash = sha256_hex(&study.text);
    if let Ok(old) = std::fs::read_to_string(&hash_path) {
        if old.trim() != hash {
            if !opts.force {
                return Err(StudyError::Refused(format!(
                    "{}: holds results of a different study file (sha256 {} != {}); use another --out, or --force to discard them",
                    opts.out.display(),
                    &old.trim()[..12.min(old.trim().len())],
                    &hash[..12]
                )));
            }
            let _ = std::fs::remove_dir_all(&runs);
        }
    }
    std::fs::create_dir_all(&runs).map_err(|e| io_err(&runs, e))?;
    write_atomic(&opts.out.join("study.toml"), study.text.as_bytes())?;
    write_atomic(&hash_path, format!("{hash}\n").as_bytes())?;
    // Partial runs of an interrupted study: their temporary files are dropped and they rerun.
    for entry in std::fs::read_dir(&runs)
        .map_err(|e| io_err(&runs, e))?
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.contains(".tmp-")
            || (name.ends_with(".mcap") && !runs.join(name.replace(".mcap", ".json")).exists())
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    Ok(runs)
}

/// A factory for each run's recorder, given its MCAP path (None: no MCAP).
pub type RecorderFactory<'a> =
    dyn Fn(&RunSpec, Option<&Path>) -> Box<dyn crate::run::recorder::Recorder> + Sync + 'a;

/// Runs (or resumes) the study's slice `opts.shard` into `opts.out`.
pub fn run_study(
    study: &Study,
    robot: &RobotParams,
    opts: &StudyOptions,
    recorder: &RecorderFactory,
) -> Result<StudyOutcome, StudyError> {
    let runs_dir = prepare_dir(study, opts)?;
    let all = study.expand()?;
    let mine: Vec<&RunSpec> = all.iter().filter(|r| opts.shard.contains(r)).collect();
    let pending: Vec<&RunSpec> = mine
        .iter()
        .copied()
        .filter(|r| !runs_dir.join(format!("{}.json", r.run_id)).exists())
        .collect();
    let skipped = mine.len() - pending.len();

    if opts.progress && skipped > 0 {
        eprintln!("resuming: {skipped} of {} runs already done", mine.len());
    }
    let progress = Progress::new(opts.progress, pending.len());
    let failed = AtomicUsize::new(0);
    let work = || -> Result<(), StudyError> {
        pending.par_iter().try_for_each(|run| {
            let mcap = opts
                .mcap_decimation
                .map(|_| runs_dir.join(format!("{}.mcap", run.run_id)));
            let mut scenario = run.scenario.clone();
            if let Some(d) = opts.mcap_decimation {
                scenario.record.decimation = d;
            }
            let mut rec = recorder(run, mcap.as_deref());
            let summary = match run_scenario(&scenario, robot, rec.as_mut()) {
                Ok(r) => r,
                Err(e) => return Err(StudyError::Refused(format!("run {}: {e}", run.run_id))),
            };
            if !summary.completed() {
                failed.fetch_add(1, Ordering::Relaxed);
            }
            let row = RunRow::new(run, study, summary);
            let json = serde_json::to_vec_pretty(&row).expect("a row serialises");
            // The row is the run's commit point: written last, atomically.
            write_atomic(&runs_dir.join(format!("{}.json", run.run_id)), &json)?;
            progress.inc();
            Ok(())
        })
    };
    match opts.jobs {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| StudyError::Refused(format!("--jobs {n}: {e}")))?
            .install(work)?,
        None => work()?,
    }
    progress.finish();

    let rows = super::table::read_rows(&runs_dir, mine.iter().map(|r| r.run_id.as_str()))?;
    let table = opts.out.join("results.csv");
    write_table(&table, &study.factor_keys(), &rows)?;
    Ok(StudyOutcome {
        total_in_shard: mine.len(),
        skipped,
        ran: pending.len(),
        failed_runs: rows.iter().filter(|r| !r.summary.completed()).count(),
        table,
    })
}
