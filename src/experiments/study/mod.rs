//! Model-mismatch robustness studies: grids and Monte Carlo over any scenario key, run in
//! parallel, resumable, shardable across machines, with a statistical report.
//!
//! - [`spec`]: the study file and its expansion into runs with stable ids.
//! - [`exec`]: running (rayon), resuming, sharding.
//! - [`files`]: the study error and atomic, hashed output files.
//! - [`table`]: the results table (CSV) and the merge of shards.
//! - [`report`]: distributions per plant and controller, and plots.

pub mod exec;
pub mod files;
pub mod report;
pub mod spec;
pub mod table;

pub use exec::{run_study, Shard, StudyOptions, StudyOutcome};
pub use files::StudyError;
pub use spec::Study;
