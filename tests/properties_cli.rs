//! Through the binary: random CSV rows for `inverse-dynamics`, random measured runs and output
//! paths for `identify`, and damaged robot files for `models` never panic or hang; each run either succeeds or exits 1 with one stderr line that
//! names the file and the row or key. Fewer cases than the library-level properties: each is
//! a process.

#[path = "support/mutate.rs"]
mod mutate;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;

use upsps_twin::robot::params::DEFAULT_ROBOT_TOML;

const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");
const HEADER: &str = "z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,ddz,ddphi_x,ddphi_y,ddphi_z";
/// Far longer than any of these commands takes: a run this long is a hang.
const HANG: Duration = Duration::from_secs(30);

/// Exit code, stdout, stderr; fails the case on a hang.
fn run(args: &[&str], dir: &Path) -> Result<(i32, String, String), TestCaseError> {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            return Err(TestCaseError::fail(format!("{args:?} hung")));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = child.wait_with_output().unwrap();
    Ok((
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    ))
}

/// A field: mostly numbers near a valid pose, sometimes extremes, non-numbers or nothing.
fn field(valid: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-0.02..0.02f64).prop_map(move |d| format!("{}", valid + d)),
        1 => prop::sample::select(vec![
            "nan", "inf", "-inf", "1e400", "-1e308", "1e308", "", " ", "abc", "0x10", "1,5",
            "\"1\"", "5e-324",
        ])
        .prop_map(str::to_string),
        1 => any::<f64>().prop_map(|v| format!("{v:e}")),
    ]
}

/// A row of 10 to 14 fields around the pose z = 0.32, phi = (0.05, 0.05, 0.1).
fn row() -> impl Strategy<Value = String> {
    let pose = [
        0.32, 0.05, 0.05, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    (
        pose.map(field),
        prop_oneof![8 => Just(0i8), 1 => Just(-2i8), 1 => Just(2i8)],
    )
        .prop_map(|(fields, extra)| {
            let mut f: Vec<String> = fields.to_vec();
            match extra {
                -2 => f.truncate(10),
                2 => f.extend(["0".to_string(), "1".to_string()]),
                _ => {}
            }
            f.join(",")
        })
}

/// Every case is drawn from this seed: the same cases on every run.
const SEED: u64 = 3;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    #[test]
    fn random_csv_rows_give_forces_or_name_the_row(rows in proptest::collection::vec(row(), 1..6)) {
        let dir = tempfile::tempdir().unwrap();
        let csv = format!("{HEADER}\n{}\n", rows.join("\n"));
        std::fs::write(dir.path().join("a.csv"), &csv).unwrap();
        let (code, out, err) = run(&["inverse-dynamics", "--input", "a.csv"], dir.path())?;
        prop_assert!(!err.contains("panicked"), "{err}");
        if code == 0 {
            prop_assert_eq!(out.lines().count(), rows.len() + 1, "{}", out);
        } else {
            prop_assert_eq!(code, 1);
            let lines: Vec<&str> = err.lines().collect();
            prop_assert_eq!(lines.len(), 1, "{:?}", err);
            prop_assert!(lines[0].contains("a.csv: line "), "names no row: {}", lines[0]);
        }
    }

    #[test]
    fn damaged_robot_files_write_models_or_name_a_key((_m, text) in mutate::damaged(DEFAULT_ROBOT_TOML)) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("r.toml"), &text).unwrap();
        let (code, _, err) = run(&["--robot", "r.toml", "models", "--out-dir", "m"], dir.path())?;
        prop_assert!(!err.contains("panicked"), "{err}");
        if code == 0 {
            prop_assert!(dir.path().join("m/upsps.urdf").is_file());
        } else {
            prop_assert_eq!(code, 1);
            let lines: Vec<&str> = err.lines().collect();
            prop_assert_eq!(lines.len(), 1, "{:?}", err);
            prop_assert!(lines[0].contains("r.toml"), "names no file: {}", lines[0]);
            prop_assert!(!dir.path().join("m").exists(), "models written for a refused robot");
        }
    }

    #[test]
    fn random_measured_runs_and_outputs_never_destroy_an_input_or_half_write(
        rows in measured_rows(),
        damage in proptest::option::weighted(0.3, (any::<prop::sample::Index>(), 0..9usize, field(0.0))),
        out in output_path(),
        json in proptest::option::of(output_path()),
    ) {
        let mut rows = rows;
        if let Some((row, col, value)) = damage {
            let k = row.index(rows.len());
            let mut f: Vec<String> = rows[k].split(',').map(str::to_string).collect();
            f[col] = value;
            rows[k] = f.join(",");
        }
        let dir = tempfile::tempdir().unwrap();
        let rows: Vec<String> = rows
            .iter()
            .enumerate()
            .map(|(k, r)| r.replacen('T', &format!("{}", k as f64 * 1e-3), 1))
            .collect();
        let csv = format!("t,q0,q1,q2,q3,tau0,tau1,tau2,tau3\n{}\n", rows.join("\n"));
        std::fs::write(dir.path().join("r.csv"), &csv).unwrap();
        let mut args = vec!["identify", "--input", "r.csv", "--cutoff", "0", "--out", out];
        if let Some(j) = json {
            args.extend(["--json", j]);
        }
        let (code, _, err) = run(&args, dir.path())?;
        prop_assert!(!err.contains("panicked"), "{err}");
        prop_assert_eq!(std::fs::read_to_string(dir.path().join("r.csv")).unwrap(), csv);
        let written: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "r.csv")
            .collect();
        if code == 0 {
            prop_assert!(written.len() >= 2, "{written:?}");
        } else {
            prop_assert_eq!(code, 1);
            let lines: Vec<&str> = err.lines().collect();
            prop_assert_eq!(lines.len(), 1, "{:?}", err);
            prop_assert!(
                lines[0].contains("r.csv") || lines[0].contains("--"),
                "names no file or flag: {}",
                lines[0]
            );
            // All or nothing: a refused run leaves no output (temporaries included).
            prop_assert!(written.is_empty(), "left behind: {written:?}");
        }
    }
}

/// An output path: mostly fresh, sometimes the input or another output.
fn output_path() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "id.toml",
        "id.toml",
        "id.json",
        "r.csv",
        "id_friction.toml",
    ])
}

/// A measured run at 1 kHz, rows `T,q0..q3,tau0..tau3` (the time `T` set by the caller):
/// limb lengths moving smoothly about the home pose, forces varying with them.
fn measured_rows() -> impl Strategy<Value = Vec<String>> {
    (
        40..220usize,
        prop::array::uniform4(0.0..0.003f64),
        prop::array::uniform4(0.5..4.0f64),
        prop::array::uniform4(1.0..50.0f64),
    )
        .prop_map(|(n, amp, freq, force)| {
            let home = [0.313, 0.3233, 0.3233, 0.3233];
            (0..n)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    let s = |i: usize| (std::f64::consts::TAU * freq[i] * t + i as f64).sin();
                    let mut f: Vec<String> = vec!["T".to_string()];
                    f.extend((0..4).map(|i| format!("{}", home[i] + amp[i] * s(i))));
                    f.extend(
                        (0..4).map(|i| {
                            format!("{}", if i == 0 { 60.0 } else { 0.0 } + force[i] * s(i))
                        }),
                    );
                    f.join(",")
                })
                .collect()
        })
}
