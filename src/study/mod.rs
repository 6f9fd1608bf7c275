//! Model-mismatch robustness studies: grids and Monte Carlo over any scenario key, run in
//! parallel, resumable, shardable across machines, with a statistical report.
//!
//! - [`spec`]: the study file and its expansion into runs with stable ids.
//! - [`exec`]: running (rayon), resuming, sharding, atomic output.
//! - [`table`]: the results table (CSV) and the merge of shards.
//! - [`report`]: distributions per plant and controller, and plots.

pub mod exec;
pub mod report;
pub mod spec;
pub mod table;

pub use exec::{run_study, Shard, StudyError, StudyOptions, StudyOutcome};
pub use spec::Study;
