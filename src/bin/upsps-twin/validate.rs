//! `upsps-twin validate`: re-proves a robot file against MuJoCo.
//!
//! Writes the URDF and MJCF of the robot into a temporary directory and runs the Python
//! validation (`validation/`, pytest) on them: model files, the exact inverse-dynamics check
//! with its term-by-term diagnosis, and the open-loop forward agreement. The Python side reads
//! its inputs from environment variables: `UPSPS_ROBOT`, `UPSPS_MJCF`, `UPSPS_URDF`, `UPSPS_BIN`
//! and `UPSPS_REPORT` (each defaults to the repository's own files when unset).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

use upsps_twin::export::{write_all, MJCF_FILE, URDF_FILE};
use upsps_twin::robot::params::DEFAULT_ROBOT_TOML;
use upsps_twin::robot::RobotParams;

use crate::python_env::{venv_python, SOURCE_DIR};

#[derive(clap::Args)]
pub struct ValidateArgs {
    /// Python virtual environment with validation/requirements.txt installed
    /// [default: $UPSPS_VENV, else target/venv of the source tree (made by scripts/test-all.sh)].
    #[arg(long)]
    venv: Option<PathBuf>,
    /// The validation test directory [default: validation/ of the source tree].
    #[arg(long)]
    validation_dir: Option<PathBuf>,
    /// Where to write the JSON report of every figure and its bound.
    #[arg(long, default_value = "validation-report.json")]
    report: PathBuf,
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot resolve", p.display()))
}

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &ValidateArgs) -> Result<()> {
    let python = venv_python(&args.venv)?;
    let tests = args
        .validation_dir
        .clone()
        .unwrap_or_else(|| Path::new(SOURCE_DIR).join("validation"));
    if !tests.join("conftest.py").is_file() {
        bail!(
            "{}: not the validation directory (no conftest.py); pass --validation-dir",
            tests.display()
        );
    }

    let dir = tempfile::tempdir().context("creating a temporary directory")?;
    write_all(robot, dir.path())
        .with_context(|| format!("writing the models into {}", dir.path().display()))?;
    let robot_file = match robot_path {
        Some(p) => absolute(p)?,
        None => {
            let p = dir.path().join("robot.toml");
            std::fs::write(&p, DEFAULT_ROBOT_TOML)
                .with_context(|| format!("{}: cannot write", p.display()))?;
            p
        }
    };
    let exe = std::env::current_exe().context("locating the upsps-twin binary")?;
    let report = absolute(&args.report)?;
    println!(
        "validating {} with {} (models in {})",
        robot_file.display(),
        python.display(),
        dir.path().display()
    );
    let status = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(&tests)
        .env("UPSPS_ROBOT", &robot_file)
        .env("UPSPS_MJCF", dir.path().join(MJCF_FILE))
        .env("UPSPS_URDF", dir.path().join(URDF_FILE))
        .env("UPSPS_BIN", &exe)
        .env("UPSPS_REPORT", &report)
        .status()
        .with_context(|| format!("{}: cannot run", python.display()))?;
    if !status.success() {
        bail!(
            "validation failed ({}); figures in {}",
            status
                .code()
                .map_or("killed by a signal".to_string(), |c| format!(
                    "pytest exit code {c}"
                )),
            report.display()
        );
    }
    println!("validation passed; figures in {}", report.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    /// A stand-in for the venv's python: checks what `validate` hands to pytest, then exits
    /// with `code`.
    fn fake_venv(dir: &Path, code: i32) -> PathBuf {
        let venv = dir.join(format!("venv{code}"));
        std::fs::create_dir_all(venv.join("bin")).unwrap();
        let script = format!(
            "#!/bin/sh\n\
             test \"$1 $2 $3\" = \"-m pytest -q\" || exit 10\n\
             test -f \"$UPSPS_MJCF\" && test -f \"$UPSPS_URDF\" && test -x \"$UPSPS_BIN\" || exit 11\n\
             grep -q 'mass = 6.25' \"$UPSPS_ROBOT\" || exit 12\n\
             grep -q 'mass=\"6.25\"' \"$UPSPS_MJCF\" || exit 13\n\
             echo ok > \"$UPSPS_REPORT\"\n\
             exit {code}\n"
        );
        let python = venv.join("bin/python");
        std::fs::write(&python, script).unwrap();
        std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
        venv
    }

    #[test]
    fn hands_the_robot_and_its_models_to_pytest_and_reports_failure() {
        let dir = tempfile::tempdir().unwrap();
        let tests = dir.path().join("validation");
        std::fs::create_dir_all(&tests).unwrap();
        std::fs::write(tests.join("conftest.py"), "").unwrap();
        let robot_path = dir.path().join("heavy.toml");
        let text = DEFAULT_ROBOT_TOML.replace("mass = 5.5", "mass = 6.25");
        std::fs::write(&robot_path, &text).unwrap();
        let robot = RobotParams::from_toml_str(&text, "heavy.toml").unwrap();
        let args = |code| ValidateArgs {
            venv: Some(fake_venv(dir.path(), code)),
            validation_dir: Some(tests.clone()),
            report: dir.path().join(format!("report{code}.json")),
        };

        run(&robot, Some(&robot_path), &args(0)).unwrap();
        assert!(dir.path().join("report0.json").is_file());

        let e = run(&robot, Some(&robot_path), &args(1))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("validation failed") && e.contains("exit code 1"),
            "{e}"
        );
    }

    #[test]
    fn missing_venv_is_a_clear_error() {
        let args = ValidateArgs {
            venv: Some(PathBuf::from("/nonexistent/venv")),
            validation_dir: None,
            report: PathBuf::from("r.json"),
        };
        let e = run(&RobotParams::default(), None, &args)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/venv") && e.contains("UPSPS_VENV"),
            "{e}"
        );
    }
}
