//! Robot description files generated from `models/robot.toml`: the URDF (read by the rapier
//! plant and Rerun) and the MJCF (read by MuJoCo in `validation/`). Numbers are written with
//! full f64 precision (Rust's shortest round-trip form), so the files are exact.

pub mod files;
pub mod format;
pub mod mjcf;
pub mod urdf;

pub use files::{write_all, MJCF_FILE, URDF_FILE};
pub use format::{num, vec3};
