//! The README's chain end to end, through the CLI: measure (simulate an excitation), identify,
//! study the robot drawn from the identification (`robot_from`), report the probability of
//! meeting a tracking bound with its Wilson interval. On the analytic plant, to stay quick.

#[path = "support/report_study.rs"]
mod report_study;
#[path = "support/twin_cli.rs"]
mod twin_cli;
use report_study::study_from_report;
use twin_cli::twin;

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/scenarios");

#[test]
fn measure_identify_study_report_runs_and_reports_a_probability() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let excite = format!("{SCENARIOS}/identify_excite.toml");
    twin(&[
        "simulate",
        "--scenario",
        &excite,
        "--plant",
        "analytic",
        "--out",
        &p("measured.mcap"),
    ]);
    twin(&[
        "identify",
        "--input",
        &p("measured.mcap"),
        "--out",
        &p("identified.toml"),
        "--json",
        &p("report.json"),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("report.json")).unwrap()).unwrap();
    let keys = report["robot_distribution"]["keys"].as_array().unwrap();
    assert!(!keys.is_empty(), "report.json has a robot distribution");
    let rows = study_from_report(dir.path(), "study", 3, "analytic", 12, 2.0);
    assert_eq!(rows.lines().count(), 13, "12 runs and the header");
    twin(&["study", "report", &p("study"), "--bound", "1e-3"]);
    let md = std::fs::read_to_string(dir.path().join("study/report/report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.starts_with("| analytic | ctc |"))
        .unwrap_or_else(|| panic!("no probability row in\n{md}"));
    // | analytic | ctc | k / 12 | p | [lo, hi] |: p inside its interval, both in [0, 1].
    let cells: Vec<&str> = line.split('|').map(str::trim).collect();
    let p_hat: f64 = cells[4].parse().unwrap();
    let (lo, hi) = cells[5]
        .trim_matches(|c| c == '[' || c == ']')
        .split_once(',')
        .map(|(a, b)| {
            (
                a.trim().parse::<f64>().unwrap(),
                b.trim().parse::<f64>().unwrap(),
            )
        })
        .unwrap();
    assert!(cells[3].ends_with("/ 12"), "{line}");
    assert!(
        (0.0..=p_hat).contains(&lo) && (p_hat..=1.0).contains(&hi),
        "{line}"
    );
    assert!(hi - lo > 0.0, "a 12-run interval has width: {line}");
}

/// A friction estimated at 0 with a spread larger than itself: the report's normal puts half
/// its draws below 0, the study draws only frictions the scenario accepts, the same from the
/// same seed.
#[test]
fn a_friction_estimated_at_zero_gives_no_invalid_rows() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    std::fs::write(
        p("report.json"),
        r#"{"robot_distribution": {"keys": ["friction.coulomb[1]", "friction.viscous[2]",
            "platform.mass"], "mean": [0.0, 0.0, 5.5],
            "covariance": [[25.0, 0.0, 0.0], [0.0, 36.0, 0.0], [0.0, 0.0, 1.0]]}}"#,
    )
    .unwrap();
    let table = |out: &str| study_from_report(dir.path(), out, 5, "analytic", 16, 0.2);
    let rows = table("a");
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c1, v2, failure) = (
        col("friction.coulomb[1]"),
        col("friction.viscous[2]"),
        col("failure"),
    );
    assert_eq!(rows.lines().count(), 17, "16 runs and the header");
    for line in rows.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_ne!(cells[failure], "invalid", "{line}");
        for c in [c1, v2] {
            let v: f64 = cells[c].parse().unwrap();
            assert!(v > 0.0, "a drawn friction of {v}: {line}");
        }
    }
    assert_eq!(rows, table("b"), "the same study drew differently");
}

/// The chain on a frictionless run: identification puts the eight frictions at 0, each limb's
/// Coulomb and viscous terms anti-correlated (whole draws of the report's normal are almost
/// never all >= 0), and the study still draws only valid robots, none of them below 0.
#[test]
fn a_frictionless_run_identified_gives_a_study_without_invalid_rows() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    std::fs::write(
        p("run.toml"),
        format!("base = \"{SCENARIOS}/identify_excite.toml\"\n\n[friction]\nenabled = false\n"),
    )
    .unwrap();
    twin(&[
        "simulate",
        "--scenario",
        &p("run.toml"),
        "--plant",
        "analytic",
        "--out",
        &p("run.mcap"),
    ]);
    twin(&[
        "identify",
        "--input",
        &p("run.mcap"),
        "--out",
        &p("id.toml"),
        "--json",
        &p("report.json"),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("report.json")).unwrap()).unwrap();
    let d = &report["robot_distribution"];
    let keys: Vec<&str> = d["keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    let at_zero = keys
        .iter()
        .zip(d["mean"].as_array().unwrap())
        .filter(|(k, m)| k.starts_with("friction.") && m.as_f64().unwrap() == 0.0)
        .count();
    assert!(at_zero >= 4, "the frictions are not at their bound: {d}");
    let rows = study_from_report(dir.path(), "study", 9, "analytic", 8, 0.2);
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let failure = header.iter().position(|h| *h == "failure").unwrap();
    assert_eq!(rows.lines().count(), 9, "8 runs and the header");
    for line in rows.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_ne!(cells[failure], "invalid", "{line}");
        for (h, c) in header.iter().zip(&cells) {
            if h.starts_with("friction.") {
                assert!(c.parse::<f64>().unwrap() >= 0.0, "{h} = {c}: {line}");
            }
        }
    }
}
