//! Robustness studies (docs/studies.md): deterministic across threads and shards, resumable
//! after a kill, and strict about bad study files.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");

/// 12 runs of 0.5 s: a grid and a distribution, two plants' worth of seeds.
const STUDY: &str = r#"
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

fn study(dir: &Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(BIN)
        .arg("study")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("results.csv")).unwrap()
}

#[test]
fn same_table_with_one_thread_two_threads_and_three_merged_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("s.toml"), STUDY).unwrap();
    let ok = |r: (bool, String)| assert!(r.0, "{}", r.1);
    ok(study(
        d,
        &["--config", "s.toml", "--out", "one", "--jobs", "1"],
    ));
    ok(study(
        d,
        &["--config", "s.toml", "--out", "two", "--jobs", "2"],
    ));
    for i in 0..3 {
        ok(study(
            d,
            &[
                "--config",
                "s.toml",
                "--out",
                &format!("shard{i}"),
                "--shard",
                &format!("{i}/3"),
            ],
        ));
    }
    // A missing shard is refused; then all three merge.
    let (okm, err) = study(d, &["merge", "shard0", "shard1", "--out", "merged"]);
    assert!(!okm && err.contains("missing"), "{err}");
    let (okm, err) = study(d, &["merge", "shard0", "shard0", "--out", "merged"]);
    assert!(!okm && err.contains("overlap"), "{err}");
    ok(study(
        d,
        &["merge", "shard0", "shard1", "shard2", "--out", "merged"],
    ));

    let one = table(&d.join("one"));
    assert_eq!(one.lines().count(), 13, "{one}");
    assert_eq!(one, table(&d.join("two")));
    assert_eq!(one, table(&d.join("merged")));
    // Each shard holds a third.
    assert_eq!(table(&d.join("shard1")).lines().count(), 5);
    // The factor values are in the table and differ between samples.
    let header: Vec<&str> = one.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "disturbance.force_amplitude")
        .unwrap();
    let vals: std::collections::BTreeSet<String> = one
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().to_string())
        .collect();
    assert!(vals.len() >= 4, "{vals:?}");

    // The report summarises per plant and controller and draws plots.
    let (okr, err) = study(d, &["report", "one"]);
    assert!(okr, "{err}");
    assert!(d.join("one/report/report.md").exists());
    assert!(d.join("one/report/box_max_abs_tau.png").exists());
}

#[test]
fn a_killed_study_resumes_to_the_same_table() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // 40 runs of 3 s: long enough to kill part-way.
    let long = STUDY
        .replace("samples = 4", "samples = 10")
        .replace("duration = 0.5", "duration = 3.0")
        .replace("grid = [1.0, 1.05, 1.2]", "grid = [1.0, 1.05, 1.1, 1.2]");
    std::fs::write(d.join("s.toml"), &long).unwrap();
    let (ok, err) = study(
        d,
        &[
            "--config",
            "s.toml",
            "--out",
            "full",
            "--jobs",
            "2",
            "--no-mcap",
        ],
    );
    assert!(ok, "{err}");

    let mut child = Command::new(BIN)
        .args([
            "study",
            "--config",
            "s.toml",
            "--out",
            "killed",
            "--jobs",
            "2",
            "--no-mcap",
        ])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let runs = d.join("killed/runs");
    let t0 = Instant::now();
    let done = |runs: &Path| {
        std::fs::read_dir(runs)
            .map(|r| {
                r.flatten()
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0)
    };
    while done(&runs) < 5 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = done(&runs);
    assert!((5..40).contains(&partial), "killed after {partial} runs");
    assert!(
        !d.join("killed/results.csv").exists(),
        "the table is written only at the end"
    );

    let (ok, err) = study(
        d,
        &[
            "--config",
            "s.toml",
            "--out",
            "killed",
            "--jobs",
            "2",
            "--no-mcap",
        ],
    );
    assert!(ok, "{err}");
    assert!(err.contains("resuming"), "{err}");
    assert_eq!(table(&d.join("full")), table(&d.join("killed")));

    // A changed study file is refused for the same directory unless forced.
    std::fs::write(d.join("s.toml"), long.replace("seed = 9", "seed = 10")).unwrap();
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "killed", "--no-mcap"]);
    assert!(!ok && err.contains("different study"), "{err}");
}

#[test]
fn bad_study_files_are_refused_naming_the_factor() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let cases = [
        (
            STUDY.replace(
                "mismatch.platform_mass_scale",
                "mismatch.platform_mass_scael",
            ),
            "mismatch.platform_mass_scael",
        ),
        (
            STUDY.replace("grid = [1.0, 1.05, 1.2]", "grid = []"),
            "empty grid",
        ),
        (
            STUDY.replace("low = 0.0\nhigh = 4.0", "low = 4.0\nhigh = 4.0"),
            "empty range",
        ),
        (
            STUDY.replace("grid = [1.0, 1.05, 1.2]", "grid = [1.0, -0.5]"),
            "mismatch.platform_mass_scale",
        ),
        (STUDY.replace("samples = 4", ""), "samples"),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let f = format!("bad{i}.toml");
        std::fs::write(d.join(&f), text).unwrap();
        let (ok, err) = study(d, &["--config", &f, "--out", "o"]);
        assert!(!ok, "case {i} accepted");
        assert!(
            err.contains(needle) && err.contains(&f) && !err.contains("panicked"),
            "case {i}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "case {i}: {err}");
    }
    // The negative mass scale says why.
    let (_, err) = study(d, &["--config", "bad3.toml", "--out", "o"]);
    assert!(err.contains("-0.5") && err.contains("(0, 1000]"), "{err}");
}
