//! `upsps-twin bench`: the twin's speed beside MuJoCo's, measured in one invocation on
//! one machine, with the accuracy of every timed plant setting beside its speed.
//!
//! The Rust side is timed in-process by [`Harness`] (criterion's scheme without its statistics:
//! warm-up, batches sized to a target duration, the median of repeated batches), in wall-clock
//! and in this thread's CPU time: on a shared machine wall time also counts the time spent
//! waiting for a core, CPU time does not, so ratios and targets are judged on CPU time and both
//! are reported. The MuJoCo side is `validation/bench_mujoco.py` (a C loop against the wheel's
//! libmujoco: no Python per call) run with the tests' virtual environment.
//!
//! Accuracy: the open-loop forces of models/scenarios/open_loop_fast.toml (the paper's move in
//! 1 s, feedforward inverse dynamics, no friction, no disturbance) drive every plant setting for
//! 0.5 s; the reference "exact" solution is the analytic plant at [`EXACT_SUBSTEPS`] RK4 steps per
//! millisecond. The feedforward controller ignores the measured state, so every plant receives
//! the same force history.

mod harness;
mod mujoco;
mod suite;
mod table;
mod targets;

pub use harness::{median, thread_cpu_seconds, Batch, Harness, Timing};
pub use mujoco::{MujocoResult, MujocoSide};
pub use suite::*;
pub use table::{format_table, format_targets};
pub use targets::targets;
