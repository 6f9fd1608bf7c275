//! Writing the generated description files into a models directory.

use std::path::Path;

use super::{mjcf, urdf};
use crate::config::outputs::write_atomic;
use crate::robot::RobotParams;

/// File names inside the models directory.
pub const URDF_FILE: &str = "upsps.urdf";
pub const MJCF_FILE: &str = "upsps.xml";

/// Writes the URDF and the MJCF into `dir`, each whole or not at all; returns the paths written.
pub fn write_all(params: &RobotParams, dir: &Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (name, text) in [
        (URDF_FILE, urdf::urdf(params)),
        (MJCF_FILE, mjcf::mjcf(params)),
    ] {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes()).map_err(std::io::Error::other)?;
        out.push(path);
    }
    Ok(out)
}
