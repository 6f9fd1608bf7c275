//! Docs as tests (CONTRIBUTING.md, "Docs as tests"), for README.md and every page of docs/:
//!
//! - every ```console block runs with `trycmd`, and its output must be what the page shows
//!   (`...` a left-out run of lines, `[..]` a left-out part of one); a page with such blocks
//!   runs in a sandbox: `<page>.in/` copied in, `<page>.out/` the files it must leave;
//! - every other `upsps-twin` command (```sh blocks and inline code, which are long runs or
//!   need more than this machine) must parse: it runs with `--help` appended; a script it names
//!   must exist and pass `bash -n`;
//! - figures that pages quote from elsewhere are recomputed here.

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");

/// README.md and every Markdown page under docs/ (new pages are picked up by themselves).
fn pages() -> Vec<PathBuf> {
    let mut pages = vec![Path::new(ROOT).join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

/// The fenced blocks of a page: (info string, body).
fn blocks(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut open: Option<(String, String)> = None;
    for line in text.lines() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => open = Some((info.trim().to_string(), String::new())),
            (Some(_), Some(_)) => out.push(open.take().unwrap()),
            (Some((_, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    out
}

#[test]
fn every_console_block_runs_and_prints_what_its_page_shows() {
    let cases = trycmd::TestCases::new();
    cases.register_bin("upsps-twin", Path::new(BIN));
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let all = blocks(&text);
        // trycmd takes an unlabelled block for a console block: every block says what it is.
        assert!(
            all.iter().all(|(info, _)| !info.is_empty()),
            "{}: a fenced block without a language (```text, ```sh, ```toml, ...)",
            page.display()
        );
        if all.iter().any(|(info, _)| info == "console") {
            assert!(
                page.with_extension("out").is_dir(),
                "{}: a page with console blocks needs {} (the files its commands leave; it \
                 makes them run in a sandbox)",
                page.display(),
                page.with_extension("out").display()
            );
            cases.case(&page);
        }
    }
}

/// The `upsps-twin` arguments of a command line, when it is one (not a synopsis).
fn twin_args(line: &str) -> Option<Vec<String>> {
    let line = line.split(" # ").next().unwrap().trim();
    let rest = if let Some(i) = line.find("upsps-twin ") {
        &line[i + "upsps-twin ".len()..]
    } else {
        let i = line.find("cargo run --release -- ")?;
        &line[i + "cargo run --release -- ".len()..]
    };
    // A synopsis ([--flag F], a | b, DIR...) is not a command; the command table of the README
    // is checked by the --help test of each command instead.
    if rest.contains(['[', '|', '<', '>']) || rest.contains("...") || rest.contains('`') {
        return None;
    }
    let rest = rest.split(" && ").next().unwrap();
    Some(rest.split_whitespace().map(str::to_string).collect())
}

/// Every command in ```sh / ```bash / ```text blocks and in inline code: (page, line).
fn other_commands() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for page in pages() {
        let name = page.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&page).unwrap();
        for (info, body) in blocks(&text) {
            if matches!(info.as_str(), "sh" | "bash" | "text") {
                for l in body.lines() {
                    out.push((name.clone(), l.trim().to_string()));
                }
            }
        }
        // Inline code outside fenced blocks, a paragraph at a time (a span may wrap).
        let (mut in_block, mut paragraph) = (false, String::new());
        for l in text.lines().chain([""]) {
            if l.starts_with("```") {
                in_block = !in_block;
                continue;
            }
            if in_block {
                continue;
            }
            if !l.trim().is_empty() {
                paragraph.push_str(l);
                paragraph.push(' ');
                continue;
            }
            for (i, span) in paragraph.split('`').enumerate() {
                if i % 2 == 1 {
                    out.push((name.clone(), span.to_string()));
                }
            }
            paragraph.clear();
        }
    }
    out
}

#[test]
fn every_other_command_of_the_pages_parses_and_every_script_exists() {
    let mut checked = 0;
    let mut bad = Vec::new();
    for (page, line) in other_commands() {
        if let Some(args) = twin_args(&line) {
            if args.is_empty() {
                continue;
            }
            let o = Command::new(BIN)
                .args(&args)
                .arg("--help")
                .output()
                .unwrap();
            checked += 1;
            if !o.status.success() {
                bad.push(format!(
                    "{page}: `upsps-twin {}`: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&o.stderr)
                        .lines()
                        .next()
                        .unwrap_or("")
                ));
            }
        }
        if let Some(i) = line.find("bash scripts/") {
            let script = line[i + 5..].split_whitespace().next().unwrap();
            let o = Command::new("bash")
                .arg("-n")
                .arg(Path::new(ROOT).join(script))
                .output()
                .unwrap();
            checked += 1;
            if !o.status.success() {
                bad.push(format!(
                    "{page}: `{script}`: {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "commands that do not parse:\n{}",
        bad.join("\n")
    );
    // The pages name many commands: a harness that finds none is broken.
    assert!(checked > 30, "only {checked} commands found");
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
fn help_texts_say_what_the_pages_say() {
    let help = |args: &[&str]| {
        let o = Command::new(BIN).args(args).arg("--help").output().unwrap();
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    // Defaults shown as they are typed.
    let h = help(&["identify"]);
    assert!(h.contains("[default: central,leg1,leg2,leg3]"), "{h}");
    assert!(h.contains("[default: 0.001]"), "{h}");
    // No subcommand that does not exist; every argument explained.
    assert!(!help(&["study"]).contains("study run"));
    let h = help(&["study", "merge"]);
    assert!(
        h.contains("--out <OUT>      The merged study directory"),
        "{h}"
    );
    let h = help(&["study", "report"]);
    assert!(h.contains("<DIR>  A study directory"), "{h}");
    let h = help(&["excite"]);
    assert!(h.contains("--export <EXPORT>"), "{h}");
}
