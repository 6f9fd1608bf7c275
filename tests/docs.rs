//! Docs as tests (CONTRIBUTING.md, "Docs as tests"), for README.md and every page of docs/:
//!
//! - every ```console block runs with `trycmd`, and its output must be what the page shows
//!   (`...` a left-out run of lines, `[..]` a left-out part of one), in a sandbox: a fresh
//!   directory holding a copy of the repository's `models/` (commands name `models/...` as
//!   from the repository's root) and of `<page>.in/`; `<page>.out/` holds files the commands
//!   must leave there;
//! - every other `upsps-twin` command (```sh blocks and inline code) must parse: it runs with
//!   `--help` appended; a script it names must pass `bash -n`, a cargo target it names must
//!   exist. A command with arguments must also run somewhere: as a console command of a page,
//!   in a named test ([`RUN_BY_TESTS`]), or be listed in [`NOT_RUN`] with the reason;
//! - figures that pages quote from elsewhere are recomputed in tests/docs_figures.rs and
//!   tests/docs_ga.rs.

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

/// Where the sandboxes of the console blocks are set up: the page (a symlink, so that
/// `TRYCMD=overwrite` rewrites the page itself), `<page>.in/` and `<page>.out/` (copies; after
/// an overwrite, `<page>.out/` is copied back).
fn sandbox_root() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("docs-as-tests")
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// The page as trycmd is given it: `<root>/<page>.md` with `<page>.in/` = the repository's
/// `models/` plus the page's own `<page>.in/`, and `<page>.out/` = the page's (or none).
fn sandboxed(page: &Path) -> PathBuf {
    let root = sandbox_root();
    let name = page.file_stem().unwrap().to_string_lossy().into_owned();
    let case = root.join(format!("{name}.md"));
    let (input, output) = (case.with_extension("in"), case.with_extension("out"));
    let _ = std::fs::remove_file(&case);
    let _ = std::fs::remove_dir_all(&input);
    copy_dir(&Path::new(ROOT).join("models"), &input.join("models"));
    if page.with_extension("in").is_dir() {
        copy_dir(&page.with_extension("in"), &input);
    }
    let _ = std::fs::remove_dir_all(&output);
    std::os::unix::fs::symlink(page, &case).unwrap();
    if page.with_extension("out").is_dir() {
        copy_dir(&page.with_extension("out"), &output);
    } else {
        std::fs::create_dir_all(&output).unwrap(); // its presence makes trycmd sandbox the run
    }
    case
}

/// The commands of a page's console blocks (`$ upsps-twin ...`), without `upsps-twin`.
fn console_commands(text: &str) -> Vec<String> {
    blocks(text)
        .into_iter()
        .filter(|(info, _)| info == "console")
        .flat_map(|(_, body)| {
            body.lines()
                .filter_map(|l| l.strip_prefix("$ upsps-twin "))
                .map(|l| l.trim().to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn every_console_block_runs_and_prints_what_its_page_shows() {
    std::fs::create_dir_all(sandbox_root()).unwrap();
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
            cases.case(sandboxed(&page));
        }
    }
    cases.run();
    if std::env::var_os("TRYCMD").is_some_and(|m| m == "overwrite") {
        for page in pages().iter().filter(|p| p.with_extension("out").is_dir()) {
            let name = page.file_stem().unwrap().to_string_lossy().into_owned();
            copy_dir(
                &sandbox_root().join(format!("{name}.out")),
                &page.with_extension("out"),
            );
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

/// Every command in ```sh / ```bash / ```text blocks and in inline code: (page, line, whether
/// it is a line of a block).
fn other_commands() -> Vec<(String, String, bool)> {
    let mut out = Vec::new();
    for page in pages() {
        let name = page.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&page).unwrap();
        for (info, body) in blocks(&text) {
            if matches!(info.as_str(), "sh" | "bash" | "text") {
                for l in body.lines() {
                    out.push((name.clone(), l.trim().to_string(), true));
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
                    out.push((name.clone(), span.to_string(), false));
                }
            }
            paragraph.clear();
        }
    }
    out
}

/// Commands of the pages (arguments after `upsps-twin`) that a test other than the console
/// blocks runs: (command, test file, test function).
const RUN_BY_TESTS: [(&str, &str, &str); 4] = [
    (
        "simulate",
        "tests/docs_figures.rs",
        "readme_first_command_writes_the_run_and_prints_the_results_figures",
    ),
    (
        "excite --out models/scenarios/excite.toml",
        "tests/excite.rs",
        "the_shipped_excitation_scenario_is_what_excite_writes_now",
    ),
    (
        "study --config models/studies/online_pick.toml --out out/online_pick",
        "tests/online_rapier.rs",
        "a_study_gives_the_probability_of_a_tracking_bound_with_and_without_adaptation",
    ),
    (
        "study report out/online_pick --bound 1.5e-4",
        "tests/online_rapier.rs",
        "a_study_gives_the_probability_of_a_tracking_bound_with_and_without_adaptation",
    ),
];

/// Commands of the pages that the suite does not run, and why; each page names what the
/// command regenerates, and the --help check keeps it valid.
const NOT_RUN: [(&str, &str); 11] = [
    (
        "bench --json nN.json",
        "the benchmark beside MuJoCo: needs the venv; 30-80 s",
    ),
    (
        "bench --json bench.json",
        "the benchmark beside MuJoCo: needs the venv",
    ),
    (
        "--robot my_robot.toml validate",
        "the MuJoCo and Pinocchio checks: needs the venv",
    ),
    (
        "study --config models/studies/monte_carlo.toml --out out/mc --no-mcap",
        "400 runs of 10 s (about a minute on 2 cores); studies.md runs its first 40",
    ),
    (
        "study --config models/studies/mc200.toml --out mc200 --no-mcap",
        "the timing benchmark of the 200-run study",
    ),
    (
        "study --config big.toml --out big --no-mcap --shard 0/1000 --max-runs 200",
        "a memory measurement of a 10^9-run study (30 GB of estimated output)",
    ),
    (
        "study --config big.toml --out b7 --no-mcap",
        "a memory measurement of a 7 x 10^6-run study, killed after 8 s",
    ),
    (
        "simulate --scenario models/scenarios/identify_excite.toml --plant analytic --out r20.mcap",
        "the run of identify's memory measurement (peak RSS with /usr/bin/time -v)",
    ),
    (
        "identify --input r20.mcap --out o.toml --json o.json",
        "identify's memory measurement (peak RSS with /usr/bin/time -v)",
    ),
    (
        "excite --out t.toml",
        "the timing of the excitation design (a benchmark)",
    ),
    (
        "identify --input excite.csv --validate validate.csv",
        "the MuJoCo proof: validation/test_sysid_mujoco.py runs it on the runs of sysid_mujoco.py, in the venv",
    ),
];

/// Whether a `cargo ...` line names a target that exists: `--test T`, `--bench B`,
/// `--example E` (None: not such a line).
fn cargo_target_exists(line: &str) -> Option<(String, bool)> {
    let words: Vec<&str> = line.split_whitespace().collect();
    if words.first() != Some(&"cargo") {
        return None;
    }
    let (i, dir) = [
        ("--test", "tests"),
        ("--bench", "benches"),
        ("--example", "examples"),
    ]
    .iter()
    .find_map(|(flag, dir)| words.iter().position(|w| w == flag).map(|i| (i, *dir)))?;
    let target = format!("{dir}/{}.rs", words.get(i + 1)?);
    let exists = Path::new(ROOT).join(&target).is_file();
    Some((target, exists))
}

#[test]
fn every_other_command_of_the_pages_parses_and_every_script_exists() {
    let mut checked = 0;
    let mut bad = Vec::new();
    let mut console = Vec::new();
    for page in pages() {
        console.extend(console_commands(&std::fs::read_to_string(&page).unwrap()));
    }
    let (mut by_tests_seen, mut not_run_seen) = (Vec::new(), Vec::new());
    for (page, line, in_block) in other_commands() {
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
            // A command (a block's line, or inline with arguments; not a bare subcommand's
            // name in the text) runs somewhere, or says why not.
            let command = args.join(" ");
            if in_block || args.len() > 1 {
                if let Some(e) = RUN_BY_TESTS.iter().find(|e| e.0 == command) {
                    by_tests_seen.push(e.0);
                } else if let Some(e) = NOT_RUN.iter().find(|e| e.0 == command) {
                    not_run_seen.push(e.0);
                } else if !console.contains(&command) {
                    bad.push(format!(
                        "{page}: `upsps-twin {command}` runs nowhere: make it a console command, \
                         or list it in RUN_BY_TESTS or NOT_RUN"
                    ));
                }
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
        if let Some((target, exists)) = cargo_target_exists(&line) {
            checked += 1;
            if !exists {
                bad.push(format!("{page}: `{line}`: no {target}"));
            }
        }
    }
    for (command, file, test) in RUN_BY_TESTS {
        let text = std::fs::read_to_string(Path::new(ROOT).join(file)).unwrap();
        if !text.contains(&format!("fn {test}()")) {
            bad.push(format!(
                "RUN_BY_TESTS: `{command}`: no test {test} in {file}"
            ));
        }
    }
    for (command, _) in NOT_RUN
        .iter()
        .map(|e| (e.0, e.1))
        .chain(RUN_BY_TESTS.iter().map(|e| (e.0, e.2)))
    {
        if !by_tests_seen.contains(&command) && !not_run_seen.contains(&command) {
            bad.push(format!(
                "`{command}` is listed but no page has it: take it off"
            ));
        }
    }
    assert!(bad.is_empty(), "commands of the pages:\n{}", bad.join("\n"));
    // The pages name many commands: a harness that finds none is broken.
    assert!(checked > 30, "only {checked} commands found");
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
