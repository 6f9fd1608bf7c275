//! Kinematics of the 3UPS-PS robot (paper Section 2.1; conventions: docs/model.md, Frames and
//! coordinates, Universal joints, Variants).
//!
//! Position (Eqs. 5-6), velocity (Eqs. 7-18) and acceleration (Eqs. 19-23) analysis, written as
//! velocity Jacobians of every body plus the velocity-product ("bias") accelerations at
//! x_dd = 0, so that the dynamics (Eqs. 26-30) is a sum of projected Newton-Euler terms.
//!
//! Errata relative to the paper, followed here:
//! - Eq. (2b) takes omega = phi_dot; for the ZYX angles of Eq. (1) the exact map is
//!   omega = E(phi) phi_dot with E = [Rz Ry e_x, Rz e_y, e_z] (`Variant::Exact`).
//! - Eq. (9) gives only the leg's angular velocity perpendicular to its axis; the U joint also
//!   forces a spin s = (u1.w)(u1.omega_perp) / (1 - (u1.w)^2) about the axis (docs/model.md,
//!   Universal joints).

use nalgebra::{
    Isometry3, Matrix3, Matrix3x4, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3,
    Vector4,
};

use super::model::ModelData;
use super::model::{skew, RobotModel, State, Variant};
use crate::robot::error::ModelError;
pub use crate::robot::names::INTERMEDIATE_LINK_NAMES;
pub use crate::robot::names::LINK_NAMES;
use crate::robot::names::{AXIS_NAMES, LIMB_NAMES};

/// Platform rotation R = Rz(phi_z) Ry(phi_y) Rx(phi_x) (Eq. 1).
pub fn rotation(x: &Vector4<f64>) -> Matrix3<f64> {
    rotation_from_trig(x[1].sin_cos(), x[2].sin_cos(), x[3].sin_cos())
}

/// Eq. (1) from the (sin, cos) of each angle.
#[inline]
fn rotation_from_trig(
    (sx, cx): (f64, f64),
    (sy, cy): (f64, f64),
    (sz, cz): (f64, f64),
) -> Matrix3<f64> {
    Matrix3::new(
        cz * cy,
        cz * sy * sx - sz * cx,
        cz * sy * cx + sz * sx,
        sz * cy,
        sz * sy * sx + cz * cx,
        sz * sy * cx - cz * sx,
        -sy,
        cy * sx,
        cy * cx,
    )
}

/// Euler-rate map E(phi) (omega = E phi_dot) and E_dot phi_dot, for the given variant.
pub fn euler_rate_map(
    variant: Variant,
    x: &Vector4<f64>,
    xd: &Vector4<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    euler_rate_map_trig(variant, x[2].sin_cos(), x[3].sin_cos(), xd)
}

#[inline]
fn euler_rate_map_trig(
    variant: Variant,
    (sy, cy): (f64, f64),
    (sz, cz): (f64, f64),
    xd: &Vector4<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    match variant {
        Variant::Paper => (Matrix3::identity(), Vector3::zeros()),
        Variant::Exact => {
            // Columns: Rz Ry e_x, Rz e_y, e_z.
            let ex = Vector3::new(cz * cy, sz * cy, -sy);
            let ey = Vector3::new(-sz, cz, 0.0);
            let ez = Vector3::z();
            let e = Matrix3::from_columns(&[ex, ey, ez]);
            // d/dt(Rz e_y) = (phi_z' e_z) x Rz e_y; d/dt(Rz Ry e_x) = (phi_z' e_z + phi_y' Rz e_y) x Rz Ry e_x.
            let (dx, dy, dz) = (xd[1], xd[2], xd[3]);
            let w_zy = ez * dz + ey * dy;
            let bias = (ez * dz).cross(&ey) * dy + w_zy.cross(&ex) * dx;
            (e, bias)
        }
    }
}

/// Inverse kinematics (Eq. 6): limb lengths q = [q0, q1, q2, q3] at pose x.
pub fn inverse_kinematics(model: &RobotModel, x: &Vector4<f64>) -> Vector4<f64> {
    let r = rotation(x);
    let p = Vector3::new(0.0, 0.0, x[0]);
    let mut q = Vector4::new(x[0], 0.0, 0.0, 0.0);
    for i in 0..3 {
        q[i + 1] = (p + r * model.a[i] - model.b[i]).norm();
    }
    q
}

/// Limb lengths q (Eq. 6) and rates q_dot = J x_dot (Eq. 7) only: the cheap subset of
/// [`update_kinematics`] that a plant needs after each step.
pub fn limb_lengths_and_rates(
    model: &RobotModel,
    x: &Vector4<f64>,
    xd: &Vector4<f64>,
) -> (Vector4<f64>, Vector4<f64>) {
    let (tx, ty, tz) = (x[1].sin_cos(), x[2].sin_cos(), x[3].sin_cos());
    let rot = rotation_from_trig(tx, ty, tz);
    let (e, _) = euler_rate_map_trig(model.variant, ty, tz, &Vector4::zeros());
    let omega = e * Vector3::new(xd[1], xd[2], xd[3]);
    let p = Vector3::new(0.0, 0.0, x[0]);
    let (mut q, mut qd) = (
        Vector4::new(x[0], 0.0, 0.0, 0.0),
        Vector4::new(xd[0], 0.0, 0.0, 0.0),
    );
    for i in 0..3 {
        let r = rot * model.a[i];
        let l = p + r - model.b[i];
        let n = l.norm();
        q[i + 1] = n;
        qd[i + 1] = (l / n).dot(&(Vector3::new(0.0, 0.0, xd[0]) + omega.cross(&r)));
    }
    (q, qd)
}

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

/// Positions, velocity Jacobians and bias accelerations of every body (Eqs. 5-23).
///
/// Fills `data` in place; allocation-free. Call before [`super::dynamics::update_dynamics`].
pub fn update_kinematics(
    model: &RobotModel,
    data: &mut ModelData,
    x: &Vector4<f64>,
    xd: &Vector4<f64>,
) {
    data.x = *x;
    data.xd = *xd;
    let (tx, ty, tz) = (x[1].sin_cos(), x[2].sin_cos(), x[3].sin_cos());
    data.rot = rotation_from_trig(tx, ty, tz);
    let (e, omega_dot_bias) = euler_rate_map_trig(model.variant, ty, tz, xd);
    data.e_map = e;
    let phid = Vector3::new(xd[1], xd[2], xd[3]);
    let omega = e * phid;
    data.omega = omega;
    data.omega_dot_bias = omega_dot_bias;
    let ez = Vector3::z();
    let p = ez * x[0];

    // Platform centre of mass (Eq. 24 takes it at A0; an offset is kept for payload studies).
    let r_com = data.rot * model.platform_com;
    data.r_com = r_com;
    data.j_vpl = point_jacobian(&r_com, &e);
    data.a_pl_bias = omega_dot_bias.cross(&r_com) + omega.cross(&omega.cross(&r_com));

    data.q[0] = x[0];
    data.qd[0] = xd[0];
    data.jac = Matrix4::zeros();
    data.jac[(0, 0)] = 1.0; // central limb: q0 = z (Eq. 8, first row)

    let spin = model.variant == Variant::Exact;
    for i in 0..3 {
        let leg = &mut data.legs[i];
        let r = data.rot * model.a[i];
        let l = p + r - model.b[i];
        let q = l.norm();
        let w = l / q;
        let j_a = point_jacobian(&r, &e);
        let v_a = j_a * xd;
        let qd = w.dot(&v_a);
        let w_dot = (v_a - w * qd) / q;
        // Eq. 9: omega_perp = w x w_dot = S(w) v_A / q.
        let omega_perp = w.cross(&w_dot);

        // U-joint spin (docs/model.md, Universal joints): omega_leg lies in span{u1, u1'}, i.e. is normal to
        // n = w - (u1.w) u1; solving omega_leg . n = 0 for s gives s = c (u1.omega_perp) / (1 - c^2).
        let u = model.u1[i];
        let c = u.dot(&w);
        let one_m_c2 = 1.0 - c * c;
        let sigma = if spin { c / one_m_c2 } else { 0.0 };
        // u^T S(w) = (u x w)^T.
        let j_spin = (u.cross(&w).transpose() * j_a) * (sigma / q);
        let p_u = u.dot(&omega_perp);
        let s = sigma * p_u;
        let omega_leg = omega_perp + w * s;

        // Bias accelerations (x_dd = 0): Eqs. 19-22 written through l, q, w.
        let a_a_bias = omega_dot_bias.cross(&r) + omega.cross(&omega.cross(&r));
        let qdd_bias = w.dot(&a_a_bias) + w_dot.dot(&v_a); // Eq. 19
        let w_dd_bias = (a_a_bias - w * qdd_bias - w_dot * (2.0 * qd)) / q;
        let operp_dot_bias = w.cross(&w_dd_bias); // w_dot x w_dot = 0
        let omega_dot_leg_bias = if spin {
            let c_dot = u.dot(&w_dot);
            let p_dot = u.dot(&operp_dot_bias);
            let s_dot = ((c_dot * p_u + c * p_dot) * one_m_c2 + 2.0 * c * c * c_dot * p_u)
                / (one_m_c2 * one_m_c2);
            operp_dot_bias + w * s_dot + w_dot * s
        } else {
            operp_dot_bias
        };

        leg.r = r;
        leg.l = l;
        leg.q = q;
        leg.w = w;
        let j_q = w.transpose() * j_a;
        leg.j_a = j_a;
        leg.j_q = j_q;
        leg.j_spin = j_spin;
        leg.v_a = v_a;
        leg.qd = qd;
        leg.w_dot = w_dot;
        leg.omega = omega_leg;
        leg.a_a_bias = a_a_bias;
        leg.qdd_bias = qdd_bias;
        leg.w_dd_bias = w_dd_bias;
        leg.omega_dot_bias = omega_dot_leg_bias;
        leg.a_cyl_bias = w_dd_bias * model.cyl_offset;
        leg.a_pis_bias = a_a_bias - w_dd_bias * model.pis_offset;
        leg.cos_u = c;

        data.q[i + 1] = q;
        data.qd[i + 1] = qd;
        // Eq. 8 row: [w . w0, (a_i x w_i)^T E] (exactly dq_i/dx).
        data.jac
            .fixed_view_mut::<1, 4>(i + 1, 0)
            .copy_from(&(w.transpose() * j_a));
    }
}

/// Velocity Jacobian of a platform point at offset r (world) from A0: v = z_dot e_z + omega x r.
#[inline]
fn point_jacobian(r: &Vector3<f64>, e: &Matrix3<f64>) -> Matrix3x4<f64> {
    let mut j = Matrix3x4::zeros();
    j[(2, 0)] = 1.0;
    j.fixed_view_mut::<3, 3>(0, 1).copy_from(&(-skew(r) * e));
    j
}

/// Limb accelerations q_dd = J x_dd + J_dot x_dot (Eq. 19), after [`update_kinematics`].
pub fn limb_accelerations(data: &ModelData, xdd: &Vector4<f64>) -> Vector4<f64> {
    let mut qdd = data.jac * xdd;
    for i in 0..3 {
        qdd[i + 1] += data.legs[i].qdd_bias;
    }
    qdd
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
/// Returns cond(J). Call after [`update_kinematics`].
pub fn check_pose(model: &RobotModel, data: &ModelData) -> Result<f64, ModelError> {
    check_finite(&State {
        x: data.x,
        xd: data.xd,
    })?;
    check_strokes(model, &data.q)?;
    for (i, leg) in data.legs.iter().enumerate() {
        if leg.cos_u.abs() >= 0.999 {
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

/// Forward kinematics: the pose x whose limb lengths are q, by damped Newton iteration on the
/// inverse kinematics from `guess`. Errors when it does not converge, or converges outside the
/// strokes or onto a singular pose.
pub fn forward_kinematics(
    model: &RobotModel,
    q: &Vector4<f64>,
    guess: &Vector4<f64>,
) -> Result<Vector4<f64>, ModelError> {
    let mut data = ModelData::new();
    let mut x = *guess;
    let zero = Vector4::zeros();
    let mut residual = f64::INFINITY;
    const MAX_ITER: usize = 100;
    for _ in 0..MAX_ITER {
        update_kinematics(model, &mut data, &x, &zero);
        let f = data.q - q;
        residual = f.amax();
        if !residual.is_finite() {
            break;
        }
        if residual < 1e-14 {
            check_strokes(model, &data.q)?;
            let cond = condition_number(&data.jac);
            if cond > model.cond_limit {
                return Err(ModelError::Singular {
                    cond,
                    limit: model.cond_limit,
                });
            }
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

/// U-joint angles (alpha, beta) of each leg at the given leg directions (docs/model.md,
/// Universal joints):
/// beta = asin(w . u1), alpha = atan2(-w . v, w . e_z), v = e_z x u1.
pub fn u_joint_angles(model: &RobotModel, data: &ModelData) -> [(f64, f64); 3] {
    std::array::from_fn(|i| {
        let u = model.u1[i];
        let v = Vector3::z().cross(&u);
        let w = data.legs[i].w;
        let beta = w.dot(&u).clamp(-1.0, 1.0).asin();
        let alpha = (-w.dot(&v)).atan2(w.dot(&Vector3::z()));
        (alpha, beta)
    })
}

/// World poses of every link frame (names in [`LINK_NAMES`]) at pose x, after
/// [`update_kinematics`]. Each frame is the URDF link frame: leg cylinder frames sit at B_i with
/// orientation R_leg = Rot(u1, alpha) Rot(v, beta) R0, pistons at A_i with the same orientation,
/// the platform at A0, the central piston at A0, the central cylinder and base at the origin.
pub fn link_poses(model: &RobotModel, data: &ModelData) -> [Isometry3<f64>; 10] {
    // Shepperd's method (from_rotation_matrix), not the iterative from_matrix: cheap enough to
    // run every recorded period.
    let iso = |p: Vector3<f64>, r: Matrix3<f64>| {
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    };
    let p = Vector3::new(0.0, 0.0, data.x[0]);
    let angles = u_joint_angles(model, data);
    let mut out = [Isometry3::identity(); 10];
    out[1] = iso(p, Matrix3::identity());
    out[2] = iso(p, data.rot);
    for i in 0..3 {
        let u = model.u1[i];
        let v = Vector3::z().cross(&u);
        let r0 = Matrix3::from_columns(&[u, v, Vector3::z()]);
        let (alpha, beta) = angles[i];
        let r1 = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(u), alpha).into_inner();
        let r2 = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(v), beta).into_inner();
        let r_leg = r1 * r2 * r0;
        out[3 + 2 * i] = iso(model.b[i], r_leg);
        out[4 + 2 * i] = iso(model.b[i] + data.legs[i].l, r_leg);
    }
    out
}

/// World poses of the URDF's massless intermediate links (names in [`INTERMEDIATE_LINK_NAMES`])
/// from the body poses of [`link_poses`] (or a plant's), so that every URDF link has a frame:
///
/// - `central_s_link1`, `central_s_link2`: at the central piston's frame origin, rotated by
///   Rz(phi_z), then Rz(phi_z) Ry(phi_y), where R_piston^T R_platform = Rz Ry Rx (Eq. 1). The
///   platform is then Rx(phi_x) from `central_s_link2`, as the URDF's revolutes about z, y, x chain.
/// - `leg{i}_u_cross`: at the leg cylinder's frame origin (B_i), oriented Rot(u1, alpha) R0 =
///   R_leg Ry(-beta) with beta = asin(w . u1), w the cylinder's z axis: the cylinder is then
///   Ry(beta) from the cross, the URDF's second U-joint revolute.
///
/// Allocation-free; cheap enough to run every recorded period.
pub fn intermediate_link_poses(
    model: &RobotModel,
    links: &[Isometry3<f64>; 10],
) -> [Isometry3<f64>; 5] {
    let piston = &links[1];
    let r = (piston.rotation.inverse() * links[2].rotation).to_rotation_matrix();
    let r = r.matrix();
    let phi_z = r[(1, 0)].atan2(r[(0, 0)]);
    let phi_y = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    let s1 = piston * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi_z);
    let s2 = s1 * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi_y);
    let mut out = [
        s1,
        s2,
        Isometry3::identity(),
        Isometry3::identity(),
        Isometry3::identity(),
    ];
    for i in 0..3 {
        let cyl = &links[3 + 2 * i];
        let w = cyl.rotation * Vector3::z();
        let beta = w.dot(&model.u1[i]).clamp(-1.0, 1.0).asin();
        out[2 + i] = cyl * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -beta);
    }
    out
}
