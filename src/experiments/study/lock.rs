//! The exclusive lock of a study directory: `flock` on `DIR/study.lock`, which records the
//! holder's pid. The kernel drops the lock when the holder exits, even after `kill -9`, so a
//! stale lock file never blocks a later run.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::path::Path;

use super::files::{io_err, StudyError};

/// Held while alive; dropping it (or the process ending) releases the lock.
#[derive(Debug)]
pub struct StudyLock {
    _file: File,
}

impl StudyLock {
    /// Takes the lock of `dir` (which must exist), or refuses naming the holder's pid.
    pub fn acquire(dir: &Path) -> Result<Self, StudyError> {
        let path = dir.join("study.lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| io_err(&path, e))?;
        // SAFETY: flock on a file descriptor we own; no memory is shared with the call.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let err = std::io::Error::last_os_error();
            if err.raw_os_error() != Some(libc::EWOULDBLOCK) {
                return Err(io_err(&path, err));
            }
            let mut pid = String::new();
            let _ = file.read_to_string(&mut pid);
            let pid = pid.trim();
            return Err(StudyError::Locked {
                dir: dir.to_path_buf(),
                pid: (!pid.is_empty()).then(|| pid.to_string()),
            });
        }
        let write = |f: &mut File| -> std::io::Result<()> {
            f.set_len(0)?;
            f.rewind()?;
            writeln!(f, "{}", std::process::id())?;
            f.flush()
        };
        write(&mut file).map_err(|e| io_err(&path, e))?;
        Ok(Self { _file: file })
    }
}
