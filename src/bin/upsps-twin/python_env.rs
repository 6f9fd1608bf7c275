//! The Python environment of `validate` and `bench`: the venv with validation/requirements.txt.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

/// The source tree this binary was built from (where `validation/` and `target/venv` live).
pub const SOURCE_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// The Python of the validation venv: `--venv`, else `UPSPS_VENV`, else the source tree's
/// `target/venv` (shared by `bench` and `validate`).
pub fn venv_python(arg: &Option<PathBuf>) -> Result<PathBuf> {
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
