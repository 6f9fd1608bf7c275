//! `study merge`: joins shard directories of one study (same fingerprint, one directory per
//! shard, every run present) into one directory, streaming run by run.

use std::path::Path;

use super::expand::run_id;
use super::files::{io_err, write_atomic, StudyError};
use super::lock::StudyLock;
use super::resolved::{refuse_foreign, DirMeta};
use super::spec::Study;
use super::table::{read_row, TableWriter};
use super::Shard;

/// How many missing run ids a message lists.
pub const LIST_FIRST: usize = 5;

fn meta_of(d: &Path) -> Result<DirMeta, StudyError> {
    DirMeta::read(d)?.ok_or_else(|| StudyError::NotStudyDir {
        dir: d.to_path_buf(),
        file: "study.json".into(),
    })
}

/// Merges `dirs` into `out`; returns the number of runs.
pub fn merge(dirs: &[&Path], out: &Path) -> Result<u64, StudyError> {
    let Some(first) = dirs.first() else {
        return Err(StudyError::NothingToMerge);
    };
    let meta0 = meta_of(first)?;
    let shards = shard_dirs(dirs, &meta0)?;
    let study = Study::load_dir(first)?;
    check_complete(&study, &shards)?;
    // The output: new, empty, or an earlier merge of the same study.
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    let _lock = StudyLock::acquire(out)?;
    let merged = DirMeta {
        fingerprint: meta0.fingerprint.clone(),
        shard: Shard::ALL.label(),
    };
    match DirMeta::read(out)? {
        Some(m) if m == merged => {}
        Some(m) => {
            let why = m
                .fingerprint
                .difference(&merged.fingerprint)
                .unwrap_or_else(|| format!("it is shard {}", m.shard));
            return Err(StudyError::OutHoldsAnother {
                out: out.to_path_buf(),
                why,
            });
        }
        None => refuse_foreign(out, "merge into a new or empty --out")?,
    }
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs).map_err(|e| io_err(&runs, e))?;
    study.resolved.write(out)?;
    merged.write(out)?;
    copy_runs(&study, &shards, &runs, &out.join("results.csv"))
}

/// The directory of each shard, by shard index: all of one study (that of `first`, the first
/// directory) and one split, each shard once.
fn shard_dirs<'a>(dirs: &[&'a Path], meta0: &DirMeta) -> Result<Vec<Option<&'a Path>>, StudyError> {
    let first = dirs[0];
    let mut shards: Vec<Option<&Path>> = Vec::new();
    for d in dirs {
        let m = meta_of(d)?;
        if let Some(why) = meta0.fingerprint.difference(&m.fingerprint) {
            return Err(StudyError::DifferentStudies {
                first: first.to_path_buf(),
                other: d.to_path_buf(),
                why,
            });
        }
        let s = Shard::parse(&m.shard)?;
        if shards.is_empty() {
            shards = vec![None; s.count as usize];
        }
        if s.count as usize != shards.len() {
            return Err(StudyError::ShardSplit {
                dir: d.to_path_buf(),
                shard: m.shard,
                first: first.to_path_buf(),
                count: shards.len(),
            });
        }
        if let Some(other) = shards[s.index as usize].replace(d) {
            return Err(StudyError::ShardOverlap {
                first: other.to_path_buf(),
                second: d.to_path_buf(),
                shard: m.shard,
            });
        }
    }
    Ok(shards)
}

/// Every run must be there before anything is written.
fn check_complete(study: &Study, shards: &[Option<&Path>]) -> Result<(), StudyError> {
    let n = shards.len() as u64;
    let (mut missing, mut listed) = (0u64, Vec::new());
    for index in 0..study.run_count() {
        let id = run_id(study, index);
        let present = match shards[(index % n) as usize] {
            Some(d) => read_row(&d.join("runs"), &id, index)
                .map_err(|e| io_err(&d.join(format!("runs/{id}.json")), e))?
                .is_some(),
            None => false,
        };
        if !present {
            missing += 1;
            if listed.len() < LIST_FIRST {
                listed.push(id);
            }
        }
    }
    if missing > 0 {
        return Err(StudyError::Missing {
            missing,
            total: study.run_count(),
            first: listed,
        });
    }
    Ok(())
}

/// Copies every run's row file (and MCAP) into `runs` and streams the table; the rows written.
fn copy_runs(
    study: &Study,
    shards: &[Option<&Path>],
    runs: &Path,
    table: &Path,
) -> Result<u64, StudyError> {
    let n = shards.len() as u64;
    let mut table = TableWriter::create(table, &study.factor_keys())?;
    for index in 0..study.run_count() {
        let id = run_id(study, index);
        let src = shards[(index % n) as usize]
            .expect("checked above")
            .join("runs");
        let mcap = src.join(format!("{id}.mcap"));
        if mcap.exists() {
            let dst = runs.join(format!("{id}.mcap"));
            let tmp = runs.join(format!("{id}.mcap.tmp-{}", std::process::id()));
            std::fs::copy(&mcap, &tmp).map_err(|e| io_err(&mcap, e))?;
            std::fs::rename(&tmp, &dst).map_err(|e| io_err(&dst, e))?;
        }
        let json = src.join(format!("{id}.json"));
        let bytes = std::fs::read(&json).map_err(|e| io_err(&json, e))?;
        write_atomic(&runs.join(format!("{id}.json")), &bytes)?;
        if let Some(row) = read_row(&src, &id, index).map_err(|e| io_err(&json, e))? {
            table.push(&row)?;
        }
    }
    table.finish()
}
