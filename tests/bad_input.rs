//! The bad-input corpus: every `tests/bad_input/*.cases.toml` file lists cases, each a command
//! run on inputs that must be refused. A case passes when the command exits with the stated
//! code, prints exactly one line on stderr containing the stated fragment, does not panic or
//! hang, leaves every input byte-identical, and leaves none of the outputs it names. All failing
//! cases are reported together, not the first one. The format is in `tests/bad_input/README.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");
/// Longer than any refusal needs: a case that runs this long is a hang.
const HANG: Duration = Duration::from_secs(60);

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseFile {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// Arguments; `{dir}` is the case's scratch directory (also the working directory).
    args: Vec<String>,
    #[serde(default = "one")]
    exit: i32,
    /// A fragment of the one stderr line (case-sensitive).
    message: String,
    /// Text files written into `{dir}` before anything runs.
    #[serde(default)]
    files: BTreeMap<String, String>,
    /// Commands run first (they must succeed), e.g. to make a valid MCAP to corrupt.
    #[serde(default)]
    pre: Vec<Vec<String>>,
    /// Byte edits applied after `pre`: overwrite `bytes` at `offset` (negative: from the end).
    #[serde(default)]
    patch: Vec<Patch>,
    /// Truncate files after `pre`: `{ file = "x", len = 100 }` (negative: bytes from the end).
    #[serde(default)]
    truncate: Vec<Truncate>,
    /// Paths (relative to `{dir}`) that must not exist afterwards.
    #[serde(default)]
    absent: Vec<String>,
    /// Environment variables for the command.
    #[serde(default)]
    env: BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Patch {
    file: String,
    offset: i64,
    bytes: Vec<u8>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Truncate {
    file: String,
    len: i64,
}

fn one() -> i32 {
    1
}

fn subst(s: &str, dir: &Path) -> String {
    s.replace("{dir}", &dir.display().to_string())
}

fn at(len: u64, off: i64) -> u64 {
    if off < 0 {
        len.saturating_sub(off.unsigned_abs())
    } else {
        off as u64
    }
}

/// Every file under `dir` with its bytes, to prove the inputs are untouched.
fn snapshot(dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            snapshot(&p, out);
        } else if let Ok(b) = std::fs::read(&p) {
            out.insert(p, b);
        }
    }
}

/// Runs with a deadline; `None` when it had to be killed.
fn run_bounded(cmd: &mut Command) -> std::io::Result<Option<std::process::Output>> {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let start = Instant::now();
    loop {
        if child.try_wait()?.is_some() {
            return child.wait_with_output().map(Some);
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn command(args: &[String], dir: &Path, env: &BTreeMap<String, String>) -> Command {
    let mut c = Command::new(BIN);
    c.args(args.iter().map(|a| subst(a, dir)))
        .current_dir(dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env_remove("JOB_COMPLETION_INDEX")
        .envs(env.iter().map(|(k, v)| (k, subst(v, dir))));
    c
}

/// `Ok(())` or why the case failed.
fn check(case: &Case) -> Result<(), String> {
    let tmp = tempfile::tempdir().map_err(|e| e.to_string())?;
    let dir = tmp.path();
    for (name, text) in &case.files {
        let p = dir.join(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| e.to_string())?;
        }
        std::fs::write(&p, text).map_err(|e| e.to_string())?;
    }
    for pre in &case.pre {
        let out = run_bounded(&mut command(pre, dir, &case.env))
            .map_err(|e| e.to_string())?
            .ok_or("a `pre` command hung")?;
        if !out.status.success() {
            return Err(format!(
                "`pre` {pre:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
    }
    for p in &case.patch {
        let f = dir.join(&p.file);
        let mut b = std::fs::read(&f).map_err(|e| format!("patch {}: {e}", p.file))?;
        let start = at(b.len() as u64, p.offset) as usize;
        for (i, v) in p.bytes.iter().enumerate() {
            if let Some(slot) = b.get_mut(start + i) {
                *slot = *v;
            }
        }
        std::fs::write(&f, b).map_err(|e| e.to_string())?;
    }
    for t in &case.truncate {
        let f = dir.join(&t.file);
        let len = std::fs::metadata(&f).map_err(|e| e.to_string())?.len();
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&f)
            .map_err(|e| e.to_string())?;
        file.set_len(at(len, t.len)).map_err(|e| e.to_string())?;
    }
    let mut before = BTreeMap::new();
    snapshot(dir, &mut before);

    let out = run_bounded(&mut command(&case.args, dir, &case.env))
        .map_err(|e| e.to_string())?
        .ok_or_else(|| format!("hung (killed after {} s)", HANG.as_secs()))?;
    let err = String::from_utf8_lossy(&out.stderr);
    let mut why = Vec::new();
    match out.status.code() {
        None => why.push("killed by a signal (abort?)".to_string()),
        Some(c) if c != case.exit => why.push(format!("exit {c}, expected {}", case.exit)),
        _ => {}
    }
    if err.contains("panicked") {
        why.push("panicked".into());
    }
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.len() != 1 {
        why.push(format!("{} stderr lines, expected one", lines.len()));
    }
    if !err.contains(&case.message) {
        why.push(format!("`{}` not in stderr", case.message));
    }
    let mut after = BTreeMap::new();
    snapshot(dir, &mut after);
    for (p, b) in &before {
        if after.get(p) != Some(b) {
            why.push(format!("input {} changed or removed", p.display()));
        }
    }
    for a in &case.absent {
        if dir.join(a).exists() {
            why.push(format!("output {a} was left behind"));
        }
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(format!("{}; stderr: {:?}", why.join("; "), err.trim_end()))
    }
}

fn load_cases() -> Vec<(String, Case)> {
    let dir = Path::new(ROOT).join("tests/bad_input");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad_input exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".cases.toml"))
        .collect();
    files.sort();
    let mut all = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let parsed: CaseFile =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let group = f
            .file_name()
            .unwrap()
            .to_string_lossy()
            .replace(".cases.toml", "");
        all.extend(parsed.case.into_iter().map(|c| (group.clone(), c)));
    }
    all
}

#[test]
fn every_bad_input_is_refused_cleanly() {
    let cases = load_cases();
    let mut names = std::collections::BTreeSet::new();
    for (g, c) in &cases {
        assert!(
            names.insert(format!("{g}/{}", c.name)),
            "duplicate case {g}/{}",
            c.name
        );
        assert_ne!(c.exit, 0, "{g}/{}: a bad input must exit non-zero", c.name);
    }
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((g, c)) = cases.get(i) else { break };
                if let Err(why) = check(c) {
                    failures
                        .lock()
                        .unwrap()
                        .push(format!("{g}/{}: {why}", c.name));
                }
            });
        }
    });
    let mut failures = failures.into_inner().unwrap();
    failures.sort();
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    eprintln!("{} bad-input cases refused cleanly", cases.len());
}
