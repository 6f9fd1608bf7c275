//! `upsps-twin bench [--json F] [--quick]`: the twin's speed beside MuJoCo's, in one run
//! (issue 8). The work is in `upsps_twin::bench`; this finds the Python environment, writes the
//! MJCF of the benchmarked robot, prints the table and writes the JSON.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use upsps_twin::bench::{self, BenchConfig, MujocoSide};
use upsps_twin::export::{write_all, MJCF_FILE};
use upsps_twin::robot::RobotParams;

/// The source tree this binary was built from (where `validation/` and `target/venv` live).
const SOURCE_DIR: &str = env!("CARGO_MANIFEST_DIR");

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Write every figure as JSON (medians in microseconds; null = unavailable).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Few repeats and short runs: checks that the bench works, figures are rough.
    #[arg(long)]
    quick: bool,
    /// Python virtual environment with validation/requirements.txt installed
    /// [default: $UPSPS_VENV, else target/venv of the source tree (made by scripts/test-all.sh)].
    #[arg(long)]
    venv: Option<PathBuf>,
}

/// The Python of the validation venv: `--venv`, else `UPSPS_VENV`, else the source tree's
/// `target/venv` (shared by `bench` and `validate`).
pub(crate) fn venv_python(arg: &Option<PathBuf>) -> Result<PathBuf> {
    let venv = match (arg, std::env::var_os("UPSPS_VENV")) {
        (Some(v), _) => v.clone(),
        (None, Some(v)) => PathBuf::from(v),
        (None, None) => Path::new(SOURCE_DIR).join("target/venv"),
    };
    let python = venv.join("bin/python");
    if !python.is_file() {
        bail!(
            "{}: no Python environment there; run `bash scripts/test-all.sh` once (it creates \
             target/venv), or pass --venv / set UPSPS_VENV to a venv with validation/requirements.txt",
            venv.display()
        );
    }
    Ok(python)
}

pub fn run(robot: &RobotParams, args: &BenchArgs) -> Result<()> {
    let python = venv_python(&args.venv)?;
    let script = Path::new(SOURCE_DIR).join("validation/bench_mujoco.py");
    if !script.is_file() {
        bail!(
            "{}: the MuJoCo side of the bench is missing",
            script.display()
        );
    }
    let dir = tempfile::tempdir().context("creating a temporary directory")?;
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
    println!(
        "{} ({} CPUs), load average {} -> {}; MuJoCo {}; {}",
        m.cpu_model,
        m.cpus,
        load(m.load_start),
        load(m.load_end),
        report.mujoco.version,
        if cfg.quick {
            "QUICK mode: rough figures"
        } else {
            "medians of repeated batches after warm-up"
        }
    );
    print!("{}", bench::format_table(&report));
    println!(
        "errors: max |x - x_exact| over {} s of open-loop forces (open_loop_fast), exact = analytic \
         RK4 x{} per ms; ratios and targets on CPU time",
        bench::ACCURACY_HORIZON,
        bench::EXACT_SUBSTEPS
    );
    for (k, why) in &report.unavailable {
        println!("unavailable: {k}: {why}");
    }
    print!("{}", bench::format_targets(&report));
    println!("bench took {:.1} s", report.elapsed_s);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
