//! Resource bounds: a study of 10^7 runs starts at once in memory independent of its size;
//! a grid whose run count overflows is refused. Alone in its file: the peak memory of the
//! child is read with getrusage(RUSAGE_CHILDREN), which covers every child of this process.

mod study_common;

use study_common::*;

#[test]
fn a_ten_million_run_study_starts_in_bounded_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let text = STUDY
        .replace("samples = 4", "samples = 10000000")
        .replace("grid = [1.0, 1.05, 1.2]", "grid = [1.0]")
        .replace("duration = 0.5", "duration = 0.2");
    std::fs::write(d.join("s.toml"), text).unwrap();
    let (ok, out, err) = study_out(
        d,
        &[
            "--config",
            "s.toml",
            "--out",
            "o",
            "--no-mcap",
            "--shard",
            "3/1000",
            "--max-runs",
            "4",
        ],
    );
    assert!(ok, "{err}");
    assert!(err.contains("10000000 runs"), "{err}");
    assert!(out.contains("10000 runs in this shard: 4 ran"), "{out}");
    assert_eq!(done(&d.join("o")), 4);
    assert_eq!(table(&d.join("o")).lines().count(), 5);
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage fills the struct we pass.
    assert_eq!(
        unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru) },
        0
    );
    let peak_mb = ru.ru_maxrss as f64 / 1024.0;
    // A run list of 10^7 entries would take gigabytes.
    assert!(peak_mb < 200.0, "peak RSS {peak_mb:.0} MB");
}

#[test]
fn a_grid_whose_run_count_overflows_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mut text = String::from("name = \"huge\"\nseed = 1\n");
    let keys = (0..4)
        .map(|i| format!("controller.kp[{i}]"))
        .chain((0..4).map(|i| format!("controller.kd[{i}]")))
        .chain((0..4).map(|i| format!("initial.error[{i}]")))
        .chain(
            [
                "force_amplitude",
                "force_frequency",
                "torque_amplitude",
                "torque_frequency",
            ]
            .map(|k| format!("disturbance.{k}")),
        );
    for k in keys {
        let grid: Vec<String> = (1..=16).map(|v| format!("{:?}", v as f64 * 1e-3)).collect();
        text += &format!("[[factors]]\nkey = \"{k}\"\ngrid = [{}]\n", grid.join(", "));
    }
    std::fs::write(d.join("s.toml"), text).unwrap();
    let (ok, err) = study(d, &["--config", "s.toml", "--out", "o"]);
    assert!(!ok, "accepted");
    assert!(
        err.contains("factors") && err.contains("1000000000"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!d.join("o").exists());
}
