//! `upsps-twin study`: run, merge and report robustness studies.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use upsps_twin::experiments::study::spec::RunSpec;
use upsps_twin::experiments::study::{
    report::report, run_study, table::merge, Shard, Study, StudyOptions,
};
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::RobotParams;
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
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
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
        #[arg(long)]
        out: PathBuf,
    },
    /// Distribution of each metric per plant and controller, with plots.
    Report { dir: PathBuf },
}

/// The recorder of one study run: its MCAP, or nothing with --no-mcap. A file that cannot be
/// created makes the run record nothing rather than stop the study; the row still lands.
fn recorder_for(
    robot: &RobotParams,
) -> impl Fn(&RunSpec, Option<&Path>) -> Box<dyn Recorder> + Sync + '_ {
    move |run, mcap| match mcap {
        Some(path) => match McapRecorder::create(path, RunInfo::new(&run.scenario, robot)) {
            Ok(r) => Box::new(r),
            Err(e) => {
                eprintln!("run {}: no MCAP: {e}", run.run_id);
                Box::new(NullRecorder)
            }
        },
        None => Box::new(NullRecorder),
    }
}

pub fn run(robot: &RobotParams, args: &StudyArgs) -> Result<()> {
    match &args.action {
        Some(StudyAction::Merge { dirs, out }) => {
            let dirs: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
            let n = merge(&dirs, out)?;
            println!(
                "merged {n} runs from {} directories into {}",
                dirs.len(),
                out.join("results.csv").display()
            );
            Ok(())
        }
        Some(StudyAction::Report { dir }) => {
            let (md, files) = report(dir)?;
            print!("{md}");
            println!(
                "wrote {} plots and {}",
                files.len(),
                dir.join("report/report.md").display()
            );
            Ok(())
        }
        None => {
            let a = &args.run;
            let (Some(config), Some(out)) = (&a.config, &a.out) else {
                bail!("study: --config F and --out DIR are required (or use `study merge` / `study report`)");
            };
            let study = Study::load(config)?;
            let shard = match &a.shard {
                Some(s) => Shard::parse(s).map_err(anyhow::Error::msg)?,
                None => Shard::from_env()
                    .map_err(anyhow::Error::msg)?
                    .unwrap_or(Shard::ALL),
            };
            if a.mcap_decimation == 0 {
                bail!("--mcap-decimation 0: allowed range [1, inf)");
            }
            let opts = StudyOptions {
                out: out.clone(),
                jobs: a.jobs,
                shard,
                force: a.force,
                mcap_decimation: (!a.no_mcap).then_some(a.mcap_decimation),
                progress: true,
            };
            eprintln!(
                "study `{}`: {} runs ({} samples x {} plants x {} controllers), shard {}/{}",
                study.file.name,
                study.run_count(),
                study.sample_count(),
                study.file.plants.len(),
                study.file.controllers.len(),
                shard.index,
                shard.count
            );
            let t0 = std::time::Instant::now();
            let o = run_study(&study, robot, &opts, &recorder_for(robot))
                .with_context(|| format!("study {}", config.display()))?;
            let dt = t0.elapsed().as_secs_f64();
            println!(
                "{} runs in this shard: {} ran, {} already done; {} failed; {:.1} runs/s; table {}",
                o.total_in_shard,
                o.ran,
                o.skipped,
                o.failed_runs,
                o.ran as f64 / dt.max(1e-9),
                o.table.display()
            );
            Ok(())
        }
    }
}
