//! The checks a pose must pass before the model is used there: finite, every limb inside its
//! stroke, the U joints regular, and the limb Jacobian J well conditioned (docs/model.md,
//! Checks). [`check_pose`] runs them all after [`super::kinematics::update_kinematics`] and
//! returns cond(J).

use nalgebra::{Matrix4, Vector4};

use super::error::ModelError;
use super::model::{ModelData, RobotModel, State};
use super::names::{AXIS_NAMES, LIMB_NAMES};

/// |w_i . u1| at and above which a leg's universal joint counts as singular.
pub const U_JOINT_COS_LIMIT: f64 = 0.999;

/// Rejects NaN/inf in a state, naming the axis.
pub fn check_finite(state: &State) -> Result<(), ModelError> {
    for i in 0..4 {
        if !state.x[i].is_finite() {
            return Err(ModelError::NonFinite {
                what: "position",
                axis: AXIS_NAMES[i],
                value: state.x[i],
            });
        }
        if !state.xd[i].is_finite() {
            return Err(ModelError::NonFinite {
                what: "velocity",
                axis: AXIS_NAMES[i],
                value: state.xd[i],
            });
        }
    }
    Ok(())
}

/// Checks every limb length against its stroke.
pub fn check_strokes(model: &RobotModel, q: &Vector4<f64>) -> Result<(), ModelError> {
    for i in 0..4 {
        let [min, max] = model.stroke[i];
        if !(q[i] >= min && q[i] <= max) {
            return Err(ModelError::StrokeLimit {
                limb: LIMB_NAMES[i],
                length: q[i],
                min,
                max,
            });
        }
    }
    Ok(())
}

/// 2-norm condition number of the limb Jacobian J (infinite when singular or not finite).
/// The singular values come from one-sided (Hestenes) Jacobi on J's columns: plane rotations
/// until the columns are orthogonal, whose norms are then the singular values. It never forms
/// J^T J, so even the smallest singular value keeps its relative accuracy (J^T J would square
/// the condition number), and for 4 x 4 it takes half the instructions of nalgebra's
/// symmetric eigenvalue solver on J^T J (it runs in every CTC step).
pub fn condition_number(jac: &Matrix4<f64>) -> f64 {
    if !jac.iter().all(|v| v.is_finite()) {
        return f64::INFINITY;
    }
    let mut a = *jac;
    // Converges quadratically: 4-6 sweeps for 4 x 4; the cap only guards the loop.
    for _ in 0..40 {
        let mut rotated = false;
        for i in 0..3 {
            for j in i + 1..4 {
                let (ci, cj) = (a.column(i), a.column(j));
                let (alpha, beta, gamma) = (ci.norm_squared(), cj.norm_squared(), ci.dot(&cj));
                // A remaining cosine delta between two columns moves the singular values by
                // ~delta^2 relative: 1e-8 is at the rounding level.
                if gamma.abs() <= 1e-8 * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for r in 0..4 {
                    let (x, y) = (a[(r, i)], a[(r, j)]);
                    a[(r, i)] = c * x - s * y;
                    a[(r, j)] = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let norms = Vector4::from_fn(|k, _| a.column(k).norm());
    let (lo, hi) = (norms.min(), norms.max());
    if lo > 0.0 && hi.is_finite() {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Validates a state for the model: finite, within the strokes, U joints regular, J regular.
/// Returns cond(J). Call after [`super::kinematics::update_kinematics`].
pub fn check_pose(model: &RobotModel, data: &ModelData) -> Result<f64, ModelError> {
    check_finite(&State {
        x: data.x,
        xd: data.xd,
    })?;
    check_strokes(model, &data.q)?;
    for (i, leg) in data.legs.iter().enumerate() {
        if leg.cos_u.abs() >= U_JOINT_COS_LIMIT {
            return Err(ModelError::UJointSingular {
                leg: i + 1,
                cos: leg.cos_u,
            });
        }
    }
    let cond = condition_number(&data.jac);
    if cond.is_nan() || cond > model.cond_limit {
        return Err(ModelError::Singular {
            cond,
            limit: model.cond_limit,
        });
    }
    Ok(cond)
}
