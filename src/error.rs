//! Library errors. Each names the file, field or axis at fault and the allowed range, so that a
//! user can act on the one-line message the CLI prints.

use thiserror::Error;

/// A configuration file (robot, scenario, study) that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {msg}")]
    Parse { file: String, msg: String },
    #[error("{file}: field `{field}` {msg}")]
    Invalid {
        file: String,
        field: String,
        msg: String,
    },
}

/// Reads a configuration file; the error names it.
pub fn read_config(path: &std::path::Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: path.display().to_string(),
        source: e,
    })
}

impl ConfigError {
    pub fn parse(file: &str, e: &toml::de::Error) -> Self {
        // toml's message spans several lines (a source excerpt); keep it on one line.
        let msg = e.message().trim().replace('\n', "; ");
        let at = e
            .span()
            .map(|s| format!(" (at byte {})", s.start))
            .unwrap_or_default();
        ConfigError::Parse {
            file: file.to_string(),
            msg: format!("malformed TOML: {msg}{at}"),
        }
    }
}

/// Names of the generalised coordinates, for messages.
pub const AXIS_NAMES: [&str; 4] = ["z", "phi_x", "phi_y", "phi_z"];
/// Names of the actuated limbs, for messages.
pub const LIMB_NAMES: [&str; 4] = ["central limb q0", "leg 1 q1", "leg 2 q2", "leg 3 q3"];

/// Kinematic and dynamic failures of the analytic model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("non-finite state: {what} {axis} is {value}")]
    NonFinite {
        what: &'static str,
        axis: &'static str,
        value: f64,
    },
    #[error("{limb} length {length:.6} m is outside its stroke [{min}, {max}] m")]
    StrokeLimit {
        limb: &'static str,
        length: f64,
        min: f64,
        max: f64,
    },
    #[error(
        "singular pose: the limb Jacobian's condition number is {cond:.3e}, above the limit {limit:.1e} \
         (the 3UPS-PS geometry is singular in yaw where every leg lies in its radial plane, e.g. phi = 0)"
    )]
    Singular { cond: f64, limit: f64 },
    #[error(
        "universal joint of leg {leg} at its singularity (|w . u1| = {cos:.6}, must be < 0.999)"
    )]
    UJointSingular { leg: usize, cos: f64 },
    #[error("mass matrix is not positive definite at this state")]
    MassMatrixNotPd,
    #[error("forward kinematics did not converge: residual {residual:.3e} m after {iterations} iterations")]
    FkNoConvergence { residual: f64, iterations: usize },
}
