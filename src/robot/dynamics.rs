//! Dynamics by the virtual-work principle (paper Section 2.2, Eqs. 24-30).
//!
//! With every body's velocity Jacobian J_b (x_dot -> COM velocity) and J_wb (x_dot -> angular
//! velocity) from [`super::kinematics`], Eq. (26b) reads
//!
//! sum_b J_b^T (m_b a_b - m_b g) + J_wb^T (I_b alpha_b + omega_b x I_b omega_b) = J^T tau + Q_ext,
//!
//! and substituting a_b = J_b x_dd + a_b,bias gives Eq. (27): J^T tau = M x_dd + C + G - Q_ext with
//! M = sum J_b^T m_b J_b + J_wb^T I_b J_wb (Eq. 28), C the velocity-product terms, and
//! G = -sum J_b^T m_b g (Eq. 30). External wrenches enter as Q_ext = J_c^T [f; n] (Eq. 34 with
//! J_c of Eq. 29; the paper's tau_B is -Q_ext).
//!
//! [`update_dynamics`] fills `data.mass`, `data.coriolis` and `data.gravity` after
//! [`super::kinematics::update_kinematics`] ([`evaluate`] runs both); [`inverse_dynamics`] and
//! [`forward_dynamics`] then solve Eq. 27 for tau or x_dd and return it.

use nalgebra::{Matrix3x4, Matrix4, Vector3, Vector4};

use super::kinematics::update_kinematics;
use super::model::{ModelData, RobotModel};
use crate::robot::ModelError;

/// Adds a body's projected Newton-Euler terms to M, C and G.
#[inline]
#[allow(clippy::too_many_arguments)]
fn add_point_mass(
    m: f64,
    j_v: &Matrix3x4<f64>,
    a_bias: &Vector3<f64>,
    g: &Vector3<f64>,
    mass: &mut Matrix4<f64>,
    cor: &mut Vector4<f64>,
    grav: &mut Vector4<f64>,
) {
    let jt = j_v.transpose();
    *mass += jt * j_v * m;
    *cor += jt * (a_bias * m);
    *grav -= jt * (g * m);
}

/// M(x), C(x, x_dot), G(x) (Eqs. 27-30) from the kinematics already in `data`.
pub fn update_dynamics(model: &RobotModel, data: &mut ModelData) {
    let g = model.gravity;
    let mut mass = Matrix4::zeros();
    let mut cor = Vector4::zeros();
    let mut grav = Vector4::zeros();

    // Moving platform (Eq. 24): translation through J_vpl, rotation through J_c = [0 E].
    add_point_mass(
        model.platform_mass,
        &data.j_vpl,
        &data.a_pl_bias,
        &g,
        &mut mass,
        &mut cor,
        &mut grav,
    );
    let i_w = data.rot * model.platform_inertia * data.rot.transpose();
    let e = data.e_map;
    let omega = data.omega;
    let ie = i_w * e;
    let m_rot = e.transpose() * ie;
    let n_bias = i_w * data.omega_dot_bias + omega.cross(&(i_w * omega));
    let c_rot = e.transpose() * n_bias;
    let mut mr = mass.fixed_view_mut::<3, 3>(1, 1);
    mr += m_rot;
    let mut cr = cor.fixed_rows_mut::<3>(1);
    cr += c_rot;

    // Central piston: translates with z, does not rotate (Eqs. 14, 23).
    mass[(0, 0)] += model.central_piston_mass;
    grav[0] -= model.central_piston_mass * g.z;

    // Legs (Eqs. 11-22, 25). Every leg-body Jacobian is J_a times a 3x3 factor (see LegData),
    // so the three bodies' terms collapse onto J_a with P = 1 - w w^T and J_a^T P J_a =
    // J_a^T J_a - j_q^T j_q:
    //   translation: m_p J_a^T J_a + [(m_c d_c^2 + m_p d_p^2)/q^2 - 2 m_p d_p/q] J_a^T P J_a,
    //   rotation (both bodies share omega_leg, axisymmetric about w): i_t J_a^T P J_a / q^2
    //   + i_a j_spin^T j_spin (omega_perp and the spin are orthogonal).
    let (it, ia) = (model.leg_inertia_transverse, model.leg_inertia_axial);
    let (mc, dc, mp, dp) = (
        model.cyl_mass,
        model.cyl_offset,
        model.pis_mass,
        model.pis_offset,
    );
    for leg in &data.legs {
        let (w, q, a) = (leg.w, leg.q, &leg.j_a);
        let ata = a.transpose() * a;
        let atpa = ata - leg.j_q.transpose() * leg.j_q;
        let k = (mc * dc * dc + mp * dp * dp + it) / (q * q) - 2.0 * mp * dp / q;
        mass += ata * mp + atpa * k + leg.j_spin.transpose() * leg.j_spin * ia;

        // C: sum of J_b^T (m_b a_b,bias) + J_omega^T n_bias, gathered into one force vector.
        let i_leg_w = |v: &Vector3<f64>| v * it + w * (w.dot(v) * (ia - it));
        let n = i_leg_w(&leg.omega_dot_bias) + leg.omega.cross(&i_leg_w(&leg.omega));
        let proj = |v: &Vector3<f64>| v - w * w.dot(v);
        let f_c = proj(&(leg.a_cyl_bias * (mc * dc) - leg.a_pis_bias * (mp * dp) + n.cross(&w)))
            / q
            + leg.a_pis_bias * mp;
        cor += a.transpose() * f_c + leg.j_spin.transpose() * w.dot(&n);
        // G (Eq. 30): -J_b^T m_b g for cylinder and piston.
        let f_g = proj(&(g * (mc * dc - mp * dp))) / q + g * mp;
        grav -= a.transpose() * f_g;
    }

    data.mass = mass;
    data.coriolis = cor;
    data.gravity = grav;
}

/// Kinematics and dynamics at (x, x_dot) in one call: J, M, C, G in `data`.
#[inline]
pub fn evaluate(model: &RobotModel, data: &mut ModelData, x: &Vector4<f64>, xd: &Vector4<f64>) {
    update_kinematics(model, data, x, xd);
    update_dynamics(model, data);
}

/// Generalised force of a wrench [f_z; n] applied at A0 (J_c^T of Eq. 29, Eq. 34):
/// [f_z, E^T n].
pub fn wrench_to_generalised(data: &ModelData, wrench: &Vector4<f64>) -> Vector4<f64> {
    let n = Vector3::new(wrench[1], wrench[2], wrench[3]);
    let en = data.e_map.transpose() * n;
    Vector4::new(wrench[0], en.x, en.y, en.z)
}

/// Inverse dynamics (Eq. 27/34): actuator forces tau with J^T tau = M x_dd + C + G - q_ext.
/// `data` must hold the model evaluated at the state. Fails when J is singular.
pub fn inverse_dynamics(
    data: &ModelData,
    xdd: &Vector4<f64>,
    q_ext: &Vector4<f64>,
) -> Result<Vector4<f64>, ModelError> {
    let rhs = data.mass * xdd + data.coriolis + data.gravity - q_ext;
    data.jac
        .transpose()
        .lu()
        .solve(&rhs)
        .ok_or(ModelError::SingularJacobian)
}

/// Forward dynamics: x_dd = M^-1 (J^T tau + q_ext - C - G). `data` holds the evaluated model.
pub fn forward_dynamics(
    data: &ModelData,
    tau: &Vector4<f64>,
    q_ext: &Vector4<f64>,
) -> Result<Vector4<f64>, ModelError> {
    let rhs = data.jac.transpose() * tau + q_ext - data.coriolis - data.gravity;
    data.mass
        .cholesky()
        .map(|c| c.solve(&rhs))
        .ok_or(ModelError::MassMatrixNotPd)
}

/// Generalised force of a torque `n` (world frame) acting on leg `i` (LegData docs).
#[inline]
pub fn leg_torque_to_generalised(data: &ModelData, i: usize, n: &Vector3<f64>) -> Vector4<f64> {
    let leg = &data.legs[i];
    leg.j_a.transpose() * (n.cross(&leg.w) / leg.q) + leg.j_spin.transpose() * leg.w.dot(n)
}

/// Kinetic energy 1/2 x_dot^T M x_dot.
pub fn kinetic_energy(data: &ModelData) -> f64 {
    0.5 * data.xd.dot(&(data.mass * data.xd))
}

/// Potential energy of all moving bodies, zero at the base plane (for the power-balance check).
pub fn potential_energy(model: &RobotModel, data: &ModelData) -> f64 {
    let g = model.gravity;
    let p = Vector3::new(0.0, 0.0, data.x[0]);
    let mut v = -model.platform_mass * g.dot(&(p + data.r_com));
    v -= model.central_piston_mass * g.dot(&(p - Vector3::z() * model.central_piston_offset));
    for (i, leg) in data.legs.iter().enumerate() {
        let cyl = model.b[i] + leg.w * model.cyl_offset;
        let pis = p + leg.r - leg.w * model.pis_offset;
        v -= model.cyl_mass * g.dot(&cyl) + model.pis_mass * g.dot(&pis);
    }
    v
}
