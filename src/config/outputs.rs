//! Output files: a command declares its inputs and outputs ([`Files`]) and every output is
//! checked against every input and every other output before anything is written; outputs are
//! then written whole or not at all ([`AtomicFile`], [`write_atomic`]).
//!
//! Two paths are the same file when they resolve to the same place after canonicalising the
//! parent directory (and the file itself, through symlinks, when it exists), or when they are
//! the same device and inode (hard links).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use thiserror::Error;

/// An output that cannot be written, or that would overwrite an input or another output.
#[derive(Debug, Error)]
pub enum OutputError {
    #[error("{flag} {path} is the same file as {other_flag} {other_path}: {why}")]
    Clash {
        flag: String,
        path: String,
        other_flag: String,
        other_path: String,
        why: &'static str,
    },
    /// An output file given as an existing directory, or a directory given as a file.
    #[error("{flag} {path} is {what}; give {want}")]
    Kind {
        flag: String,
        path: String,
        what: &'static str,
        want: &'static str,
    },
    /// The cause is in the message, not a `source`: the CLI prints the chain on one line.
    #[error("{file}: cannot write: {}", io_text(cause))]
    Io { file: String, cause: std::io::Error },
}

/// An I/O error as the user should read it: a full disk said as such.
pub fn io_text(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::StorageFull || e.raw_os_error() == Some(28) {
        "the disk is full (No space left on device)".to_string()
    } else {
        e.to_string()
    }
}

impl OutputError {
    /// The message without the file name, for callers whose own error names the file.
    pub fn cause(&self) -> String {
        match self {
            OutputError::Io { cause, .. } => io_text(cause),
            other => other.to_string(),
        }
    }

    fn io(path: &Path, cause: std::io::Error) -> Self {
        OutputError::Io {
            file: path.display().to_string(),
            cause,
        }
    }
}

/// What identifies a file: where it resolves to, and its device and inode when it exists.
struct Identity {
    resolved: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of(path: &Path) -> Self {
        let resolved = std::fs::canonicalize(path).unwrap_or_else(|_| resolve_parent(path));
        let inode = std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()));
        Self { resolved, inode }
    }

    fn same(&self, other: &Identity) -> bool {
        self.resolved == other.resolved || (self.inode.is_some() && self.inode == other.inode)
    }
}

/// Whether two paths are the same file (as [`Files::check`] decides it).
pub fn same_file(a: &Path, b: &Path) -> bool {
    Identity::of(a).same(&Identity::of(b))
}

/// `path` with its parent canonicalised (for a file that does not exist yet).
fn resolve_parent(path: &Path) -> PathBuf {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (abs.parent(), abs.file_name()) {
        (Some(dir), Some(name)) => std::fs::canonicalize(dir)
            .map(|d| d.join(name))
            .unwrap_or(abs.clone()),
        _ => abs,
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Role {
    Input,
    /// A file the command writes.
    Output,
    /// A directory the command writes into (its files are declared as outputs).
    Dir,
}

struct Entry {
    flag: String,
    path: PathBuf,
    role: Role,
}

/// The files one command reads and writes, named by the flag that gave them.
#[derive(Default)]
pub struct Files {
    entries: Vec<Entry>,
}

impl Files {
    pub fn new() -> Self {
        Self::default()
    }

    fn push(mut self, flag: &str, path: Option<&Path>, role: Role) -> Self {
        if let Some(p) = path {
            self.entries.push(Entry {
                flag: flag.to_string(),
                path: p.to_path_buf(),
                role,
            });
        }
        self
    }

    /// A file the command reads.
    pub fn input(self, flag: &str, path: Option<&Path>) -> Self {
        self.push(flag, path, Role::Input)
    }

    /// A file the command writes.
    pub fn output(self, flag: &str, path: Option<&Path>) -> Self {
        self.push(flag, path, Role::Output)
    }

    /// Files the command writes into the directory `dir` (given by `flag`); `dir` must not be
    /// an existing file.
    pub fn outputs_in<I, S>(mut self, flag: &str, dir: &Path, names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        self = self.push(flag, Some(dir), Role::Dir);
        for n in names {
            self = self.output(flag, Some(&dir.join(n.as_ref())));
        }
        self
    }

    /// Refuses an output that is an input or another output, an output file that is an
    /// existing directory and an output directory that is an existing file. Writes nothing.
    pub fn check(&self) -> Result<(), OutputError> {
        for e in &self.entries {
            let kind = |what, want| OutputError::Kind {
                flag: e.flag.clone(),
                path: e.path.display().to_string(),
                what,
                want,
            };
            match e.role {
                Role::Output if e.path.is_dir() => {
                    return Err(kind("a directory", "a file name"));
                }
                Role::Dir if e.path.exists() && !e.path.is_dir() => {
                    return Err(kind("a file", "a directory (it is created if missing)"));
                }
                _ => {}
            }
        }
        let ids: Vec<Identity> = self.entries.iter().map(|e| Identity::of(&e.path)).collect();
        for (i, a) in self.entries.iter().enumerate() {
            if a.role != Role::Output {
                continue;
            }
            for (j, b) in self.entries.iter().enumerate() {
                let b_output = b.role == Role::Output;
                // Each pair of outputs once; an output against every input.
                if j == i || b.role == Role::Dir || (b_output && j > i) || !ids[i].same(&ids[j]) {
                    continue;
                }
                return Err(OutputError::Clash {
                    flag: a.flag.clone(),
                    path: a.path.display().to_string(),
                    other_flag: b.flag.clone(),
                    other_path: b.path.display().to_string(),
                    why: if b_output {
                        "two outputs cannot share a file"
                    } else {
                        "an output never overwrites an input"
                    },
                });
            }
        }
        Ok(())
    }
}

/// A file written under a temporary name in its directory and renamed into place by
/// [`AtomicFile::commit`] (after an fsync), so its final name only ever holds a whole file.
/// Dropped without a commit, the temporary file is removed. A path that exists and is not a
/// regular file (`/dev/null`, `/dev/full`, a pipe) is written in place: it cannot be replaced.
pub struct AtomicFile {
    path: PathBuf,
    /// The temporary file, while it is not yet renamed.
    tmp: Option<PathBuf>,
    out: BufWriter<File>,
}

/// Distinguishes temporary files of one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl AtomicFile {
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        let special = std::fs::metadata(path).is_ok_and(|m| !m.is_file());
        if special {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| OutputError::io(path, e))?;
            return Ok(Self {
                path: path.to_path_buf(),
                tmp: None,
                out: BufWriter::new(f),
            });
        }
        // Through a symlink the file it points to is replaced, not the link.
        let target = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = target.with_file_name(format!(
            ".{name}.{}-{}.tmp",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let f = File::create(&tmp).map_err(|e| OutputError::io(path, e))?;
        Ok(Self {
            path: target,
            tmp: Some(tmp),
            out: BufWriter::new(f),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, fsyncs and renames the file into place.
    pub fn commit(&mut self) -> Result<(), OutputError> {
        self.sync()?;
        self.rename()
    }

    /// Flushes and fsyncs: after this only the rename is left.
    fn sync(&mut self) -> Result<(), OutputError> {
        let path = self.path.clone();
        self.out.flush().map_err(|e| OutputError::io(&path, e))?;
        if self.tmp.is_some() {
            self.out
                .get_ref()
                .sync_all()
                .map_err(|e| OutputError::io(&path, e))?;
        }
        Ok(())
    }

    fn rename(&mut self) -> Result<(), OutputError> {
        if let Some(tmp) = self.tmp.take() {
            if let Err(e) = std::fs::rename(&tmp, &self.path) {
                let _ = std::fs::remove_file(&tmp);
                return Err(OutputError::io(&self.path, e));
            }
        }
        Ok(())
    }

    /// Another handle on the file being written (for a writer that wants a `File`, such as the
    /// MCAP writer); what it writes lands in the temporary file that [`AtomicFile::commit`]
    /// renames.
    pub fn file(&self) -> Result<File, OutputError> {
        self.out
            .get_ref()
            .try_clone()
            .map_err(|e| OutputError::io(&self.path, e))
    }

    /// The error of a failed write, naming the final file.
    pub fn error(&self, e: std::io::Error) -> OutputError {
        OutputError::io(&self.path, e)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Commits every file or none: all are flushed and fsynced first, and only when every one of
/// them succeeded are they renamed into place. On an error the temporaries are removed (when
/// the files are dropped) and no final name has changed.
pub fn commit_all(files: &mut [AtomicFile]) -> Result<(), OutputError> {
    for f in files.iter_mut() {
        f.sync()?;
    }
    for f in files.iter_mut() {
        f.rename()?;
    }
    Ok(())
}

/// Whether a file name is one of [`AtomicFile`]'s temporaries (left by a killed process).
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Writes `bytes` to `path` whole or not at all (see [`AtomicFile`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes).map_err(|e| f.error(e))?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_over_an_input_is_refused_through_links() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("s.toml"), "x").unwrap();
        std::os::unix::fs::symlink(d.join("s.toml"), d.join("link.toml")).unwrap();
        std::fs::hard_link(d.join("s.toml"), d.join("hard.toml")).unwrap();
        std::fs::create_dir(d.join("sub")).unwrap();
        for out in ["s.toml", "link.toml", "hard.toml", "sub/../s.toml"] {
            let e = Files::new()
                .input("--scenario", Some(&d.join("s.toml")))
                .output("--out", Some(&d.join(out)))
                .check()
                .unwrap_err()
                .to_string();
            assert!(e.contains("--out") && e.contains("--scenario"), "{e}");
        }
        Files::new()
            .input("--scenario", Some(&d.join("s.toml")))
            .output("--out", Some(&d.join("o.mcap")))
            .output("--summary", Some(&d.join("o.json")))
            .check()
            .unwrap();
        let e = Files::new()
            .output("--out", Some(&d.join("new.json")))
            .output("--summary", Some(&d.join("sub/../new.json")))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("two outputs"), "{e}");
    }

    #[test]
    fn a_failed_write_leaves_no_file_and_a_commit_replaces_whole() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        std::fs::write(&p, "old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"half").unwrap();
        } // dropped: no commit
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "temporary files left: {left:?}");
    }

    #[test]
    fn a_full_device_names_the_file_and_the_cause() {
        let e = write_atomic(Path::new("/dev/full"), b"x")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/full") && e.contains("No space left on device"),
            "{e}"
        );
        use std::os::unix::fs::FileTypeExt;
        let kind = std::fs::metadata("/dev/full").unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/full was replaced");
    }

    #[test]
    fn commit_all_renames_none_when_one_fails() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.toml");
        let mut files = vec![
            AtomicFile::create(&a).unwrap(),
            AtomicFile::create(Path::new("/dev/full")).unwrap(),
        ];
        files[0].write_all(b"robot").unwrap();
        files[1].write_all(b"report").unwrap();
        let e = commit_all(&mut files).unwrap_err().to_string();
        assert!(e.contains("/dev/full") && e.contains("disk is full"), "{e}");
        drop(files);
        assert!(!a.exists(), "a.toml was renamed although /dev/full failed");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }

    #[test]
    fn a_file_where_a_directory_is_wanted_and_the_reverse_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("f");
        std::fs::write(&f, "x").unwrap();
        let e = Files::new()
            .outputs_in("--report", &f, ["index.md"])
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("--report") && e.contains("is a file"), "{e}");
        let e = Files::new()
            .output("--json", Some(dir.path()))
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("--json") && e.contains("is a directory"), "{e}");
    }
}
