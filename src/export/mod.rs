//! Robot description files generated from `models/robot.toml`: the URDF (read back by
//! [`urdf_model`] for the rapier plant and the transform tree, and by Rerun) and the MJCF (read by MuJoCo in `validation/`). Numbers are written with
//! full f64 precision (Rust's shortest round-trip form), so the files are exact.

pub mod files;
pub mod format;
pub mod mjcf;
pub mod urdf;
pub mod urdf_model;

pub use files::{write_all, MJCF_FILE, URDF_FILE};
pub use format::{num, vec3};
