//! `upsps-twin study`: run, merge and report robustness studies.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use upsps_twin::config::outputs::Files;
use upsps_twin::experiments::study::expand::{RunSetup, RunSpec};
use upsps_twin::experiments::study::resolved::FILES as RESOLVED_FILES;
use upsps_twin::experiments::study::{
    merge::merge, report::report, run_study, Shard, Study, StudyOptions,
};
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::run::recorder::{NullRecorder, Recorder};

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct StudyArgs {
    #[command(subcommand)]
    action: Option<StudyAction>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Study file (TOML; examples in models/studies/).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory (resumed when it holds the same study).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, [1, 256] (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Stop after this many new runs (the same command again resumes the rest).
    #[arg(long)]
    max_runs: Option<u64>,
    /// Run only slice I of N (0 <= I < N); default from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT
    /// or JOB_COMPLETION_INDEX/UPSPS_SHARD_COUNT.
    #[arg(long)]
    shard: Option<String>,
    /// Discard the results of a different study in --out.
    #[arg(long)]
    force: bool,
    /// Write each run's MCAP every n-th control period.
    #[arg(long, default_value_t = 10)]
    mcap_decimation: usize,
    /// Write no MCAP files.
    #[arg(long)]
    no_mcap: bool,
}

#[derive(clap::Subcommand)]
enum StudyAction {
    /// Join shard outputs into one directory (refuses overlapping or missing runs).
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged study directory (a new or empty one): resolved/, results.csv, runs/.
        #[arg(long)]
        out: PathBuf,
    },
    /// Distribution of each metric per plant and controller, with plots.
    Report {
        /// A study directory (of `study --out` or `study merge --out`); the report goes into
        /// its report/ (report.md and the plots).
        dir: PathBuf,
        /// Tracking bound B: each plant/controller's probability that every axis's max
        /// |error| after 1 s stays below B, with its 95 % Wilson interval.
        #[arg(long)]
        bound: Option<f64>,
    },
}

/// The recorder of one study run: its MCAP, or nothing with --no-mcap. A file that cannot be
/// created makes the run record nothing rather than stop the study; the row still lands.
fn recorder_for(run: &RunSpec, setup: &RunSetup, mcap: Option<&Path>) -> Box<dyn Recorder> {
    match mcap {
        Some(path) => {
            match McapRecorder::create(path, RunInfo::new(&setup.scenario, &setup.plant_robot)) {
                Ok(r) => Box::new(r),
                Err(e) => {
                    eprintln!("run {}: no MCAP: {e}", run.run_id);
                    Box::new(NullRecorder)
                }
            }
        }
        None => Box::new(NullRecorder),
    }
}

/// The study's inputs (the study file, the robot, and the `base` and `robot_from` it names)
/// against its output directory: `--out` must be a directory, and no input may lie inside it
/// (a resumed or `--force`d study replaces what is there).
fn check_files(config: &Path, robot: Option<&Path>, out: &Path) -> Result<()> {
    #[derive(serde::Deserialize)]
    struct Named {
        base: Option<String>,
        robot_from: Option<String>,
    }
    let dir = config.parent().unwrap_or(Path::new("."));
    // A study file that cannot be read is refused by Study::load, with its own message.
    let named: Option<Named> = std::fs::read_to_string(config)
        .ok()
        .and_then(|t| toml::from_str(&t).ok());
    let named = named.unwrap_or(Named {
        base: None,
        robot_from: None,
    });
    let base = named.base.map(|b| dir.join(b));
    let robot_from = named.robot_from.map(|r| dir.join(r));
    let inputs: [(&str, Option<&Path>); 4] = [
        ("--config", Some(config)),
        ("--robot", robot),
        ("base (of --config)", base.as_deref()),
        ("robot_from (of --config)", robot_from.as_deref()),
    ];
    let mut files = Files::new();
    for (flag, path) in inputs {
        files = files.input(flag, path);
    }
    let resolved = RESOLVED_FILES.map(|f| format!("resolved/{f}"));
    files
        .outputs_in("--out", out, ["results.csv", "study.json"])
        .outputs_in("--out", out, resolved)
        .check()?;
    if let Ok(o) = out.canonicalize() {
        for (flag, path) in inputs {
            let Some(p) = path.and_then(|p| p.canonicalize().ok()) else {
                continue;
            };
            if p.starts_with(&o) {
                bail!(
                    "{flag} {} lies inside --out {}, which the study writes and replaces; move \
                     it out or choose another --out",
                    path.map_or(String::new(), |p| p.display().to_string()),
                    out.display()
                );
            }
        }
    }
    Ok(())
}

pub fn run(robot: Option<&Path>, args: &StudyArgs) -> Result<()> {
    match &args.action {
        Some(StudyAction::Merge { dirs, out }) => {
            Files::new()
                .outputs_in("--out", out, ["results.csv"])
                .check()?;
            let dirs: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
            let n = merge(&dirs, out)?;
            say!(
                "merged {n} runs from {} directories into {}",
                dirs.len(),
                out.join("results.csv").display()
            );
            Ok(())
        }
        Some(StudyAction::Report { dir, bound }) => {
            let (md, files) = report(dir, *bound)?;
            // A closed pipe (`| head`) ends the output quietly rather than panicking.
            use std::io::Write as _;
            let mut out = std::io::stdout().lock();
            let _ = write!(out, "{md}").and_then(|_| {
                writeln!(
                    out,
                    "wrote {} plots and {}",
                    files.len(),
                    dir.join("report/report.md").display()
                )
            });
            Ok(())
        }
        None => {
            let a = &args.run;
            let (Some(config), Some(out)) = (&a.config, &a.out) else {
                bail!("study: --config F and --out DIR are required (or use `study merge` / `study report`)");
            };
            check_files(config, robot, out)?;
            let study = Study::load(config, robot)?;
            let shard = match &a.shard {
                Some(s) => Shard::parse(s)?,
                None => Shard::from_env()?.unwrap_or(Shard::ALL),
            };
            if a.mcap_decimation == 0 {
                bail!("--mcap-decimation 0: allowed range [1, inf)");
            }
            if a.max_runs == Some(0) {
                bail!("--max-runs 0: allowed range [1, inf)");
            }
            let opts = StudyOptions {
                out: out.clone(),
                jobs: a.jobs,
                shard,
                force: a.force,
                max_runs: a.max_runs,
                mcap_decimation: (!a.no_mcap).then_some(a.mcap_decimation),
                progress: true,
            };
            let t0 = std::time::Instant::now();
            let o = run_study(&study, &opts, &recorder_for)
                .with_context(|| format!("study {}", config.display()))?;
            let dt = t0.elapsed().as_secs_f64();
            say!(
                "{} runs in this shard: {} ran, {} already done; {} of {} rows failed; {:.1} runs/s; table {}",
                o.total_in_shard,
                o.ran,
                o.skipped,
                o.failed_runs,
                o.rows,
                o.ran as f64 / dt.max(1e-9),
                o.table.display()
            );
            Ok(())
        }
    }
}
