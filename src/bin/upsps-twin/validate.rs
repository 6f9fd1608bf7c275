//! `upsps-twin validate`: re-proves a robot file against MuJoCo (and Pinocchio, yourdfpy).
//!
//! Writes the URDF and MJCF of the robot and the embedded validation
//! ([`crate::python_env::VALIDATION_FILES`]) into a temporary directory and runs pytest there
//! with the Python environment of [`crate::python_env::venv_python`]: model files, the exact
//! inverse-dynamics check with its term-by-term diagnosis, the open-loop forward agreement, the
//! URDF in yourdfpy and both files in Pinocchio. Nothing is read from the source tree, so an
//! installed binary validates on its own. The Python side reads its inputs from environment
//! variables: `UPSPS_ROBOT`, `UPSPS_MJCF`, `UPSPS_URDF`, `UPSPS_SCENARIOS`, `UPSPS_BIN` and
//! `UPSPS_REPORT` (validation/paths.py).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};

use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::export::{write_all, MJCF_FILE, URDF_FILE};
use upsps_twin::robot::params::DEFAULT_ROBOT_TOML;
use upsps_twin::robot::RobotParams;

use crate::python_env::{venv_python, write_files, REQUIREMENTS, VALIDATION_FILES};

#[derive(clap::Args)]
pub struct ValidateArgs {
    /// Python virtual environment with the validation requirements installed
    /// [default: $UPSPS_VENV, else ./target/venv (made by scripts/test-all.sh in a checkout)].
    #[arg(long)]
    venv: Option<PathBuf>,
    /// Run the tests of this directory (e.g. a checkout's validation/) instead of the
    /// embedded ones.
    #[arg(long)]
    validation_dir: Option<PathBuf>,
    /// Where to write the JSON report of every figure and its bound.
    #[arg(long, default_value = "validation-report.json")]
    report: PathBuf,
    /// Print the pinned Python requirements of the validation (for `pip install -r`) and exit.
    #[arg(long)]
    print_requirements: bool,
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot resolve", p.display()))
}

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &ValidateArgs) -> Result<()> {
    if args.print_requirements {
        print!("{REQUIREMENTS}");
        return Ok(());
    }
    // The report is written by the Python side into the temporary directory, then moved into
    // place whole; the refusal happens here, before anything runs.
    Files::new()
        .input("--robot", robot_path)
        .output("--report", Some(&args.report))
        .check()?;
    let python = venv_python(&args.venv)?;
    // A venv without pytest would fail every check for a reason that is not the robot's.
    let has_pytest = Command::new(&python)
        .args(["-c", "import pytest"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .with_context(|| format!("{}: cannot run", python.display()))?;
    if !has_pytest.success() {
        bail!(
            "{}: this Python environment has no pytest; install the validation requirements \
             (`upsps-twin validate --print-requirements > requirements.txt`, then `pip install -r \
             requirements.txt` in the venv)",
            python.display()
        );
    }
    let dir = tempfile::tempdir().context("creating a temporary directory")?;
    let root = dir.path();
    write_files(root, VALIDATION_FILES)?;
    let tests = match &args.validation_dir {
        Some(d) => absolute(d)?,
        None => root.join("validation"),
    };
    if !tests.join("conftest.py").is_file() {
        bail!(
            "{}: not the validation directory (no conftest.py)",
            tests.display()
        );
    }

    let models = root.join("models");
    write_all(robot, &models)
        .with_context(|| format!("writing the models into {}", models.display()))?;
    let robot_file = match robot_path {
        Some(p) => absolute(p)?,
        None => {
            let p = models.join("robot.toml");
            std::fs::write(&p, DEFAULT_ROBOT_TOML)
                .with_context(|| format!("{}: cannot write", p.display()))?;
            p
        }
    };
    let exe = std::env::current_exe().context("locating the upsps-twin binary")?;
    let report = absolute(&args.report)?;
    let staged = root.join("validation-report.json");
    say!(
        "validating {} with {} (tests in {}, models in {})",
        robot_file.display(),
        python.display(),
        tests.display(),
        models.display()
    );
    // pytest runs in the temporary directory: nothing of the caller's directory takes part.
    let status = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(&tests)
        .current_dir(root)
        .env("UPSPS_ROBOT", &robot_file)
        .env("UPSPS_MJCF", models.join(MJCF_FILE))
        .env("UPSPS_URDF", models.join(URDF_FILE))
        .env("UPSPS_SCENARIOS", models.join("scenarios"))
        .env("UPSPS_BIN", &exe)
        .env("UPSPS_REPORT", &staged)
        .env("UPSPS_REPORT_NAME", &report)
        .status()
        .with_context(|| format!("{}: cannot run", python.display()))?;
    let written = staged.is_file();
    if written {
        let bytes =
            std::fs::read(&staged).with_context(|| format!("{}: cannot read", staged.display()))?;
        write_atomic(&report, &bytes)?;
    }
    // Only a report that was written is named.
    let figures = if written {
        format!("figures in {}", report.display())
    } else {
        "no report was written".to_string()
    };
    if !status.success() {
        bail!(
            "validation failed ({}); {figures}",
            status
                .code()
                .map_or("killed by a signal".to_string(), |c| format!(
                    "pytest exit code {c}"
                )),
        );
    }
    say!("validation passed; {figures}");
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
             test \"$1 $2\" = \"-c import pytest\" && exit 0\n\
             test \"$1 $2 $3 $4 $5\" = \"-m pytest -q -p no:cacheprovider\" || exit 10\n\
             test -f \"$UPSPS_MJCF\" && test -f \"$UPSPS_URDF\" && test -x \"$UPSPS_BIN\" || exit 11\n\
             grep -q 'mass = 6.25' \"$UPSPS_ROBOT\" || exit 12\n\
             grep -q 'mass=\"6.25\"' \"$UPSPS_MJCF\" || exit 13\n\
             test -f \"$6/conftest.py\" && test -f \"$UPSPS_SCENARIOS/open_loop_fast.toml\" || exit 14\n\
             test -f validation/test_pinocchio.py || exit 15\n\
             echo \"$6\" > \"$UPSPS_REPORT\"\n\
             exit {code}\n"
        );
        let python = venv.join("bin/python");
        std::fs::write(&python, script).unwrap();
        std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
        venv
    }

    fn heavy_robot(dir: &Path) -> (PathBuf, RobotParams) {
        let robot_path = dir.join("heavy.toml");
        let text = DEFAULT_ROBOT_TOML.replace("mass = 5.5", "mass = 6.25");
        std::fs::write(&robot_path, &text).unwrap();
        let robot = RobotParams::from_toml_str(&text, "heavy.toml").unwrap();
        (robot_path, robot)
    }

    fn args(dir: &Path, code: i32, validation_dir: Option<PathBuf>) -> ValidateArgs {
        ValidateArgs {
            venv: Some(fake_venv(dir, code)),
            validation_dir,
            report: dir.join(format!("report{code}.json")),
            print_requirements: false,
        }
    }

    #[test]
    fn hands_the_robot_its_models_and_the_embedded_tests_to_pytest() {
        let dir = tempfile::tempdir().unwrap();
        let (robot_path, robot) = heavy_robot(dir.path());

        run(&robot, Some(&robot_path), &args(dir.path(), 0, None)).unwrap();
        let tests = std::fs::read_to_string(dir.path().join("report0.json")).unwrap();
        assert!(tests.trim_end().ends_with("/validation"), "{tests}");
        assert!(
            !Path::new(tests.trim_end()).exists(),
            "the temporary directory outlives the run"
        );

        let e = run(&robot, Some(&robot_path), &args(dir.path(), 1, None))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("validation failed") && e.contains("exit code 1"),
            "{e}"
        );
    }

    #[test]
    fn a_venv_without_pytest_says_so_and_no_report_is_named_that_was_not_written() {
        let dir = tempfile::tempdir().unwrap();
        let (robot_path, robot) = heavy_robot(dir.path());
        let mut a = args(dir.path(), 0, None);
        let python = a.venv.as_ref().unwrap().join("bin/python");
        std::fs::write(&python, "#!/bin/sh\nexit 1\n").unwrap();
        let e = run(&robot, Some(&robot_path), &a).unwrap_err().to_string();
        assert!(e.contains("has no pytest"), "{e}");
        // pytest present, but the session dies before it writes the report.
        std::fs::write(&python, "#!/bin/sh\ntest \"$1\" = -c && exit 0\nexit 4\n").unwrap();
        a.report = dir.path().join("never.json");
        let e = run(&robot, Some(&robot_path), &a).unwrap_err().to_string();
        assert!(
            e.contains("exit code 4") && e.contains("no report was written"),
            "{e}"
        );
        assert!(!e.contains("never.json"), "{e}");
    }

    #[test]
    fn runs_another_test_directory_when_asked() {
        let dir = tempfile::tempdir().unwrap();
        let (robot_path, robot) = heavy_robot(dir.path());
        let tests = dir.path().join("mine");
        let a = args(dir.path(), 0, Some(tests.clone()));
        let e = run(&robot, Some(&robot_path), &a).unwrap_err().to_string();
        assert!(e.contains("no conftest.py"), "{e}");
        std::fs::create_dir_all(&tests).unwrap();
        std::fs::write(tests.join("conftest.py"), "").unwrap();
        run(&robot, Some(&robot_path), &a).unwrap();
        let got = std::fs::read_to_string(dir.path().join("report0.json")).unwrap();
        assert_eq!(got.trim_end(), tests.display().to_string());
    }

    #[test]
    fn missing_venv_is_a_clear_error() {
        let args = ValidateArgs {
            venv: Some(PathBuf::from("/nonexistent/venv")),
            validation_dir: None,
            report: PathBuf::from("r.json"),
            print_requirements: false,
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
