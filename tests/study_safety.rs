//! Studies never mix, lose or corrupt results: the directory lock, the fingerprint of the
//! resolved study, damaged run files, merge and report from the stored study, batch-system
//! shards, and draws outside the allowed range.

mod study_common;

use std::process::Command;
use std::time::Duration;

use study_common::*;

#[test]
fn a_second_study_on_the_same_directory_is_refused_naming_the_holder() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let long = STUDY.replace("duration = 0.5", "duration = 5.0");
    std::fs::write(d.join("s.toml"), long).unwrap();
    let args = [
        "--config",
        "s.toml",
        "--out",
        "o",
        "--jobs",
        "1",
        "--no-mcap",
    ];
    let mut first = spawn_until(d, &args, Duration::from_secs(60), || {
        d.join("o/study.json").exists()
    });
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "o", "--no-mcap"]);
    let still_running = first.try_wait().unwrap().is_none();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(still_running, "the first study ended before the check");
    assert!(!ok, "the second study was accepted");
    assert!(
        err.contains("in use") && err.contains(&format!("pid {}", first.id())),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // The kernel dropped the killed holder's lock: the directory resumes.
    ok_run(
        d,
        &[
            "--config",
            "s.toml",
            "--out",
            "o",
            "--no-mcap",
            "--max-runs",
            "1",
        ],
    );
}

fn ok_run(d: &std::path::Path, args: &[&str]) -> String {
    let (ok, err) = study(d, args);
    assert!(ok, "{err}");
    err
}

#[test]
fn a_truncated_run_file_is_redone_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("s.toml"), STUDY).unwrap();
    ok_run(d, &["--config", "s.toml", "--out", "a"]);
    ok_run(d, &["--config", "s.toml", "--out", "b"]);
    let victim = d.join("b/runs/00002-analytic-ctc.json");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let err = ok_run(d, &["--config", "s.toml", "--out", "b"]);
    let warn = err
        .lines()
        .position(|l| l.starts_with("warning") && l.contains("00002-analytic-ctc.json"))
        .unwrap_or_else(|| panic!("no warning: {err}"));
    let progress = err.lines().position(|l| l.contains("runs done")).unwrap();
    assert!(warn < progress, "{err}");
    same_outputs(&d.join("a"), &d.join("b"));
}

#[test]
fn a_changed_base_or_robot_is_refused_and_merge_and_report_use_the_stored_study() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("in")).unwrap();
    let base = "duration = 0.4\n[disturbance]\nforce_amplitude = 1.0\n";
    std::fs::write(d.join("in/base.toml"), base).unwrap();
    let text = STUDY
        .replace("[scenario]\nduration = 0.5\n", "")
        .replace("seed = 9", "seed = 9\nbase = \"base.toml\"");
    std::fs::write(d.join("in/s.toml"), text).unwrap();
    for i in 0..2 {
        ok_run(
            d,
            &[
                "--config",
                "in/s.toml",
                "--out",
                &format!("s{i}"),
                "--shard",
                &format!("{i}/2"),
            ],
        );
    }
    // The changed base is refused, naming it; so is another robot file.
    std::fs::write(d.join("in/base.toml"), base.replace("0.4", "0.3")).unwrap();
    let (ok, err) = study(
        d,
        &["--config", "in/s.toml", "--out", "s0", "--shard", "0/2"],
    );
    assert!(!ok && err.contains("the base scenario changed"), "{err}");
    std::fs::write(d.join("in/base.toml"), base).unwrap();
    let robot = upsps_twin::robot::params::DEFAULT_ROBOT_TOML.replace("mass = 5.5", "mass = 5.6");
    std::fs::write(d.join("r.toml"), robot).unwrap();
    let out = Command::new(BIN)
        .args([
            "--robot",
            "r.toml",
            "study",
            "--config",
            "in/s.toml",
            "--out",
            "s0",
            "--shard",
            "0/2",
        ])
        .current_dir(d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("the robot file changed"),
        "{err}"
    );
    // Results of another binary are refused (here: its recorded version edited).
    let meta = std::fs::read_to_string(d.join("s1/study.json")).unwrap();
    let edited = meta.replace("\"binary\": \"", "\"binary\": \"0.0.0+old-");
    assert_ne!(meta, edited);
    std::fs::write(d.join("s1/study.json"), &edited).unwrap();
    let (ok, err) = study(
        d,
        &["--config", "in/s.toml", "--out", "s1", "--shard", "1/2"],
    );
    assert!(!ok && err.contains("the binary changed"), "{err}");
    std::fs::write(d.join("s1/study.json"), &meta).unwrap();
    // Another shard split into the same directory is refused too.
    let (ok, err) = study(
        d,
        &["--config", "in/s.toml", "--out", "s0", "--shard", "1/2"],
    );
    assert!(!ok && err.contains("shard"), "{err}");

    // Merge and report read only the stored study: the inputs may be gone.
    std::fs::remove_dir_all(d.join("in")).unwrap();
    ok_run(d, &["merge", "s0", "s1", "--out", "all"]);
    assert_eq!(table(&d.join("all")).lines().count(), 13);
    ok_run(d, &["report", "all"]);

    // Merging into a directory of another study, or into a foreign non-empty one, is refused
    // and leaves it alone.
    std::fs::write(d.join("other.toml"), STUDY.replace("seed = 9", "seed = 8")).unwrap();
    ok_run(
        d,
        &["--config", "other.toml", "--out", "other", "--no-mcap"],
    );
    let before = table(&d.join("other"));
    let (ok, err) = study(d, &["merge", "s0", "s1", "--out", "other"]);
    assert!(!ok && err.contains("another study"), "{err}");
    assert_eq!(before, table(&d.join("other")));
    std::fs::create_dir(d.join("junk")).unwrap();
    std::fs::write(d.join("junk/notes.txt"), "mine").unwrap();
    let (ok, err) = study(d, &["merge", "s0", "s1", "--out", "junk"]);
    assert!(!ok && err.contains("not empty"), "{err}");
    // Shards of different studies are refused.
    let (ok, err) = study(d, &["merge", "s0", "other", "--out", "mixed"]);
    assert!(!ok && err.contains("different studies"), "{err}");
    assert!(!d.join("mixed/results.csv").exists());
}

#[test]
fn the_report_names_missing_runs_and_the_bound_probability() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // Runs over 1 s, so that the metric the bound reads exists.
    let study = STUDY.replace("duration = 0.5", "duration = 1.5");
    assert_ne!(study, STUDY);
    std::fs::write(d.join("s.toml"), study).unwrap();
    ok_run(
        d,
        &[
            "--config",
            "s.toml",
            "--out",
            "p",
            "--jobs",
            "1",
            "--max-runs",
            "5",
            "--no-mcap",
        ],
    );
    assert_eq!(done(&d.join("p")), 5);
    let (ok, md, err) = study_out(d, &["report", "p", "--bound", "1e-3"]);
    assert!(ok, "{err}");
    assert!(
        md.contains("7 runs missing") && md.contains("00005-analytic-ctc"),
        "{md}"
    );
    let file = std::fs::read_to_string(d.join("p/report/report.md")).unwrap();
    assert!(file.contains("7 runs missing"), "{file}");
    // The bound's count, from the table: every axis's max error after 1 s below 1e-3.
    let t = table(&d.join("p"));
    let header: Vec<&str> = t.lines().next().unwrap().split(',').collect();
    let cols: Vec<usize> = (0..header.len())
        .filter(|i| header[*i].ends_with("_max_abs_error_after_1s"))
        .collect();
    let done_col = header.iter().position(|h| *h == "completed").unwrap();
    let met = t
        .lines()
        .skip(1)
        .filter(|l| {
            let c: Vec<&str> = l.split(',').collect();
            c[done_col] == "true"
                && cols
                    .iter()
                    .all(|i| c[*i].parse::<f64>().is_ok_and(|v| v < 1e-3))
        })
        .count();
    assert!(md.contains(&format!("| {met} / 5 |")), "{md}");
    assert!(md.contains("Wilson"), "{md}");

    // Runs that end before 1 s have no figure after 1 s (null, not 0): the bound cannot be
    // evaluated on them, and the report says so instead of p = 0.
    std::fs::write(d.join("short.toml"), STUDY).unwrap();
    ok_run(
        d,
        &[
            "--config",
            "short.toml",
            "--out",
            "q",
            "--jobs",
            "1",
            "--max-runs",
            "2",
            "--no-mcap",
        ],
    );
    let row = std::fs::read_to_string(d.join("q/runs/00000-analytic-ctc.json")).unwrap();
    assert!(
        row.replace([' ', '\n'], "")
            .contains("\"std_after_1s\":null"),
        "{row}"
    );
    let (ok, md, err) = study_out(d, &["report", "q", "--bound", "1e-3"]);
    assert!(ok, "{err}");
    assert!(md.contains("cannot be evaluated"), "{md}");
    assert!(!md.contains("| 0 / 2 |"), "{md}");
}

#[test]
fn batch_shard_variables_need_their_count() {
    use upsps_twin::experiments::study::Shard;
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let e = Shard::from_vars(env(&[("SLURM_ARRAY_TASK_ID", "3")])).unwrap_err();
    assert!(e.to_string().contains("SLURM_ARRAY_TASK_COUNT"), "{e}");
    let e = Shard::from_vars(env(&[("JOB_COMPLETION_INDEX", "0")])).unwrap_err();
    assert!(e.to_string().contains("UPSPS_SHARD_COUNT"), "{e}");
    let e = Shard::from_vars(env(&[
        ("SLURM_ARRAY_TASK_ID", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]))
    .unwrap_err();
    assert!(e.to_string().contains("SLURM_ARRAY_TASK_ID=4"), "{e}");
    let s = Shard::from_vars(env(&[
        ("JOB_COMPLETION_INDEX", "2"),
        ("UPSPS_SHARD_COUNT", "5"),
    ]));
    assert_eq!(s, Ok(Some(Shard { index: 2, count: 5 })));
    assert_eq!(Shard::from_vars(env(&[])), Ok(None));
}

#[test]
fn draws_outside_the_allowed_range_and_drawn_robots_are_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A mass scale of N(1, 0.6): some draws are negative, which no run may use.
    let text = STUDY.replace("samples = 4", "samples = 12").replace(
        "grid = [1.0, 1.05, 1.2]",
        "distribution = \"normal\"\nmean = 1.0\nstd = 0.6",
    ) + "robot_from = \"ident.json\"\n";
    // robot_from must precede the tables: put it at the top.
    let text = format!(
        "robot_from = \"ident.json\"\n{}",
        text.replace("robot_from = \"ident.json\"\n", "")
    );
    let ident = r#"{"method": "test", "robot_distribution": {
        "keys": ["platform.mass", "platform.com[2]", "friction.viscous"],
        "mean": [5.5, 0.0, 5.0],
        "covariance": [[4.0, 0.0, 0.0], [0.0, 1e-6, 0.0], [0.0, 0.0, 1.0]]}}"#;
    std::fs::write(d.join("s.toml"), text).unwrap();
    std::fs::write(d.join("ident.json"), ident).unwrap();
    ok_run(d, &["--config", "s.toml", "--out", "o", "--no-mcap"]);
    let t = table(&d.join("o"));
    assert_eq!(t.lines().count(), 13, "{t}");
    let header: Vec<&str> = t.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (scale, mass, fail) = (
        col("mismatch.platform_mass_scale"),
        col("platform.mass"),
        col("failure"),
    );
    let rows: Vec<Vec<&str>> = t.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let invalid: Vec<&Vec<&str>> = rows.iter().filter(|r| r[fail] == "invalid").collect();
    // Exactly the rows with a negative scale are invalid: the drawn robot is truncated to the
    // robot checks (a mass of N(5.5, 2^2) is never <= 0), a factor's draw is not.
    let expect = rows
        .iter()
        .filter(|r| r[scale].parse::<f64>().unwrap() <= 0.0)
        .count();
    assert!(expect > 0, "no draw left the range: {t}");
    assert_eq!(invalid.len(), expect, "{t}");
    assert!(
        rows.iter().all(|r| r[mass].parse::<f64>().unwrap() > 0.0),
        "{t}"
    );
    // The drawn masses differ between samples; the report is stored with the study.
    let masses: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[mass]).collect();
    assert!(masses.len() > 6, "{masses:?}");
    assert_eq!(
        std::fs::read_to_string(d.join("o/resolved/robot_from.json")).unwrap(),
        ident
    );
    // A changed report is a changed study.
    std::fs::write(d.join("ident.json"), ident.replace("5.5", "5.4")).unwrap();
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "o", "--no-mcap"]);
    assert!(!ok && err.contains("robot_from"), "{err}");
}
