//! Kinematics of the 3UPS-PS robot (paper Section 2.1; conventions: docs/model.md, Frames and
//! coordinates, Universal joints, Variants).
//!
//! [`update_kinematics`] is the position and velocity pass: the result is accessible through
//! `data.rot`, `data.e_map`, `data.omega`, `data.legs`, `data.q`, `data.qd` and `data.jac`.
//! [`inverse_kinematics`] and [`limb_lengths_and_rates`] are its cheap subsets.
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

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};

use super::model::{skew, LegData, ModelData, RobotModel, Variant};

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

    let frame = PlatformFrame {
        rot: data.rot,
        p,
        e,
        omega,
        omega_dot_bias,
        spin: model.variant == Variant::Exact,
    };
    for i in 0..3 {
        update_leg(model, &frame, i, xd, &mut data.legs[i]);
        let leg = &data.legs[i];
        data.q[i + 1] = leg.q;
        data.qd[i + 1] = leg.qd;
        // Eq. 8 row: [w . w0, (a_i x w_i)^T E] (exactly dq_i/dx).
        data.jac
            .fixed_view_mut::<1, 4>(i + 1, 0)
            .copy_from(&leg.j_q);
    }
}

/// What every leg's pass needs of the platform's: rotation, A0 (p = z e_z), E(phi), omega,
/// the bias of omega_dot, and whether the U joints impose their spin (the exact variant).
struct PlatformFrame {
    rot: Matrix3<f64>,
    p: Vector3<f64>,
    e: Matrix3<f64>,
    omega: Vector3<f64>,
    omega_dot_bias: Vector3<f64>,
    spin: bool,
}

/// Leg `i`'s length, direction, Jacobians, U-joint spin and bias accelerations (Eqs. 6-22).
#[inline(always)]
fn update_leg(
    model: &RobotModel,
    frame: &PlatformFrame,
    i: usize,
    xd: &Vector4<f64>,
    leg: &mut LegData,
) {
    let (e, omega, omega_dot_bias, spin) =
        (&frame.e, &frame.omega, &frame.omega_dot_bias, frame.spin);
    let r = frame.rot * model.a[i];
    let l = frame.p + r - model.b[i];
    let q = l.norm();
    let w = l / q;
    let j_a = point_jacobian(&r, e);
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
