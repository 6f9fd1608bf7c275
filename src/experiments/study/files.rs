//! The study's error type and the file helpers every study file goes through.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::config::outputs::OutputError;
use crate::config::ConfigError;
use crate::experiments::plot::PlotError;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{path}: {msg}")]
    Io { path: String, msg: String },
    /// An output file that cannot be written (the atomic writer's error names it).
    #[error(transparent)]
    Write(#[from] OutputError),
    #[error(transparent)]
    Shard(#[from] ShardError),
    #[error(transparent)]
    Font(#[from] PlotError),
    #[error("--jobs {jobs}: allowed range [1, {max}]")]
    Jobs { jobs: usize, max: usize },
    #[error("--bound {bound}: allowed range (0, inf)")]
    Bound { bound: f64 },
    #[error(
        "--out: the study's {runs} runs need about {:.2} GB ({row_bytes} bytes per row file{}); \
         the output's file system has {:.2} GB free; {}",
        gb(.need_bytes),
        plus_mcaps(.mcap),
        gb(.free_bytes),
        disk_advice(.mcap)
    )]
    Disk {
        runs: u64,
        need_bytes: u64,
        row_bytes: u64,
        mcap: bool,
        free_bytes: u64,
    },
    #[error(
        "--jobs: the workers need about {:.2} GB of memory; {:.2} GB are available; use fewer --jobs",
        gb(.need_bytes),
        gb(.free_bytes)
    )]
    Memory { need_bytes: u64, free_bytes: u64 },
    #[error(
        "report: {rows} rows need about {:.2} GB of memory, {:.2} GB are available; report each shard's directory instead",
        gb(.need_bytes),
        gb(.free_bytes)
    )]
    ReportMemory {
        rows: u64,
        need_bytes: u64,
        free_bytes: u64,
    },
    #[error("{}: in use by another study process (pid {}); wait for it to end or use another --out",
        .dir.display(), .pid.as_deref().unwrap_or("unknown"))]
    Locked { dir: PathBuf, pid: Option<String> },
    #[error("{}: holds results of a different study: {why}; use another --out, or --force to discard them",
        .dir.display())]
    DifferentStudy { dir: PathBuf, why: String },
    #[error("{}: not a study directory (no {file})", .dir.display())]
    NotStudyDir { dir: PathBuf, file: String },
    #[error("{}: is not empty and holds no study; {advice}", .dir.display())]
    Foreign { dir: PathBuf, advice: String },
    #[error("no directories to merge")]
    NothingToMerge,
    #[error("{} and {} hold different studies ({why}); refusing to merge", .first.display(), .other.display())]
    DifferentStudies {
        first: PathBuf,
        other: PathBuf,
        why: String,
    },
    #[error("{} is shard {shard} but {} is of {count} shards; merge shards of one split", .dir.display(), .first.display())]
    ShardSplit {
        dir: PathBuf,
        shard: String,
        first: PathBuf,
        count: usize,
    },
    #[error("{} and {} are both shard {shard}; shards overlap", .first.display(), .second.display())]
    ShardOverlap {
        first: PathBuf,
        second: PathBuf,
        shard: String,
    },
    #[error("{missing} of {total} runs are missing (first: {}); run the missing shards first", .first.join(", "))]
    Missing {
        missing: u64,
        total: u64,
        first: Vec<String>,
    },
    #[error("--out {}: holds another study ({why}); merge into a new or empty directory", .out.display())]
    OutHoldsAnother { out: PathBuf, why: String },
}

fn gb(bytes: &u64) -> f64 {
    *bytes as f64 / 1e9
}

fn plus_mcaps(mcap: &bool) -> &'static str {
    if *mcap {
        " plus the MCAPs"
    } else {
        ""
    }
}

fn disk_advice(mcap: &bool) -> &'static str {
    if *mcap {
        "use --no-mcap, a larger --mcap-decimation, or --shard"
    } else {
        "use --shard or --max-runs, or free space"
    }
}

/// A shard that `--shard` or the batch system's variables do not give as 0 <= I < N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard `{text}`: expected I/N, e.g. 0/4")]
    Form { text: String },
    #[error("--shard `{text}`: I is not a whole number")]
    Index { text: String },
    #[error("--shard `{text}`: N is not a whole number")]
    Count { text: String },
    #[error("--shard {index}/{count}: need 0 <= I < N")]
    Range { index: u64, count: u64 },
    #[error("{var}=`{value}`: not a whole number; allowed range [0, inf)")]
    Variable { var: &'static str, value: String },
    #[error("{index_var}={index} with {count_var}={count}: need 0 <= {index_var} < {count_var}")]
    VariableRange {
        index_var: &'static str,
        index: u64,
        count_var: &'static str,
        count: u64,
    },
    #[error("{set} is set but {unset} is not; set both (or pass --shard I/N)")]
    Unpaired {
        set: &'static str,
        unset: &'static str,
    },
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes `bytes` to `path` atomically, through the crate's one atomic writer.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    Ok(crate::config::outputs::write_atomic(path, bytes)?)
}
