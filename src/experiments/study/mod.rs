//! Model-mismatch robustness studies: grids and Monte Carlo over any scenario key (and robots
//! drawn from an identification report), run in parallel, resumable after a kill, shardable
//! across machines, locked against a second process, with a statistical report.
//!
//! - [`spec`]: the study file and its checks; [`expand`]: each run from its index;
//!   [`keys`]: paths into scenario and robot tables, reserved names.
//! - [`resolved`]: the study's inputs stored with its results, and their fingerprint.
//! - [`robot_draw`]: the robot distribution of an identification report.
//! - [`exec`]: running, resuming, sharding; [`lock`]: the directory lock;
//!   [`budget`]: output and memory estimates; [`progress`]: the progress line.
//! - [`files`]: the study error and atomic output files.
//! - [`table`]: the results table (CSV); [`merge`]: the merge of shards.
//! - [`report`]: distributions per plant and controller, the bound probability, plots.

pub mod budget;
pub mod exec;
pub mod expand;
pub mod files;
pub mod keys;
pub mod lock;
pub mod merge;
pub mod progress;
pub mod report;
pub mod resolved;
pub mod robot_draw;
pub mod spec;
pub mod table;

pub use exec::{run_study, Shard, StudyOptions, StudyOutcome};
pub use files::{ShardError, StudyError};
pub use spec::Study;
