//! The figures the pages quote, recomputed or checked against their source (CONTRIBUTING.md,
//! "Docs as tests"): the README's results against `simulate` and `compare`, docs/ga.md's tables
//! against a fresh `compare`, and the prose of a page against the console output it shows
//! (which tests/docs.rs checks against the commands).

use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");

fn page(name: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(name)).unwrap()
}

/// The page's text with its line breaks as spaces (a quoted phrase may wrap).
fn prose(name: &str) -> String {
    page(name).replace('\n', " ")
}

/// The output a page shows for `$ upsps-twin <command>` in its console blocks.
fn console_output(text: &str, command: &str) -> String {
    let prompt = format!("$ upsps-twin {command}");
    let mut lines = text.lines().skip_while(|l| l.trim_end() != prompt);
    assert!(lines.next().is_some(), "no console command `{prompt}`");
    lines
        .take_while(|l| !l.starts_with("$ ") && !l.starts_with("```"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Runs the binary in `dir`: (success, stdout + stderr).
fn run_in(dir: &Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    (o.status.success(), out)
}

/// Column `col` (0 = the axis name) of the axis rows of a `simulate` or `inspect` table.
fn axis_column(out: &str, col: usize) -> Vec<f64> {
    out.lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with("z ") || l.starts_with("phi_"))
        .map(|l| l.split_whitespace().nth(col).unwrap().parse().unwrap())
        .collect()
}

/// The number after `key` in `text`.
fn number_after(text: &str, key: &str) -> f64 {
    let rest = text
        .split(key)
        .nth(1)
        .unwrap_or_else(|| panic!("no {key:?} in {text}"));
    let n: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+'))
        .collect();
    n.parse().unwrap_or_else(|_| panic!("{key:?} {n:?}"))
}

/// The per-axis rows of the `compare` tables of a page: one Vec of cells per row.
fn compare_tables(text: &str) -> Vec<Vec<Vec<String>>> {
    let mut tables: Vec<Vec<Vec<String>>> = Vec::new();
    let mut open = false;
    for l in text.lines() {
        if l.starts_with("| ctc |") || l.starts_with("| ga-ctc |") {
            if !open {
                tables.push(Vec::new());
                open = true;
            }
            let cells = l.trim_matches('|').split('|').map(|c| c.trim().to_string());
            tables.last_mut().unwrap().push(cells.collect());
        } else {
            open = false;
        }
    }
    tables
}

#[test]
fn ga_md_compares_its_two_plants_tables_as_they_are() {
    let text = std::fs::read_to_string(Path::new(ROOT).join("docs/ga.md")).unwrap();
    let tables = compare_tables(&text);
    assert_eq!(tables.len(), 2, "the analytic and the rapier table");
    let (a, r) = (&tables[0], &tables[1]);
    let change = |col: usize| -> Vec<f64> {
        a.iter()
            .zip(r)
            .map(|(ra, rr)| {
                assert_eq!((&ra[0], &ra[1]), (&rr[0], &rr[1]));
                let v = |c: &String| c.parse::<f64>().unwrap();
                100.0 * (v(&rr[col]) / v(&ra[col]) - 1.0)
            })
            .collect()
    };
    let worst = |v: &[f64]| v.iter().map(|x| x.abs()).fold(0.0, f64::max);
    // Columns: RMS e (2), max abs e after 1 s (3), std e (5), peak tau (6).
    assert!(worst(&change(2)) < 6.0, "{:?}", change(2));
    assert_eq!(worst(&change(3)).round(), 108.0, "{:?}", change(3));
    assert_eq!(worst(&change(5)).round(), 97.0, "{:?}", change(5));
    assert_eq!(change(6)[0].round(), -41.0);
    for quoted in [
        "the RMS errors agree within 6 %",
        "up to 108 % higher (GA-CTC z: 1.373e-5 against 6.603e-6)",
        "std e up to 97 % (CTC z)",
        "41 % lower (146.1 N against 247.1 N)",
    ] {
        assert!(
            text.replace('\n', " ").contains(quoted),
            "ga.md no longer says {quoted:?}"
        );
    }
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

/// compare.json's rows of a run of `compare` on both plants.
fn compare_both(dir: &Path) -> (String, Vec<serde_json::Value>) {
    let (ok, out) = run_in(dir, &["compare", "--out", "c"]);
    assert!(ok, "{out}");
    let md = std::fs::read_to_string(dir.join("c/compare.md")).unwrap();
    let json = std::fs::read_to_string(dir.join("c/compare.json")).unwrap();
    (md, serde_json::from_str(&json).unwrap())
}

#[test]
fn ga_md_tables_and_the_readme_summary_are_what_compare_writes() {
    let dir = tempfile::tempdir().unwrap();
    let (md, rows) = compare_both(dir.path());
    let rows_of = |text: &str| -> Vec<String> {
        text.lines()
            .filter(|l| l.starts_with("| ctc |") || l.starts_with("| ga-ctc |"))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(
        rows_of(&page("docs/ga.md")),
        rows_of(&md),
        "docs/ga.md's two tables"
    );
    // The README's summary of them.
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64();
    let of = |c: &'static str| rows.iter().filter(move |r| r["controller"] == c);
    let ga_worst = of("ga-ctc")
        .filter_map(|r| f(r, "max_abs_error_after_1s"))
        .fold(0.0, f64::max);
    assert!(ga_worst < 6e-5, "{ga_worst}");
    let settle = |c: &'static str| -> (Vec<f64>, bool) {
        let s: Vec<Option<f64>> = of(c).map(|r| f(r, "settle_time_1e4")).collect();
        (s.iter().flatten().copied().collect(), s.contains(&None))
    };
    let span = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(0.0, f64::max),
        )
    };
    let (ga, ga_never) = settle("ga-ctc");
    let (lo, hi) = span(&ga);
    assert!(!ga_never);
    let ga_ms = format!("{:.0}-{:.0} ms", lo * 1e3, hi * 1e3);
    let (ctc, ctc_never) = settle("ctc");
    let (lo, hi) = span(&ctc);
    assert!(ctc_never);
    let ctc_s = format!("CTC: {lo:.1}-{hi:.1} s or never");
    let ratios: Vec<f64> = of("ctc")
        .zip(of("ga-ctc"))
        .map(|(c, g)| {
            assert_eq!((&c["plant"], &c["axis"]), (&g["plant"], &g["axis"]));
            f(c, "std_after_1s").unwrap() / f(g, "std_after_1s").unwrap()
        })
        .collect();
    let (lo, hi) = span(&ratios);
    let fluct = format!("fluctuates {}-{:.0}x less", lo.floor(), hi);
    let readme = prose("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for quoted in [
        format!("converges in {ga_ms} ({ctc_s})"),
        fluct,
        "under 6e-5 on every axis of either plant".into(),
    ] {
        assert!(readme.contains(&quoted), "README.md should say {quoted:?}");
    }
}

#[test]
fn ga_md_paper_bounds_prose_is_its_console_output() {
    let text = page("docs/ga.md");
    // Columns, the unit of the settle time dropped: plant, ctrl, axis, rms, max after 1 s (4),
    // settle (5: seconds or "never"), std after 1 s (6).
    let table = |command: &str, ctrl: &str, col: usize| -> Vec<f64> {
        console_output(&text, command)
            .lines()
            .map(|l| {
                l.split_whitespace()
                    .filter(|w| *w != "s")
                    .collect::<Vec<_>>()
            })
            .filter(|w| w.get(1) == Some(&ctrl))
            .map(|w| w[col].parse().unwrap())
            .collect()
    };
    let bounds = "compare --plant analytic --scenario models/scenarios/ga_paper_bounds.toml \
                  --out out/paper_bounds";
    let free =
        "compare --plant analytic --scenario paper_bounds_frictionless.toml --out out/frictionless";
    let max = table(bounds, "ga-ctc", 4);
    let settle = table(bounds, "ga-ctc", 5);
    let std: Vec<String> = table(bounds, "ctc", 6)
        .iter()
        .zip(table(bounds, "ga-ctc", 6))
        .map(|(c, g)| format!("{:.1}x", c / g))
        .collect();
    let quoted = format!(
        "GA-CTC max |e| after 1 s {:.1e} (z), {:.2e} (phi_x), {:.2e} (phi_y), {:.1e} (phi_z); \
         settle {:.3} / {:.2} / {:.2} / {:.3} s; std {} / {} / {} / {} lower than CTC",
        max[0],
        max[1],
        max[2],
        max[3],
        settle[0],
        settle[1],
        settle[2],
        settle[3],
        std[0],
        std[1],
        std[2],
        std[3]
    );
    let text1 = prose("docs/ga.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(text1.contains(&quoted), "ga.md should say {quoted:?}");
    let max = table(free, "ga-ctc", 4);
    let settle = table(free, "ga-ctc", 5);
    let ms = |v: &[f64], f: fn(f64, f64) -> f64, init: f64| v.iter().copied().fold(init, f) * 1e3;
    let quoted = format!(
        "friction off: max |e| {:.1e} / {:.1e} / {:.1e} / {:.1e}, settle {:.0}-{:.0} ms",
        max[0],
        max[1],
        max[2],
        max[3],
        ms(&settle, f64::min, f64::INFINITY),
        ms(&settle, f64::max, 0.0)
    );
    assert!(text1.contains(&quoted), "ga.md should say {quoted:?}");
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
fn performance_md_analytic_identification_column_is_its_console_output() {
    let text = page("docs/performance.md");
    let out = console_output(
        &text,
        "identify --input e.mcap --validate v.mcap --json r.json",
    );
    let friction: toml::Table =
        toml::from_str(&page("docs/performance.out/identified_friction.toml")).unwrap();
    let limbs = |k: &str| -> Vec<f64> {
        friction["friction"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect()
    };
    let row = |name: &str| -> Vec<String> {
        text.lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row {name}"))
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    // Columns: figure, truth, rapier default, rapier multibody, analytic (4), bound. The truth is
    // the nominal platform with the proof plant's mismatch.
    let plant: toml::Table = toml::from_str(&page("models/scenarios/identify_plant.toml")).unwrap();
    let robot: toml::Table = toml::from_str(&page("models/robot.toml")).unwrap();
    let num = |v: &toml::Value| v.as_float().unwrap();
    let m = &plant["mismatch"];
    let payload = num(&m["payload_mass"]);
    let truth_mass = num(&robot["platform"]["mass"]) * num(&m["platform_mass_scale"]) + payload;
    let mass = number_after(&out, "platform");
    assert_eq!(
        row("platform mass")[4],
        format!("{mass:.4} kg ({:+.3} %)", 100.0 * (mass / truth_mass - 1.0))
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
    let at = m["payload_position"].as_array().unwrap();
    let truth: Vec<f64> = at
        .iter()
        .map(|c| 1e3 * payload * num(c) / truth_mass)
        .collect();
    let off = com
        .iter()
        .zip(&truth)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert_eq!(row("platform mass")[1], format!("{truth_mass:.3} kg"));
    assert_eq!(
        row("centre of mass (mm)")[1],
        format!("({:.2}, {:.2}, {:.2})", truth[0], truth[1], truth[2])
    );
    assert_eq!(
        row("centre of mass (mm)")[4],
        format!("({:.2}, {:.2}, {:.2}): {off:.2} mm", com[0], com[1], com[2])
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
        row("Coulomb per limb (N)")[4],
        cells(&limbs("coulomb"), num(&f["coulomb"]))
    );
    assert_eq!(
        row("viscous per limb (N s/m)")[4],
        cells(&limbs("viscous"), num(&f["viscous"]))
    );
    let validation = number_after(&out, "validation residual");
    assert_eq!(
        row("validation residual")[4],
        format!("{validation:.2} % RMS")
    );
}
