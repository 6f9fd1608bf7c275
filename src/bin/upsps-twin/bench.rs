//! `upsps-twin bench [--json F] [--quick]`: the twin's speed beside MuJoCo's, in one run. The
//! work is in `upsps_twin::experiments::bench`; this finds the Python environment and the
//! MuJoCo server script, writes the MJCF of the benchmarked robot, prints the table and writes
//! the JSON.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::experiments::bench::{self, BenchConfig, MujocoSide};
use upsps_twin::export::{write_all, MJCF_FILE};
use upsps_twin::robot::RobotParams;

use crate::python_env::{venv_python, write_files, BENCH_FILES};

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Write every figure as JSON (medians in microseconds; null = unavailable).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Few repeats and short runs: checks that the bench works, figures are rough.
    #[arg(long)]
    quick: bool,
    /// Python virtual environment with the validation requirements installed
    /// [default: $UPSPS_VENV, else ./target/venv (made by scripts/test-all.sh in a checkout)].
    #[arg(long)]
    venv: Option<PathBuf>,
}

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &BenchArgs) -> Result<()> {
    Files::new()
        .input("--robot", robot_path)
        .output("--json", args.json.as_deref())
        .check()?;
    let python = venv_python(&args.venv)?;
    let dir = tempfile::tempdir().context("creating a temporary directory")?;
    // The MuJoCo side is embedded: written next to the models, run from there.
    write_files(dir.path(), BENCH_FILES)?;
    let script = dir.path().join(BENCH_FILES[0].0);
    write_all(robot, dir.path())
        .with_context(|| format!("writing the models into {}", dir.path().display()))?;
    let side = MujocoSide {
        python,
        script,
        mjcf: dir.path().join(MJCF_FILE),
    };
    let cfg = BenchConfig::new(args.quick);
    let report = bench::run(robot, &cfg, &side, dir.path(), |what| {
        eprintln!("bench: {what}")
    })?;

    let m = &report.machine;
    let load = |l: Option<f64>| l.map_or("?".into(), |v| format!("{v:.2}"));
    let pinned = m
        .pinned_cpu
        .map_or("not pinned".into(), |c| format!("both sides on CPU {c}"));
    say!(
        "{} ({} CPUs), load average {} -> {}, {pinned}; MuJoCo {}; {}",
        m.cpu_model,
        m.cpus,
        load(m.load_start),
        load(m.load_end),
        report.mujoco.version,
        if cfg.quick {
            "QUICK mode: rough figures"
        } else {
            "medians of repeated batches after warm-up, MuJoCo's interleaved with the twin's"
        }
    );
    print!("{}", bench::format_table(&report));
    say!(
        "errors: max |x - x_exact| over {} s of open-loop forces (open_loop_fast), exact = analytic \
         RK4 x{} per ms; ratios: MuJoCo's time over the twin's per interleaved pair (CPU), median \
         [interquartile range]; targets on CPU time",
        bench::ACCURACY_HORIZON,
        bench::EXACT_SUBSTEPS
    );
    for (k, why) in &report.unavailable {
        say!("unavailable: {k}: {why}");
    }
    print!("{}", bench::format_targets(&report));
    say!("bench took {:.1} s", report.elapsed_s);
    if let Some(path) = &args.json {
        write_atomic(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
    }
    Ok(())
}
