//! Robustness studies (docs/studies.md): deterministic across threads and shards, resumable
//! after kill -9 at any point with identical tables and MCAPs.

mod study_common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use study_common::*;

#[test]
fn same_table_with_one_thread_two_threads_and_three_merged_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("s.toml"), STUDY).unwrap();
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
    // Same rows and same MCAP bytes whatever the threads or the sharding.
    same_outputs(&d.join("one"), &d.join("two"));
    same_outputs(&d.join("one"), &d.join("merged"));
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

/// Starts `study` into `out` and kills it (SIGKILL) once `at` runs are committed.
fn kill_at(d: &Path, out: &str, at: usize) -> usize {
    let mut child = Command::new(BIN)
        .args(["study", "--config", "s.toml", "--out", out, "--jobs", "2"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while done(&d.join(out)) < at && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL: no cleanup runs
    child.wait().unwrap();
    done(&d.join(out))
}

#[test]
fn killed_at_several_points_the_study_resumes_to_identical_tables_and_mcaps() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // 40 runs of 2 s with an MCAP each: long enough to kill part-way.
    let long = STUDY
        .replace("samples = 4", "samples = 10")
        .replace("duration = 0.5", "duration = 2.0")
        .replace("grid = [1.0, 1.05, 1.2]", "grid = [1.0, 1.05, 1.1, 1.2]");
    std::fs::write(d.join("s.toml"), &long).unwrap();
    ok(study(
        d,
        &["--config", "s.toml", "--out", "full", "--jobs", "2"],
    ));

    let mut last = 0;
    for at in [3, 12, 25] {
        let n = kill_at(d, "killed", at);
        assert!((last..40).contains(&n), "killed after {n} runs");
        assert!(
            !d.join("killed/results.csv").exists(),
            "the table is written only at the end"
        );
        last = n;
    }
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "killed", "--jobs", "2"]);
    assert!(ok, "{err}");
    assert!(err.contains("resuming"), "{err}");
    same_outputs(&d.join("full"), &d.join("killed"));
    // No temporary is left behind.
    assert!(run_files(&d.join("killed"))
        .iter()
        .all(|p| !p.to_string_lossy().contains(".tmp-")));

    // A changed study file is refused for the same directory unless forced, naming the change.
    std::fs::write(d.join("s.toml"), long.replace("seed = 9", "seed = 10")).unwrap();
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "killed", "--no-mcap"]);
    assert!(!ok && err.contains("the study file changed"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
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
        (
            STUDY.replace("key = \"mismatch.platform_mass_scale\"", "key = \"seed\""),
            "reserved",
        ),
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
        assert!(!d.join("o").exists(), "case {i} left an output");
    }
    // The negative mass scale says why; the reserved name lists the reserved names.
    let (_, err) = study(d, &["--config", "bad3.toml", "--out", "o"]);
    assert!(err.contains("-0.5") && err.contains("(0, 1000]"), "{err}");
    let (_, err) = study(d, &["--config", "bad5.toml", "--out", "o"]);
    assert!(err.contains("seed") && err.contains("run_id"), "{err}");
}
