//! Disk faults end cleanly: a full device (`/dev/full`) and a full file system (a 2 MB tmpfs)
//! give one line naming the file and "No space left on device", leave no partial output under
//! its final name (nor a temporary file), and leave the MCAP without its footer, which
//! `inspect` reports as unfinished (exit 3).
//!
//! The tmpfs needs root. As root a mount that fails fails the test; as another user the test
//! says why it cannot run and passes without the tmpfs part.

use std::path::{Path, PathBuf};
use std::process::Command;

use upsps_twin::record::inspect::read_run;
use upsps_twin::record::integrity::Integrity;

const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");
const NO_SPACE: &str = "No space left on device";

/// Exit code and stderr.
fn run(args: &[&str], dir: &Path) -> (i32, String) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts one stderr line, exit 1, containing every needle.
fn fails_with(args: &[&str], dir: &Path, needles: &[&str]) -> String {
    let (code, err) = run(args, dir);
    assert_eq!(code, 1, "{args:?}: exit {code}, stderr {err:?}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: {err:?}");
    for n in needles {
        assert!(lines[0].contains(n), "{args:?}: `{n}` not in {err:?}");
    }
    lines[0].to_string()
}

fn dev_full_is_intact() {
    use std::os::unix::fs::FileTypeExt;
    let kind = std::fs::metadata("/dev/full").unwrap().file_type();
    assert!(kind.is_char_device(), "/dev/full was replaced by a file");
}

/// The files in `dir` (names), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_full_device_is_named_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), "duration = 0.5\n").unwrap();
    let s = ["simulate", "--scenario", "s.toml"];
    let cat = |extra: &[&'static str]| -> Vec<&str> { s.iter().chain(extra).copied().collect() };

    fails_with(&cat(&["--out", "/dev/full"]), d, &["/dev/full", NO_SPACE]);
    let line = fails_with(
        &cat(&["--out", "o.mcap", "--summary", "/dev/full"]),
        d,
        &["/dev/full", NO_SPACE],
    );
    assert!(
        !line.contains("run stopped"),
        "the run itself was fine: {line}"
    );
    fails_with(
        &cat(&["--out", "t.mcap", "--trace", "/dev/full"]),
        d,
        &["run stopped early", "/dev/full", NO_SPACE],
    );
    std::fs::write(
        d.join("a.csv"),
        "z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,ddz,ddphi_x,ddphi_y,ddphi_z\n\
         0.32,0.05,0.05,0.1,0,0,0,0,0,0,0,0\n",
    )
    .unwrap();
    fails_with(
        &[
            "inverse-dynamics",
            "--input",
            "a.csv",
            "--output",
            "/dev/full",
        ],
        d,
        &["/dev/full", NO_SPACE],
    );
    dev_full_is_intact();
    // Nothing but the inputs and the two MCAPs of runs that themselves went fine or stopped.
    for name in listing(d) {
        assert!(!name.ends_with(".tmp"), "temporary file left: {name}");
    }
}

/// A tmpfs mounted on a temporary directory, unmounted (then removed) on drop, even when the
/// test fails.
struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    /// `Ok(None)` when not root (with the reason printed); `Err` when root and it failed.
    fn mount(size: &str) -> Result<Option<Self>, String> {
        // SAFETY: geteuid has no preconditions and cannot fail.
        if unsafe { libc::geteuid() } != 0 {
            println!(
                "tmpfs part not run: mounting a tmpfs needs root, and this test runs as uid {}",
                unsafe { libc::geteuid() }
            );
            return Ok(None);
        }
        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "mount -t tmpfs failed as root: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
        Ok(Some(Self { dir }))
    }

    fn path(&self) -> PathBuf {
        self.dir.path().to_path_buf()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

#[test]
fn a_full_file_system_leaves_no_partial_output() {
    let fs = match Tmpfs::mount("2m") {
        Ok(Some(fs)) => fs,
        Ok(None) => return,
        Err(e) => panic!("{e}"),
    };
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    // About 3 MB of MCAP: more than the file system holds.
    std::fs::write(w.join("long.toml"), "duration = 4.0\n").unwrap();
    let t = fs.path();
    let out = t.join("run.mcap");
    let summary = t.join("run.json");
    let (o, s) = (out.to_str().unwrap(), summary.to_str().unwrap());
    let args = [
        "simulate",
        "--scenario",
        "long.toml",
        "--out",
        o,
        "--summary",
        s,
    ];

    let line = fails_with(&args, w, &["run.mcap", NO_SPACE]);
    // The run's failure comes first; the summary that could not be written either is named after.
    assert!(line.find("run.mcap") < line.find("run.json"), "{line}");
    assert!(!summary.exists(), "a partial summary was left behind");
    assert_eq!(listing(&t), ["run.mcap"], "temporary files left behind");
    let r = read_run(&std::fs::read(&out).unwrap());
    assert!(
        matches!(r.integrity, Integrity::Unfinished(_)),
        "{:?}",
        r.integrity
    );
    assert!(r.channel("/tf").is_some_and(|c| c.messages > 0));
    let (code, err) = run(&["inspect", o], w);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("unfinished"), "{err}");

    // A trace on the same file system: whichever output fills it is named, none is left half.
    std::fs::remove_file(&out).unwrap();
    let trace = t.join("trace.csv");
    let tr = trace.to_str().unwrap();
    let args = [
        "simulate",
        "--scenario",
        "long.toml",
        "--out",
        o,
        "--trace",
        tr,
    ];
    fails_with(&args, w, &[NO_SPACE]);
    assert!(!trace.exists(), "a partial trace was left behind");
    for name in listing(&t) {
        assert!(!name.ends_with(".tmp"), "temporary file left: {name}");
    }
    if out.exists() {
        let r = read_run(&std::fs::read(&out).unwrap());
        assert!(
            !matches!(r.integrity, Integrity::Damaged(_)),
            "{:?}",
            r.integrity
        );
        std::fs::remove_file(&out).unwrap();
    }

    // A file system full before the run starts: no empty MCAP, summary or trace is left.
    let filler = t.join("filler");
    let e = std::fs::write(&filler, vec![0u8; 4 << 20]).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::StorageFull, "{e}");
    let args = [
        "simulate",
        "--scenario",
        "long.toml",
        "--out",
        o,
        "--summary",
        s,
        "--trace",
        tr,
    ];
    fails_with(&args, w, &[NO_SPACE]);
    assert_eq!(
        listing(&t),
        ["filler"],
        "outputs left on a full file system"
    );
}
