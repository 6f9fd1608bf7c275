//! Robot description files generated from `models/robot.toml`: the URDF (read by the rapier
//! plant and Rerun) and the MJCF (read by MuJoCo in `validation/`). Numbers are written with
//! full f64 precision (Rust's shortest round-trip form), so the files are exact.

pub mod mjcf;
pub mod urdf;

use std::path::Path;

use crate::robot::RobotParams;

/// File names inside the models directory.
pub const URDF_FILE: &str = "upsps.urdf";
pub const MJCF_FILE: &str = "upsps.xml";

/// Writes the URDF and the MJCF into `dir`; returns the paths written.
pub fn write_all(params: &RobotParams, dir: &Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (name, text) in [
        (URDF_FILE, urdf::urdf(params)),
        (MJCF_FILE, mjcf::mjcf(params)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text)?;
        out.push(path);
    }
    Ok(out)
}

/// A number in its shortest exact (round-trip) decimal form.
pub fn num(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    format!("{v:?}")
}

/// Three numbers separated by spaces.
pub fn vec3(v: &[f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}
