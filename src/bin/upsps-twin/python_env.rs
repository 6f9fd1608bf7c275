//! The Python side of `validate` and `bench`, without the source tree.
//!
//! The Python files they run are embedded in the binary (each list below names its files by
//! their path in the repository) and written into a temporary directory at run time, laid out
//! as in the repository (`validation/...`, `models/...`). The Python environment is the venv
//! named by `--venv`, else by `UPSPS_VENV`, else `target/venv` under the current directory
//! (the one `scripts/test-all.sh` makes when run in a checkout); nothing is looked up where
//! the binary was built.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// `(path in the repository, text)` of embedded files, from a list of repository paths.
macro_rules! embed {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_str!(concat!("../../../", $path)))),*]
    };
}

/// What `upsps-twin validate` runs: the MuJoCo cross-check (model files, exact inverse
/// dynamics, open-loop forward agreement), the URDF checks (yourdfpy) and the Pinocchio
/// checks, with their helpers and the open-loop scenarios they simulate.
pub const VALIDATION_FILES: &[(&str, &str)] = embed![
    "validation/conftest.py",
    "validation/paths.py",
    "validation/report.py",
    "validation/robot.py",
    "validation/mjchain.py",
    "validation/trace_csv.py",
    "validation/test_model_files.py",
    "validation/test_inverse_dynamics.py",
    "validation/test_forward.py",
    "validation/test_urdf.py",
    "validation/test_pinocchio.py",
    "models/scenarios/open_loop.toml",
    "models/scenarios/open_loop_fast.toml",
];

/// The MuJoCo side of `upsps-twin bench`; the first file is the script the bench runs.
pub const BENCH_FILES: &[(&str, &str)] = embed![
    "validation/bench_mujoco.py",
    "validation/mj_bench.py",
    "validation/mjchain.py",
    "validation/robot.py",
    "validation/trace_csv.py",
];

/// The pinned Python packages both need (`upsps-twin validate --print-requirements`).
pub const REQUIREMENTS: &str = include_str!("../../../validation/requirements.txt");

/// How to make a venv, for the error messages.
const MAKE_VENV: &str =
    "make one with `upsps-twin validate --print-requirements > requirements.txt \
     && python3 -m venv VENV && VENV/bin/pip install -r requirements.txt`";

/// Writes `files` under `dir` at their repository paths.
pub fn write_files(dir: &Path, files: &[(&str, &str)]) -> Result<()> {
    for (path, text) in files {
        let p = dir.join(path);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create", parent.display()))?;
        }
        std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}

/// The (absolute) Python of the validation venv: `--venv`, else `UPSPS_VENV`, else
/// `target/venv` under the current directory.
pub fn venv_python(arg: &Option<PathBuf>) -> Result<PathBuf> {
    let cwd = std::env::current_dir().context("reading the current directory")?;
    find_python(arg.as_deref(), std::env::var_os("UPSPS_VENV"), &cwd)
}

fn find_python(arg: Option<&Path>, env: Option<OsString>, cwd: &Path) -> Result<PathBuf> {
    let (venv, from) = match (arg, env.filter(|v| !v.is_empty())) {
        (Some(v), _) => (v.to_path_buf(), "--venv"),
        (None, Some(v)) => (PathBuf::from(v), "UPSPS_VENV"),
        (None, None) => {
            let python = cwd.join("target/venv/bin/python");
            if python.is_file() {
                return Ok(python);
            }
            bail!(
                "no Python environment: pass --venv or set UPSPS_VENV to a venv with the \
                 validation requirements ({MAKE_VENV})"
            );
        }
    };
    let venv = cwd.join(venv);
    let python = venv.join("bin/python");
    if !python.is_file() {
        bail!(
            "{} (from {from}): no bin/python there; pass --venv or set UPSPS_VENV to a venv \
             with the validation requirements ({MAKE_VENV})",
            venv.display()
        );
    }
    Ok(python)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn venv_in(dir: &Path, rel: &str) -> PathBuf {
        let python = dir.join(rel).join("bin/python");
        std::fs::create_dir_all(python.parent().unwrap()).unwrap();
        std::fs::write(&python, "").unwrap();
        python
    }

    #[test]
    fn venv_is_the_argument_then_the_variable_then_target_venv_here() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (a, e, local) = (venv_in(d, "a"), venv_in(d, "e"), venv_in(d, "target/venv"));
        let env = || Some(OsString::from("e"));
        assert_eq!(find_python(Some(Path::new("a")), env(), d).unwrap(), a);
        assert_eq!(find_python(None, env(), d).unwrap(), e);
        assert_eq!(find_python(None, Some(OsString::new()), d).unwrap(), local);
        assert_eq!(find_python(None, None, d).unwrap(), local);
    }

    #[test]
    fn no_venv_is_one_line_saying_how_to_make_one() {
        let dir = tempfile::tempdir().unwrap();
        let e = find_python(None, None, dir.path()).unwrap_err().to_string();
        assert!(!e.contains('\n'), "{e}");
        for part in [
            "--venv",
            "UPSPS_VENV",
            "--print-requirements",
            "python3 -m venv",
        ] {
            assert!(e.contains(part), "{part}: {e}");
        }
        let e = find_python(None, Some("nowhere".into()), dir.path())
            .unwrap_err()
            .to_string();
        assert!(e.contains("nowhere (from UPSPS_VENV)"), "{e}");
    }

    #[test]
    fn embedded_lists_hold_what_their_scripts_import() {
        // Every local module a listed Python file imports is in the same list.
        for files in [VALIDATION_FILES, BENCH_FILES] {
            let names: Vec<&str> = files.iter().map(|(p, _)| *p).collect();
            for (path, text) in files.iter().filter(|(p, _)| p.ends_with(".py")) {
                for line in text.lines() {
                    let words: Vec<&str> = line.split_whitespace().collect();
                    let module = match words.as_slice() {
                        ["from", m, "import", ..] | ["import", m, ..] => *m,
                        _ => continue,
                    };
                    let local = format!("validation/{module}.py");
                    // cargo runs unit tests in the package root.
                    if Path::new(&local).is_file() {
                        assert!(names.contains(&local.as_str()), "{path} imports {local}");
                    }
                }
            }
        }
        assert!(BENCH_FILES[0].0.ends_with("bench_mujoco.py"));
        assert!(REQUIREMENTS.lines().any(|l| l.starts_with("mujoco==")));
    }
}
