//! The figures the pages quote, recomputed or checked against their source (CONTRIBUTING.md,
//! "Docs as tests"): the README's results against `simulate`, and the prose of a page against
//! the console output it shows (which tests/docs.rs checks against the commands). docs/ga.md's
//! figures: tests/docs_ga.rs.

#[path = "support/doc_pages.rs"]
#[allow(dead_code)] // each test file uses its own part
mod doc_pages;
use doc_pages::*;

use std::path::Path;
use std::process::Command;

#[test]
fn readme_first_command_writes_the_run_and_prints_the_results_figures() {
    // `cargo run --release -- simulate` is this binary with no flag, from the repository root.
    let dir = tempfile::tempdir().unwrap();
    let (ok, out) = run_in(dir.path(), &["simulate"]);
    assert!(ok, "{out}");
    let (ok, inspected) = run_in(dir.path(), &["inspect", "run.mcap"]);
    assert!(ok && inspected.contains("finalised yes"), "{inspected}");
    let max = axis_column(&out, 2);
    assert_eq!(max.len(), 4, "a table per axis: {out}");
    let e = |v: f64| format!("{v:.1e}").replace("e-", "e-");
    let tau = number_after(&out, "peak |tau| =");
    let quoted = format!(
        "max |e| after 1 s of {} m (z), {} / {} / {} rad (phi_x / phi_y / phi_z), peak |tau| {:.0} N",
        e(max[0]),
        e(max[1]),
        e(max[2]),
        e(max[3]),
        tau
    );
    let readme = prose("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(readme.contains(&quoted), "README.md should say {quoted:?}");
    // docs/model.md quotes the run's largest cond(J) beside the captions' reading.
    let cond = number_after(&out, "max cond(J) =");
    let quoted = format!("({:.2e} with `robot.toml`)", cond);
    assert!(
        prose("docs/model.md").contains(&quoted),
        "model.md: {quoted}"
    );
}

#[test]
fn model_md_paper_variant_figures_hold() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let o = Command::new(BIN)
            .args(["simulate", "--variant", "paper", "--out"])
            .arg(dir.path().join("r.mcap"))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr),
        )
    };
    let (ok, out) = run(&[]);
    assert!(!ok, "{out}");
    assert!(
        out.contains("at t = 0.442 s") && out.contains("outside its stroke"),
        "{out}"
    );
    let peak: f64 = out
        .split("peak |tau| = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!((peak / 1e5).round() / 10.0, 2.7, "{out}");
    let (ok, out) = run(&["--controller", "ga-ctc"]);
    assert!(ok, "{out}");
    let worst = out
        .lines()
        .filter(|l| l.starts_with("z ") || l.starts_with("phi_"))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(worst < 5.4e-5, "{out}");
    let text = std::fs::read_to_string(Path::new(ROOT).join("docs/model.md")).unwrap();
    let text = text.replace('\n', " ");
    for quoted in [
        "at t = 0.442 s after a peak force of 2.7 MN",
        "under 5.4e-5 after 1 s",
    ] {
        assert!(text.contains(quoted), "model.md no longer says {quoted:?}");
    }
}

#[test]
fn model_md_captions_figure_is_its_console_output() {
    let text = page("docs/model.md");
    let out = console_output(&text, "--robot models/robot_captions.toml simulate");
    let quoted = format!(
        "its largest cond(J) is {:.2e}",
        number_after(&out, "max cond(J) =")
    );
    assert!(
        prose("docs/model.md").contains(&quoted),
        "model.md should say {quoted:?}"
    );
}

#[test]
fn the_requirements_the_binary_prints_are_the_validation_requirements() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, out) = run_in(dir.path(), &["validate", "--print-requirements"]);
    assert!(ok, "{out}");
    assert_eq!(out, page("validation/requirements.txt"));
}

#[test]
fn performance_md_identification_table_is_its_console_output() {
    let text = page("docs/performance.md");
    let row = |name: &str| -> Vec<String> {
        text.lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row {name}"))
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    // Columns: figure, truth, rapier default (2), rapier multibody (3), analytic (4), bound. The
    // truth is the nominal platform with the proof plant's mismatch.
    let plant: toml::Table = toml::from_str(&page("models/scenarios/identify_plant.toml")).unwrap();
    let robot: toml::Table = toml::from_str(&page("models/robot.toml")).unwrap();
    let num = |v: &toml::Value| v.as_float().unwrap();
    let m = &plant["mismatch"];
    let payload = num(&m["payload_mass"]);
    let truth_mass = num(&robot["platform"]["mass"]) * num(&m["platform_mass_scale"]) + payload;
    let at = m["payload_position"].as_array().unwrap();
    let truth: Vec<f64> = at
        .iter()
        .map(|c| 1e3 * payload * num(c) / truth_mass)
        .collect();
    assert_eq!(row("platform mass")[1], format!("{truth_mass:.3} kg"));
    assert_eq!(
        row("centre of mass (mm)")[1],
        format!("({:.2}, {:.2}, {:.2})", truth[0], truth[1], truth[2])
    );
    let runs = [
        (
            2,
            "identify --input e.mcap --validate v.mcap --out rapier.toml",
            "rapier",
        ),
        (
            3,
            "identify --input mb_e.mcap --validate mb_v.mcap --out multibody.toml",
            "multibody",
        ),
        (
            4,
            "identify --input a_e.mcap --validate a_v.mcap --out analytic.toml",
            "analytic",
        ),
    ];
    let mut worst_mass = 0.0f64;
    let said = prose("docs/performance.md");
    for (col, command, out_stem) in runs {
        let out = console_output(&text, command);
        // The prose's cutoff and sample count (the timing section's run is the rapier one).
        let cutoff = format!("{:.1} Hz", number_after(&out, "cutoff"));
        assert!(said.contains(&format!("chosen from the data is {cutoff} on every run")));
        let n = number_after(&out, "identified") as u64;
        let samples = format!(
            "({} {:03} samples after the filter's edges",
            n / 1000,
            n % 1000
        );
        assert!(
            said.contains(&samples),
            "performance.md should say {samples:?}"
        );
        let friction: toml::Table = toml::from_str(&page(&format!(
            "docs/performance.out/{out_stem}_friction.toml"
        )))
        .unwrap();
        let limbs = |k: &str| -> Vec<f64> {
            friction["friction"][k]
                .as_array()
                .unwrap()
                .iter()
                .map(num)
                .collect()
        };
        let mass = number_after(&out, "platform");
        worst_mass = worst_mass.max(100.0 * (mass / truth_mass - 1.0).abs());
        assert_eq!(
            row("platform mass")[col],
            format!("{mass:.4} kg ({:+.3} %)", 100.0 * (mass / truth_mass - 1.0)),
            "{out_stem}"
        );
        let com: Vec<f64> = out
            .split("COM [")
            .nth(1)
            .unwrap()
            .split(']')
            .next()
            .unwrap()
            .split(',')
            .map(|v| v.trim().parse::<f64>().unwrap() * 1e3)
            .collect();
        let off = com
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert_eq!(
            row("centre of mass (mm)")[col],
            format!("({:.2}, {:.2}, {:.2}): {off:.2} mm", com[0], com[1], com[2]),
            "{out_stem}"
        );
        let cells = |v: &[f64], truth: f64| {
            let worst = v
                .iter()
                .copied()
                .max_by(|a, b| (a - truth).abs().total_cmp(&(b - truth).abs()))
                .unwrap();
            let list: Vec<String> = v.iter().map(|x| format!("{x:.2}")).collect();
            format!(
                "{} ({:+.1} %)",
                list.join(", "),
                100.0 * (worst / truth - 1.0)
            )
        };
        let f = &plant["friction"];
        assert_eq!(
            row("Coulomb per limb (N)")[col],
            cells(&limbs("coulomb"), num(&f["coulomb"])),
            "{out_stem}"
        );
        assert_eq!(
            row("viscous per limb (N s/m)")[col],
            cells(&limbs("viscous"), num(&f["viscous"])),
            "{out_stem}"
        );
        let validation = number_after(&out, "validation residual");
        assert_eq!(
            row("validation residual")[col],
            format!("{validation:.2} % RMS"),
            "{out_stem}"
        );
    }
    // The README's line on it.
    let quoted = format!("**Identification vs known plants**: mass {worst_mass:.2} %");
    assert!(
        prose("README.md").contains(&quoted),
        "README.md should say {quoted:?}"
    );
}

#[test]
fn rapier_md_closed_loop_rows_are_its_console_output() {
    let text = page("docs/rapier.md");
    let cell = |case: &str, col: usize| -> String {
        text.lines()
            .find(|l| l.starts_with(&format!("| {case}")))
            .unwrap_or_else(|| panic!("rapier.md has no row {case:?}"))
            .trim_matches('|')
            .split('|')
            .nth(col)
            .unwrap()
            .trim()
            .to_string()
    };
    let run = |command: &str| console_output(&text, command);
    let (default, multibody) = (
        run("simulate --plant rapier"),
        run("simulate --scenario models/scenarios/rapier_multibody.toml"),
    );
    let (matched, matched_analytic) = (
        run("simulate --scenario matched.toml --plant rapier"),
        run("simulate --scenario matched.toml"),
    );
    let errors = |out: &str| {
        let e = axis_column(out, 2);
        format!(
            "{:.2e} m / {:.1e} / {:.1e} / {:.1e} rad",
            e[0], e[1], e[2], e[3]
        )
    };
    let closure = |out: &str| format!("{:.0e} m", number_after(out, "loop-closure error ="));
    let friction_row = "closed loop, CTC, default friction and disturbance";
    assert_eq!(
        cell(friction_row, 1),
        format!(
            "stable: {}; loops closed to {}",
            errors(&default),
            closure(&default)
        )
    );
    // The multibody preset against the analytic plant's run (ga.md's CTC rows, checked there).
    let analytic: Vec<f64> = page("docs/ga.md")
        .lines()
        .filter(|l| l.starts_with("| ctc |"))
        .take(4)
        .map(|l| l.split('|').nth(4).unwrap().trim().parse().unwrap())
        .collect();
    let worst = axis_column(&multibody, 2)
        .iter()
        .zip(&analytic)
        .map(|(m, a)| (m / a - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "multibody vs analytic: {worst}");
    assert_eq!(
        cell(friction_row, 2),
        format!(
            "within 2 % of the analytic plant on every axis: {}",
            errors(&multibody)
        )
    );
    let e = axis_column(&matched, 2);
    let one: Vec<String> = e.iter().map(|v| format!("{v:.1e}")).collect();
    assert!(one.iter().all(|v| *v == one[0]), "{one:?}");
    assert_eq!(
        cell("closed loop, CTC, matched, no friction or disturbance", 1),
        format!(
            "{} on every axis (the analytic plant: {:.2e}, the CTC's own slow decay); loops closed to {}",
            one[0],
            axis_column(&matched_analytic, 2)[0],
            closure(&matched)
        )
    );
}

#[test]
fn excitation_md_replay_accuracy_is_its_console_output() {
    let text = page("docs/excitation.md");
    let out = console_output(&text, "replay --input exact4.mcap");
    let r = number_after(&out, "rms relative residual:");
    assert!(r < 2e-3, "the bound of tests/replay.rs: {r}");
    let quoted = format!("measured {r:.1e} on a 4-s run of the paper's move");
    assert!(
        prose("docs/excitation.md").contains(&quoted),
        "excitation.md should say {quoted:?}"
    );
}

#[test]
fn performance_md_oracle_robot_is_the_proof_plant() {
    // `plant.toml` of the oracle comparison: the nominal robot with identify_plant.toml's
    // mismatch applied, as the plant has it.
    let scenario = upsps_twin::run::scenario::Scenario::load(
        &Path::new(ROOT).join("models/scenarios/identify_plant.toml"),
    )
    .unwrap();
    let plant = scenario
        .mismatch
        .apply(&upsps_twin::robot::RobotParams::default());
    let file = Path::new(ROOT).join("docs/performance.in/plant.toml");
    let shipped = upsps_twin::robot::RobotParams::load(&file).ok();
    assert!(
        shipped.as_ref() == Some(&plant),
        "docs/performance.in/plant.toml should be:\n{}",
        toml::to_string(&plant).unwrap()
    );
}

#[test]
fn performance_md_oracle_table_is_its_console_output() {
    let text = page("docs/performance.md");
    // max |e| after 1 s (the fifth column) of a compare's rows for one contender.
    let max = |command: &str, ctrl: &str| -> Vec<f64> {
        console_output(&text, command)
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>())
            .filter(|w| w.get(1) == Some(&ctrl))
            .map(|w| w[4].parse().unwrap())
            .collect()
    };
    let tail =
        "--plant rapier --identified plant.toml --friction plant_friction.json --out out/oracle";
    let quiet = format!("compare --scenario oracle.toml {tail}");
    let disturbed = format!("compare --scenario oracle_disturbed.toml {tail}_disturbed");
    let impulse = format!("compare --scenario models/scenarios/identify_plant.toml {tail}_impulse");
    let row = |e: Vec<f64>| {
        assert_eq!(e.len(), 4);
        e.iter()
            .map(|v| format!("{v:.2e}"))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    for (name, e) in [
        (
            "nominal model, no friction compensation",
            max(&quiet, "ctc-nominal"),
        ),
        (
            "the plant's parameters, friction compensated",
            max(&quiet, "ctc-identified"),
        ),
        (
            "the same, with the paper's disturbance and e0: nominal",
            max(&disturbed, "ctc-nominal"),
        ),
        (
            "the same, with the paper's disturbance and e0: plant's parameters",
            max(&disturbed, "ctc-identified"),
        ),
    ] {
        let line = format!("| {name} | {} |", row(e));
        assert!(
            text.contains(&line),
            "performance.md should have the row {line:?}"
        );
    }
    let gains: Vec<String> = max(&impulse, "ctc-nominal")
        .iter()
        .zip(max(&impulse, "ctc-identified"))
        .map(|(n, i)| sig2(n / i).trim_end_matches(".0").to_string() + "x")
        .collect();
    let quoted = format!(
        "the same oracle gains {}, {}, {} and {} (z, phi_x, phi_y, phi_z)",
        gains[0], gains[1], gains[2], gains[3]
    );
    assert!(
        prose("docs/performance.md").contains(&quoted),
        "performance.md should say {quoted:?}"
    );
}

#[test]
fn readme_results_are_the_figures_of_the_pages_they_cite() {
    // The README quotes what the benchmark, the MuJoCo checks and the full Monte Carlo study
    // measured (not run here: CONTRIBUTING.md, "Docs as tests"); it must quote the pages'
    // current figures. (page, the page's cell or phrase, the README's phrase)
    let cited = [
        (
            "docs/studies.md",
            "| CTC (Table III) | **61.5 %**",
            "CTC fails in 61.5 % of the runs",
        ),
        ("docs/studies.md", "| GA-CTC | **0 %**", "GA-CTC in none"),
        (
            "docs/validation.md",
            "| 2.4e-13 | 1e-6 |",
            "agrees with MuJoCo to 2.4e-13 (relative, 200 states; bound 1e-6)",
        ),
        (
            "docs/performance.md",
            "| **9.1x faster** [",
            "model evaluation 9.1x faster than `mj_inverse`",
        ),
        (
            "docs/performance.md",
            "| **12.5x faster** [",
            "the analytic plant period 12.5x faster than an RK4 `mj_step`",
        ),
        (
            "docs/performance.md",
            "| 26.5 / 26.5 ms: 377x real time,",
            "a 10-s CTC run in 27 ms (377x real time)",
        ),
        (
            "docs/performance.md",
            "| **5.9x slower** [",
            "the rapier plant period is 5.9x slower than an implicitfast `mj_step`",
        ),
        (
            "docs/performance.md",
            "ms: 18x real time, 1.8 runs/s/core",
            "rapier + CTC runs at 18x real time",
        ),
    ];
    let readme = prose("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for (source, there, here) in cited {
        assert!(
            page(source).contains(there),
            "{source} no longer has {there:?}"
        );
        assert!(
            readme.contains(here),
            "README.md should say {here:?} ({source})"
        );
    }
}
