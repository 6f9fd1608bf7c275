//! The `upsps-twin` binary run from a test: it must succeed (else the test fails with the
//! command and its stderr); its stdout is returned.

use std::path::Path;
use std::process::Command;

/// `upsps-twin args` in `dir` (the test's working directory when `None`).
pub fn twin_in(dir: Option<&Path>, args: &[&str]) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_upsps-twin"));
    c.args(args);
    if let Some(d) = dir {
        c.current_dir(d);
    }
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "upsps-twin {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `upsps-twin args` in the test's working directory.
#[allow(dead_code)] // not every test crate that includes this module calls both
pub fn twin(args: &[&str]) -> String {
    twin_in(None, args)
}

/// `upsps-twin simulate` of `scenario` into `mcap`, read back as `identify` reads a record.
#[allow(dead_code)] // only the identification tests record runs to read
pub fn simulate_measured(
    scenario: &Path,
    mcap: &Path,
) -> upsps_twin::identify::measured::MeasuredRun {
    use upsps_twin::identify::measured::{MeasuredRun, ReadOptions};
    twin(&[
        "simulate",
        "--scenario",
        &scenario.display().to_string(),
        "--out",
        &mcap.display().to_string(),
    ]);
    MeasuredRun::read(mcap, &ReadOptions::default()).unwrap()
}
