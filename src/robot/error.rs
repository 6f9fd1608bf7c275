//! Kinematic and dynamic failures of the analytic model.

use thiserror::Error;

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
        "singular pose: the limb Jacobian J^T cannot be solved (a zero pivot: J has lost rank)"
    )]
    SingularJacobian,
    #[error(
        "universal joint of leg {leg} at its singularity (|w . u1| = {cos:.6}, must be < 0.999)"
    )]
    UJointSingular { leg: usize, cos: f64 },
    #[error("mass matrix is not positive definite at this state")]
    MassMatrixNotPd,
    #[error("forward kinematics did not converge: residual {residual:.3e} m after {iterations} iterations")]
    FkNoConvergence { residual: f64, iterations: usize },
}
