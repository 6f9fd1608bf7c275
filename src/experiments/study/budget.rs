//! What a study will take before it starts: output bytes (rows and MCAPs) against the free
//! space of the output's file system, and memory (a working set per worker, independent of
//! the study's size) against the memory available. What cannot fit is refused up front.

use std::path::Path;

use super::files::StudyError;
use super::spec::Study;
use crate::run::scenario::{PlantKind, Scenario};

/// Bytes of one run's row file (pretty JSON of ids, factors and the summary), rounded up.
pub const ROW_JSON_BYTES: u64 = 4096;
/// Bytes per recorded sample of a run's MCAP (every channel, compressed), rounded up.
const MCAP_BYTES_PER_SAMPLE: u64 = 512;
/// Fixed part of an MCAP: metadata, the URDF, the scenario and robot files, the summary.
const MCAP_FIXED_BYTES: u64 = 64 * 1024;
/// Working set of one worker thread: the analytic plant, and rapier's world.
const WORKER_BYTES_ANALYTIC: u64 = 16 << 20;
const WORKER_BYTES_RAPIER: u64 = 64 << 20;
/// One row held by `study report` (which needs every value for its percentiles), rounded up.
pub const REPORT_ROW_BYTES: u64 = 2048;
/// The process itself, the study and the table writer's buffer.
const BASE_BYTES: u64 = 32 << 20;

/// The per-run MCAP estimate: the one function to point at a shared per-run budget.
pub fn mcap_bytes_per_run(scenario: &Scenario, decimation: usize) -> u64 {
    let samples = scenario.steps() as u64 / decimation.max(1) as u64 + 1;
    MCAP_FIXED_BYTES + samples * MCAP_BYTES_PER_SAMPLE
}

/// The estimate of one `study run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    pub runs: u64,
    pub output_bytes: u64,
    pub memory_bytes: u64,
    /// Whether the estimate counts MCAPs.
    pub mcap: bool,
}

impl Budget {
    pub fn estimate(study: &Study, runs: u64, mcap_decimation: Option<usize>, jobs: usize) -> Self {
        let per_run =
            ROW_JSON_BYTES + mcap_decimation.map_or(0, |d| mcap_bytes_per_run(&study.base, d));
        let worker = if study.file.plants.contains(&PlantKind::Rapier) {
            WORKER_BYTES_RAPIER
        } else {
            WORKER_BYTES_ANALYTIC
        };
        Self {
            runs,
            output_bytes: runs.saturating_mul(per_run),
            memory_bytes: BASE_BYTES + jobs as u64 * worker,
            mcap: mcap_decimation.is_some(),
        }
    }

    /// Refuses what cannot fit in `free_disk` / `free_memory` bytes (None: unknown, not checked).
    pub fn check(
        &self,
        free_disk: Option<u64>,
        free_memory: Option<u64>,
    ) -> Result<(), StudyError> {
        if let Some(free) = free_disk {
            if self.output_bytes > free {
                return Err(StudyError::Disk {
                    runs: self.runs,
                    need_bytes: self.output_bytes,
                    row_bytes: ROW_JSON_BYTES,
                    mcap: self.mcap,
                    free_bytes: free,
                });
            }
        }
        if let Some(free) = free_memory {
            if self.memory_bytes > free {
                return Err(StudyError::Memory {
                    need_bytes: self.memory_bytes,
                    free_bytes: free,
                });
            }
        }
        Ok(())
    }
}

/// Free bytes for an unprivileged user on the file system of `path` (or its nearest
/// existing ancestor), from `statvfs`.
pub fn free_disk_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let mut p = std::path::absolute(path).ok()?;
    while !p.exists() {
        p = p.parent()?.to_path_buf();
    }
    let c = std::ffi::CString::new(p.as_os_str().as_bytes()).ok()?;
    // SAFETY: statvfs writes only into the struct we pass; the path is NUL-terminated.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut s) };
    (rc == 0).then(|| s.f_bavail as u64 * s.f_frsize as u64)
}

use crate::config::memory::available_memory_bytes;

/// Refuses a report of `rows` rows that cannot be held in the memory available.
pub fn check_report_memory(rows: u64) -> Result<(), StudyError> {
    let need = BASE_BYTES + rows.saturating_mul(REPORT_ROW_BYTES);
    match available_memory_bytes() {
        Some(free) if need > free => Err(StudyError::ReportMemory {
            rows,
            need_bytes: need,
            free_bytes: free,
        }),
        _ => Ok(()),
    }
}
