//! Bad input never panics: each case exits non-zero with a one-line cause that names the file,
//! the key and the allowed range.

use std::path::Path;
use std::process::Command;

fn run(args: &[&str], dir: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts a clean failure whose single stderr line contains every `needle`.
fn assert_fails(args: &[&str], dir: &Path, needles: &[&str]) {
    let (code, _, err) = run(args, dir);
    assert_ne!(code, 0, "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: expected one line, got {err:?}");
    for n in needles {
        assert!(
            lines[0].contains(n),
            "{args:?}: `{n}` not in {:?}",
            lines[0]
        );
    }
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn bad_inputs_fail_with_one_line_causes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("run.mcap").display().to_string();

    assert_fails(
        &["simulate", "--scenario", "nope.toml", "--out", &out],
        d,
        &["nope.toml", "cannot read"],
    );

    let f = write(d, "bad.toml", "duration = [1.0,\n");
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["bad.toml", "malformed TOML"],
    );

    let f = write(d, "unknown.toml", "[plant]\nsubstepz = 2\n");
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["unknown.toml", "substepz"],
    );

    let robot =
        upsps_twin::robot::params::DEFAULT_ROBOT_TOML.replacen("mass = 0.15", "mass = -0.15", 1);
    let f = write(d, "robot.toml", &robot);
    assert_fails(
        &["--robot", &f, "simulate", "--out", &out],
        d,
        &["robot.toml", "central.cylinder_mass", "(0, 10000]"],
    );

    // Ends at phi = 0, where every leg lies in its radial plane: J is singular in yaw.
    let f = write(d, "singular.toml", "duration = 2.0\n[trajectory]\nstart = [0.313, 0.0, 0.0, -10.0]\nend = [0.313, 0.0, 0.0, 0.0]\nduration = 2.0\n");
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["singular pose", "condition number"],
    );

    let f = write(
        d,
        "stroke.toml",
        "[trajectory]\nstart = [0.45, 0.0, 0.0, -10.0]\nend = [0.45, 0.0, 0.0, -10.0]\n",
    );
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["trajectory", "central limb q0", "allowed [0.250, 0.400] m"],
    );

    // A leg driven past its stroke during the run.
    let f = write(d, "stroke_run.toml", "duration = 2.0\n[trajectory]\nstart = [0.313, 0.0, 0.0, -10.0]\nend = [0.39, 20.0, 20.0, -10.0]\nduration = 2.0\n");
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["stroke", "leg"],
    );

    let f = write(
        d,
        "nan.toml",
        "[initial]\nerror = [0.001, nan, 0.001, 0.001]\n",
    );
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &["initial.error", "non-finite"],
    );

    // An unbounded range reads `inf`, not f64::MAX's 309 digits.
    let f = write(
        d,
        "limit.toml",
        "[controller]\nforce_limit = [500.0, -1.0, 500.0, 500.0]\n",
    );
    assert_fails(
        &["simulate", "--scenario", &f, "--out", &out],
        d,
        &[
            "limit.toml",
            "controller.force_limit[1]",
            "is -1; allowed range (0, inf)",
        ],
    );

    let f = write(
        d,
        "study_std.toml",
        "name = \"s\"\nseed = 1\nsamples = 2\n[[factors]]\nkey = \"friction.coulomb\"\ndistribution = \"normal\"\nmean = 1.0\nstd = -0.5\n",
    );
    assert_fails(
        &["study", "--config", &f, "--out", "o"],
        d,
        &[
            "study_std.toml",
            "factors[0] (friction.coulomb).std",
            "(0, inf)",
        ],
    );
    let f = write(
        d,
        "study_n.toml",
        "name = \"s\"\nseed = 1\nsamples = 20000000\n",
    );
    assert_fails(
        &["study", "--config", &f, "--out", "o"],
        d,
        &["study_n.toml", "samples", "[1, 10000000]"],
    );
}

#[test]
fn inverse_dynamics_names_the_bad_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let header = "z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,ddz,ddphi_x,ddphi_y,ddphi_z\n";
    let good = "0.313,0.01,0.02,-0.17,0,0,0,0,0,0,0,0\n";
    let f = write(
        d,
        "states.csv",
        &format!("{header}{good}0.313,abc,0,0,0,0,0,0,0,0,0,0\n"),
    );
    assert_fails(
        &["inverse-dynamics", "--input", &f],
        d,
        &["states.csv", "line 3", "phi_x"],
    );
    let f = write(
        d,
        "singular.csv",
        &format!("{header}{good}0.313,0,0,0,0,0,0,0,0,0,0,0\n"),
    );
    assert_fails(
        &["inverse-dynamics", "--input", &f],
        d,
        &["line 3", "singular"],
    );

    // A good file: one row of forces per state, gravity held by the central limb mostly.
    let f = write(d, "ok.csv", &format!("{header}{good}{good}"));
    let (code, out, err) = run(&["inverse-dynamics", "--input", &f], d);
    assert_eq!(code, 0, "{err}");
    let rows: Vec<&str> = out.lines().collect();
    assert_eq!(rows[0], "tau0,tau1,tau2,tau3");
    assert_eq!(rows.len(), 3);
    let tau: Vec<f64> = rows[1].split(',').map(|v| v.parse().unwrap()).collect();
    let total: f64 = tau.iter().sum();
    assert!(total > 40.0 && total < 80.0, "{tau:?}");
}

/// Runs with standard output closed before the command writes to it (as `| head -1` leaves it
/// once head has its line): (exit code, stderr).
fn run_with_stdout_closed(args: &[&str], dir: &Path) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_upsps-twin"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("waits");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_standard_output_ends_quietly_with_the_files_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&[&str], &str); 4] = [
        (&["simulate", "--out", "run.mcap"], "run.mcap"),
        (
            &["identify", "--input", "run.mcap", "--out", "id.toml"],
            "id_friction.toml",
        ),
        (
            &["replay", "--input", "run.mcap", "--out", "res.mcap"],
            "res.mcap",
        ),
        (
            &[
                "excite",
                "--duration",
                "4",
                "--evaluations",
                "8",
                "--out",
                "e.toml",
            ],
            "e.toml",
        ),
    ];
    for (args, file) in cases {
        let (code, err) = run_with_stdout_closed(args, d);
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert_eq!(code, Some(0), "{args:?}: {err}");
        // Warnings about the estimate may be on stderr; a write error to stdout may not.
        assert!(
            !err.contains("Broken pipe") && !err.contains("error"),
            "{args:?}: {err}"
        );
        assert!(d.join(file).is_file(), "{args:?} did not write {file}");
    }
}
