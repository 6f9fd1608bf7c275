//! Helpers shared by the study tests: the binary, a small study, reading outputs.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");

/// 12 runs of 0.5 s: a grid and a distribution.
pub const STUDY: &str = r#"
name = "test"
seed = 9
controllers = ["ctc"]
plants = ["analytic"]
samples = 4

[scenario]
duration = 0.5

[[factors]]
key = "mismatch.platform_mass_scale"
grid = [1.0, 1.05, 1.2]

[[factors]]
key = "disturbance.force_amplitude"
distribution = "uniform"
low = 0.0
high = 4.0
"#;

/// Runs `upsps-twin study ARGS` in `dir`: (success, stdout, stderr).
pub fn study_out(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(BIN)
        .arg("study")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// (success, stderr).
pub fn study(dir: &Path, args: &[&str]) -> (bool, String) {
    let (ok, _, err) = study_out(dir, args);
    (ok, err)
}

pub fn ok(r: (bool, String)) {
    assert!(r.0, "{}", r.1);
}

pub fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("results.csv")).unwrap()
}

/// Every file of `dir/runs`, sorted by name.
pub fn run_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("runs"))
        .map(|r| r.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Committed runs (row files) in `dir/runs`.
pub fn done(dir: &Path) -> usize {
    run_files(dir)
        .iter()
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .count()
}

/// Asserts that two study directories hold byte-identical tables and run files.
pub fn same_outputs(a: &Path, b: &Path) {
    assert_eq!(table(a), table(b));
    let (fa, fb) = (run_files(a), run_files(b));
    let names = |v: &[PathBuf]| -> Vec<String> {
        v.iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&fa), names(&fb));
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs",
            x.display()
        );
    }
}
