//! Forward kinematics: the platform pose x from measured limb lengths q (the inverse of Eq. 6,
//! which has no closed form for this robot). The result is returned; `data` is scratch.

use nalgebra::{Matrix4, Vector4};

use super::checks::{check_strokes, condition_number};
use super::error::ModelError;
use super::kinematics::update_kinematics;
use super::model::{ModelData, RobotModel};

/// Forward kinematics: the pose x whose limb lengths are q, by damped Newton iteration on the
/// inverse kinematics from `guess`. Errors when it does not converge, or converges outside the
/// strokes or onto a singular pose.
pub fn forward_kinematics(
    model: &RobotModel,
    q: &Vector4<f64>,
    guess: &Vector4<f64>,
) -> Result<Vector4<f64>, ModelError> {
    let mut data = ModelData::new();
    let x = solve_limb_lengths(model, &mut data, q, guess)?;
    check_strokes(model, &data.q)?;
    let cond = condition_number(&data.jac);
    if cond > model.cond_limit {
        return Err(ModelError::Singular {
            cond,
            limit: model.cond_limit,
        });
    }
    Ok(x)
}

/// The Newton iteration of [`forward_kinematics`] alone, in the caller's workspace: `data` is
/// left holding the kinematics at the returned pose (zero rates), J included. No stroke or
/// singularity check (the online estimator's per-period use, where the regressor's solve
/// refuses a singular J).
pub fn solve_limb_lengths(
    model: &RobotModel,
    data: &mut ModelData,
    q: &Vector4<f64>,
    guess: &Vector4<f64>,
) -> Result<Vector4<f64>, ModelError> {
    let mut x = *guess;
    let zero = Vector4::zeros();
    let mut residual = f64::INFINITY;
    const MAX_ITER: usize = 100;
    for _ in 0..MAX_ITER {
        update_kinematics(model, data, &x, &zero);
        let f = data.q - q;
        residual = f.amax();
        if !residual.is_finite() {
            break;
        }
        if residual < 1e-14 {
            return Ok(x);
        }
        // Levenberg-Marquardt step: robust where J is ill-conditioned near the yaw singularity.
        let jt = data.jac.transpose();
        let jtj = jt * data.jac;
        let lambda = 1e-12 * jtj.trace();
        let a = jtj + Matrix4::identity() * lambda;
        let Some(dx) = a.cholesky().map(|c| c.solve(&(jt * f))) else {
            break;
        };
        x -= dx;
    }
    Err(ModelError::FkNoConvergence {
        residual,
        iterations: MAX_ITER,
    })
}
