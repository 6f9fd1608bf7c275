//! docs/ga.md's figures (CONTRIBUTING.md, "Docs as tests"): its tables against a fresh
//! `compare`, its claims against its tables, its prose against its console output, its
//! ablations against their runs; and the README's summary of them.

#[path = "support/doc_pages.rs"]
#[allow(dead_code)] // each test file uses its own part
mod doc_pages;
use doc_pages::*;

use std::path::Path;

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
    assert_eq!(worst(&change(2)).ceil(), 3.0, "{:?}", change(2));
    assert_eq!(worst(&change(3)).round(), 4.0, "{:?}", change(3));
    assert_eq!(worst(&change(5)).round(), 7.0, "{:?}", change(5));
    assert_eq!(change(6)[0].round(), -41.0);
    for quoted in [
        "the RMS errors agree within 3 %",
        "max abs e after 1 s within 4 %",
        "std e within 7 %",
        "41 % lower (146.1 N against 247.1 N)",
    ] {
        assert!(
            text.replace('\n', " ").contains(quoted),
            "ga.md no longer says {quoted:?}"
        );
    }
}

#[test]
fn ga_md_claims_are_what_its_tables_say() {
    let text = page("docs/ga.md");
    let tables: Vec<Vec<Vec<String>>> = compare_tables(&text);
    // Columns: controller, axis, RMS (2), max after 1 s (3), settle (4), std (5), peak tau (6).
    let num = |c: &str| c.trim_end_matches(" s").parse::<f64>().ok();
    let col = |t: &[Vec<String>], ctrl: &str, c: usize| -> Vec<Option<f64>> {
        t.iter()
            .filter(|r| r[0] == ctrl)
            .map(|r| num(&r[c]))
            .collect()
    };
    let mut quoted = Vec::new();
    for (plant, t) in ["analytic", "rapier"].iter().zip(&tables) {
        let ga_max: Vec<f64> = col(t, "ga-ctc", 3).into_iter().flatten().collect();
        let (worst, axis) = ga_max
            .iter()
            .zip(["z", "phi_x", "phi_y", "phi_z"])
            .max_by(|a, b| a.0.total_cmp(b.0))
            .unwrap();
        quoted.push(format!("(worst {worst:.1e} rad, {axis})"));
        let ratio: Vec<String> = col(t, "ctc", 5)
            .iter()
            .zip(col(t, "ga-ctc", 5))
            .map(|(c, g)| sig2(c.unwrap() / g.unwrap()))
            .collect();
        let ctc_settle = col(t, "ctc", 4);
        if *plant == "analytic" {
            let ga: Vec<f64> = col(t, "ga-ctc", 4).into_iter().flatten().collect();
            let ms = |f: fn(f64, f64) -> f64, i: f64| ga.iter().copied().fold(i, f) * 1e3;
            let s = |v: Option<f64>, d: usize| format!("{:.d$} s", v.unwrap());
            quoted.push(format!(
                "{:.0}-{:.0} ms vs {} (z), never (phi_x, phi_y), {} (phi_z)",
                ms(f64::min, f64::INFINITY),
                ms(f64::max, 0.0),
                s(ctc_settle[0], 2),
                s(ctc_settle[3], 1)
            ));
            assert_eq!((ctc_settle[1], ctc_settle[2]), (None, None));
            quoted.push(format!(
                "std after 1 s {}x (z), {}x (phi_x), {}x (phi_y), {}x (phi_z) lower",
                ratio[0], ratio[1], ratio[2], ratio[3]
            ));
            let tau = |c: &str| num(&t.iter().find(|r| r[0] == c).unwrap()[6]).unwrap();
            quoted.push(format!(
                "GA-CTC's peak \\|tau\\| is {:.0} N (at t = 0, the 20 m/s^2 budget meeting e0) vs CTC's {:.0} N",
                tau("ga-ctc"),
                tau("ctc")
            ));
        } else {
            let settled: Vec<f64> = ctc_settle.iter().flatten().copied().collect();
            assert_eq!(
                (ctc_settle[1], ctc_settle[2]),
                (None, None),
                "CTC on phi_x and phi_y never settles on rapier"
            );
            let (lo, hi) = (
                settled.iter().copied().fold(f64::INFINITY, f64::min),
                settled.iter().copied().fold(0.0, f64::max),
            );
            quoted.push(format!(
                "CTC settles after {lo:.1}-{hi:.1} s or, on phi_x and phi_y, never"
            ));
            let r: Vec<f64> = ratio.iter().map(|r| r.parse().unwrap()).collect();
            let (lo, hi) = (
                r.iter().copied().fold(f64::INFINITY, f64::min),
                r.iter().copied().fold(0.0, f64::max),
            );
            quoted.push(format!("the fluctuation is {lo:.0}-{hi:.0}x lower"));
        }
    }
    let said = text.replace('\n', " ");
    for q in quoted {
        assert!(said.contains(&q), "ga.md should say {q:?}");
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
fn ga_md_ablations_are_what_their_runs_give() {
    // Each row of the table: its variant cell and the `[controller.ga]` keys of its run(s).
    let variants: [(&str, &[&str]); 8] = [
        ("default", &[""]),
        (
            "`estimate_n = false` (predict with N = 0)",
            &["estimate_n = false"],
        ),
        ("`change_penalty = 0`", &["change_penalty = 0.0"]),
        (
            "`max_error_acceleration = 1e9`",
            &["max_error_acceleration = 1e9"],
        ),
        ("`min_damping = 0`", &["min_damping = 0.0"]),
        (
            "`carry_over = \"restart\"`, 10 generations",
            &["carry_over = \"restart\"\nmax_generations = 10"],
        ),
        (
            "horizon 10 / 40",
            &["horizon_steps = 10", "horizon_steps = 40"],
        ),
        ("`tuning_period_steps = 1`", &["tuning_period_steps = 1"]),
    ];
    let text = page("docs/ga.md");
    let dir = tempfile::tempdir().unwrap();
    let mut z_default = String::new();
    for (variant, keys) in variants {
        let row: Vec<String> = text
            .lines()
            .find(|l| l.starts_with(&format!("| {variant} |")))
            .unwrap_or_else(|| panic!("ga.md has no ablation row {variant:?}"))
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect();
        let (mut worst, mut settle, mut tau) = (Vec::new(), Vec::new(), Vec::new());
        for k in keys {
            let file = dir.path().join("ablation.toml");
            std::fs::write(&file, format!("[controller.ga]\n{k}\n")).unwrap();
            let scenario = file.to_str().unwrap();
            let (ok, out) = run_in(
                dir.path(),
                &[
                    "simulate",
                    "--controller",
                    "ga-ctc",
                    "--scenario",
                    scenario,
                    "--out",
                    "a.mcap",
                ],
            );
            assert!(ok, "{out}");
            let max = |v: Vec<f64>| v.into_iter().fold(0.0, f64::max);
            let z = format!("{:.1e}", axis_column(&out, 2)[0]);
            if variant == "default" {
                z_default = z;
            } else if variant.starts_with("`estimate_n") {
                let quoted = format!("(z: {z} vs {z_default}");
                assert!(row[1].contains(&quoted), "{variant}: {quoted}");
            }
            worst.push(format!("{:.1e}", max(axis_column(&out, 2))));
            settle.push(format!("{:.3}", max(axis_column(&out, 4))));
            tau.push(format!("{:.0}", number_after(&out, "peak |tau| =")));
        }
        // Cells: variant, worst max |e| (its first figure; more in parentheses), settle, tau.
        let first = row[1].split(" (").next().unwrap();
        assert_eq!(first, worst.join(" / "), "{variant}: worst max |e|");
        assert_eq!(
            row[2],
            format!("{} s", settle.join(" / ")),
            "{variant}: settle"
        );
        assert_eq!(
            row[3],
            format!("{} N", tau.join(" / ")),
            "{variant}: peak tau"
        );
    }
}

/// The RMS period-2 component of each actuator's force over a run: half its second difference
/// (a force alternating +-A every period has A).
fn alternating(dir: &Path, controller: &str) -> [f64; 4] {
    let (ok, out) = run_in(
        dir,
        &[
            "simulate",
            "--controller",
            controller,
            "--trace",
            "t.csv",
            "--out",
            "t.mcap",
        ],
    );
    assert!(ok, "{out}");
    let text = std::fs::read_to_string(dir.join("t.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |i: usize| header.iter().position(|h| *h == format!("tau{i}")).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    std::array::from_fn(|i| {
        let tau: Vec<f64> = rows.iter().map(|r| r[col(i)]).collect();
        let d2: Vec<f64> = tau
            .windows(3)
            .map(|w| 0.5 * (w[2] - 2.0 * w[1] + w[0]))
            .collect();
        (d2.iter().map(|x| x * x).sum::<f64>() / d2.len() as f64).sqrt()
    })
}

#[test]
fn ga_md_sampled_loop_figures_are_the_runs_alternating_forces() {
    let dir = tempfile::tempdir().unwrap();
    let (ctc, ga) = (
        alternating(dir.path(), "ctc"),
        alternating(dir.path(), "ga-ctc"),
    );
    println!("alternating RMS: CTC {ctc:.2?} N, GA-CTC {ga:.2?} N");
    let legs = |a: &[f64; 4]| a[1..].iter().sum::<f64>() / 3.0;
    let quoted = format!(
        "RMS alternating component of {:.0} N on the central limb and {:.0} N on each leg \
         (GA-CTC: {:.1} N and {:.1} N)",
        ctc[0],
        legs(&ctc),
        ga[0],
        legs(&ga)
    );
    assert!(
        prose("docs/ga.md").contains(&quoted),
        "ga.md should say {quoted:?}"
    );
    // "each leg": the three within 2 N of their mean.
    for a in [&ctc, &ga] {
        assert!(a[1..].iter().all(|x| (x - legs(a)).abs() < 2.0), "{a:?}");
    }
}
