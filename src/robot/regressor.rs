//! The dynamic regressor: tau = Y(x, x_dot, x_dd) theta, the virtual-work model (Eqs. 24-30,
//! J^T tau = M x_dd + C + G) written as a linear function of the bodies' inertial parameters,
//! plus the limb friction (docs/identification.md, The regressor).
//!
//! Each body's Newton-Euler wrench about a reference point O fixed in the body is linear in its
//! standard parameters (m, the first moment m c about O, the inertia about O):
//! f = m (a_O - g) + (S(alpha) + S(omega)^2) (m c), n_O = I_O alpha + omega x I_O omega +
//! (m c) x (a_O - g). Projected through the body's velocity Jacobians (Eq. 26b) they give
//! generalised-force columns Q; tau = J^-T Q (Eq. 27). The reference points are A0 for the
//! platform (inertia about A0, platform frame), B_i for the leg cylinders and A_i for the leg
//! pistons (axisymmetric about w_i, centre of mass on the axis, as the model has them). The
//! three legs share one parameter set per body, so their columns add.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, SMatrix, SVector, Vector3, Vector4};

use super::kinematics::update_kinematics;
use super::model::skew;
use super::{ModelData, ModelError, RobotModel, RobotParams};

/// Number of inertial parameters (platform 10, central piston 1, leg cylinder 4, leg piston 4).
pub const N_INERTIAL: usize = 19;
/// Number of friction parameters: per-limb Coulomb, viscous and force offset.
pub const N_FRICTION: usize = 12;
/// All parameters: the columns of Y.
pub const N_PARAMS: usize = N_INERTIAL + N_FRICTION;

/// Index of the first Coulomb, viscous and offset column (one per limb, limb order q0..q3).
pub const COULOMB: usize = N_INERTIAL;
pub const VISCOUS: usize = N_INERTIAL + 4;
pub const OFFSET: usize = N_INERTIAL + 8;

/// The columns of Y, in order; the one home of these names. Platform inertias are about A0 in
/// the platform frame; the leg cylinder's first moment and transverse inertia are about B_i
/// (centre of mass at B_i + d w_i), the leg piston's about A_i (centre of mass at A_i - d w_i),
/// so `m_offset` is mass * com_offset of the robot file, positive for both bodies.
pub const PARAM_NAMES: [&str; N_PARAMS] = [
    "platform.mass",
    "platform.mcx",
    "platform.mcy",
    "platform.mcz",
    "platform.ixx_a0",
    "platform.ixy_a0",
    "platform.ixz_a0",
    "platform.iyy_a0",
    "platform.iyz_a0",
    "platform.izz_a0",
    "central.piston_mass",
    "leg_cylinder.mass",
    "leg_cylinder.m_offset",
    "leg_cylinder.inertia_transverse_b",
    "leg_cylinder.inertia_axial",
    "leg_piston.mass",
    "leg_piston.m_offset",
    "leg_piston.inertia_transverse_a",
    "leg_piston.inertia_axial",
    "friction.coulomb[0]",
    "friction.coulomb[1]",
    "friction.coulomb[2]",
    "friction.coulomb[3]",
    "friction.viscous[0]",
    "friction.viscous[1]",
    "friction.viscous[2]",
    "friction.viscous[3]",
    "friction.offset[0]",
    "friction.offset[1]",
    "friction.offset[2]",
    "friction.offset[3]",
];

/// One sample's regressor block: four actuator forces by all parameters.
pub type RegressorBlock = SMatrix<f64, 4, N_PARAMS>;
/// A parameter vector in the order of [`PARAM_NAMES`].
pub type Theta = SVector<f64, N_PARAMS>;

/// Per-limb friction as the regressor models it: tau_fric_i = coulomb_i tanh(q_dot_i / v_c) +
/// viscous_i q_dot_i + offset_i (the force the actuator spends on it; the plant's
/// `Friction::limb_force` is its negative, without the offset).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimbFriction {
    pub coulomb: [f64; 4],
    pub viscous: [f64; 4],
    pub offset: [f64; 4],
}

/// The standard parameters of a robot file plus friction, in the order of [`PARAM_NAMES`].
pub fn theta_from_params(p: &RobotParams, friction: &LimbFriction) -> Theta {
    let mut th = Theta::zeros();
    let pl = &p.platform;
    let m = pl.mass;
    let c = Vector3::from(pl.com);
    // Parallel-axis theorem: I_A0 = I_com + m (|c|^2 1 - c c^T).
    let i_a0 = p.platform_inertia() + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
    th[0] = m;
    th.fixed_rows_mut::<3>(1).copy_from(&(c * m));
    th.fixed_rows_mut::<6>(4).copy_from(&inertia_to_vec(&i_a0));
    th[10] = p.central.piston_mass;
    for (k, b) in [(11, &p.leg_cylinder), (15, &p.leg_piston)] {
        th[k] = b.mass;
        th[k + 1] = b.mass * b.com_offset;
        th[k + 2] = b.inertia_transverse + b.mass * b.com_offset * b.com_offset;
        th[k + 3] = b.inertia_axial;
    }
    for i in 0..4 {
        th[COULOMB + i] = friction.coulomb[i];
        th[VISCOUS + i] = friction.viscous[i];
        th[OFFSET + i] = friction.offset[i];
    }
    th
}

/// [Ixx, Ixy, Ixz, Iyy, Iyz, Izz] of a symmetric matrix.
pub fn inertia_to_vec(i: &Matrix3<f64>) -> SVector<f64, 6> {
    SVector::<f64, 6>::from([
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
    ])
}

/// The symmetric matrix of [Ixx, Ixy, Ixz, Iyy, Iyz, Izz].
pub fn inertia_from_vec(v: &[f64]) -> Matrix3<f64> {
    Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5])
}

/// Smallest eigenvalue kept in the platform's pseudo-inertia, relative to its trace: a
/// consistent body with no degenerate direction (the robot file refuses a singular inertia).
pub const PSEUDO_INERTIA_FLOOR: f64 = 1e-6;

/// The platform's pseudo-inertia [[tr(I)/2 1 - I, h], [h^T, m]] (about A0): positive definite
/// exactly when the mass is positive and the inertia about the COM a physical one.
pub fn pseudo_inertia(th: &Theta) -> Matrix4<f64> {
    let i = inertia_from_vec(&th.as_slice()[4..10]);
    let sigma = Matrix3::identity() * (0.5 * i.trace()) - i;
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
    for r in 0..3 {
        j[(r, 3)] = th[1 + r];
        j[(3, r)] = th[1 + r];
    }
    j[(3, 3)] = th[0];
    j
}

/// Writes a pseudo-inertia back into theta's platform entries.
pub fn set_pseudo_inertia(th: &mut Theta, j: &Matrix4<f64>) {
    let sigma = j.fixed_view::<3, 3>(0, 0).into_owned();
    let i = Matrix3::identity() * sigma.trace() - sigma;
    th[0] = j[(3, 3)];
    for r in 0..3 {
        th[1 + r] = j[(r, 3)];
    }
    let v = inertia_to_vec(&i);
    th.fixed_rows_mut::<6>(4).copy_from(&v);
}

/// L(v) with I v = L(v) [Ixx, Ixy, Ixz, Iyy, Iyz, Izz].
#[inline]
fn inertia_operator(v: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    SMatrix::<f64, 3, 6>::from_row_slice(&[
        v.x, v.y, v.z, 0.0, 0.0, 0.0, //
        0.0, v.x, 0.0, v.y, v.z, 0.0, //
        0.0, 0.0, v.x, 0.0, v.y, v.z,
    ])
}

/// Writes Y(x, x_dot, x_dd) into `out` (tau = Y theta); `data` is scratch, left holding the
/// kinematics at (x, x_dot). `coulomb_velocity` is the tanh smoothing velocity of the plant's
/// friction (`Friction::coulomb_velocity`). Allocation-free. Fails when J is singular.
pub fn regressor(
    model: &RobotModel,
    data: &mut ModelData,
    x: &Vector4<f64>,
    xd: &Vector4<f64>,
    xdd: &Vector4<f64>,
    coulomb_velocity: f64,
    out: &mut RegressorBlock,
) -> Result<(), ModelError> {
    update_kinematics(model, data, x, xd);
    regressor_at_kinematics(model, data, xdd, coulomb_velocity, out)
}

/// [`regressor`] with `data` already holding the kinematics at (x, x_dot), for a caller that
/// has just computed them (`update_kinematics`).
pub fn regressor_at_kinematics(
    model: &RobotModel,
    data: &ModelData,
    xdd: &Vector4<f64>,
    coulomb_velocity: f64,
    out: &mut RegressorBlock,
) -> Result<(), ModelError> {
    let g = model.gravity;
    // Generalised-force columns (J^T tau = Q theta), then tau = J^-T Q.
    let mut q = SMatrix::<f64, 4, N_INERTIAL>::zeros();

    // Platform about A0: a_A0 = z_dd e_z (p = q0 w0), alpha = E phi_dd + E_dot phi_dot.
    let e = data.e_map;
    let rot = data.rot;
    let omega = data.omega;
    let alpha = e * Vector3::new(xdd[1], xdd[2], xdd[3]) + data.omega_dot_bias;
    let a_g = Vector3::new(0.0, 0.0, xdd[0]) - g;
    // A wrench [f; n] at A0 maps to [f_z, E^T n] (Eq. 29, Eq. 34).
    let et = e.transpose();
    let mut put = |col: usize, f: &Vector3<f64>, n: &Vector3<f64>| {
        let en = et * n;
        q[(0, col)] += f.z;
        q[(1, col)] += en.x;
        q[(2, col)] += en.y;
        q[(3, col)] += en.z;
    };
    put(0, &a_g, &Vector3::zeros());
    let s_op = skew(&alpha) + skew(&omega) * skew(&omega);
    let s_ag = skew(&a_g);
    for j in 0..3 {
        let r_col = rot.column(j).into_owned();
        put(1 + j, &(s_op * r_col), &(-s_ag * r_col));
    }
    let (alpha_b, omega_b) = (rot.transpose() * alpha, rot.transpose() * omega);
    let k_op = rot * (inertia_operator(&alpha_b) + skew(&omega_b) * inertia_operator(&omega_b));
    for k in 0..6 {
        put(4 + k, &Vector3::zeros(), &k_op.column(k).into_owned());
    }

    // Central piston: translates with z, does not rotate (Eqs. 14, 23).
    q[(0, 10)] += xdd[0] - g.z;

    // Legs: angular velocity omega_leg = J_w x_dot, J_w = S(w) J_a / q + w J_spin (LegData).
    for leg in &data.legs {
        let (w, ql) = (leg.w, leg.q);
        let j_w: Matrix3x4<f64> = skew(&w) * leg.j_a / ql + w * leg.j_spin;
        let jwt = j_w.transpose();
        let jat = leg.j_a.transpose();
        let om = leg.omega;
        let al = j_w * xdd + leg.omega_dot_bias;
        let a_a = leg.j_a * xdd + leg.a_a_bias;
        // w_dd = P J_a x_dd / q + w_dd_bias (Eqs. 19-22).
        let ja_xdd = leg.j_a * xdd;
        let w_dd = (ja_xdd - w * w.dot(&ja_xdd)) / ql + leg.w_dd_bias;
        // I = i_t (1 - w w^T) + i_a w w^T: n = I alpha + omega x I omega split by i_t and i_a.
        let wo = w.dot(&om);
        let oxw = om.cross(&w);
        let n_t = alpha_perp(&al, &w) - oxw * wo;
        let n_a = w * w.dot(&al) + oxw * wo;
        let q_t = jwt * n_t;
        let q_a = jwt * n_a;
        // Cylinder about B_i (fixed): only rotation; first moment s w x (a_B - g), a_B = 0.
        let mut add = |col: usize, v: &Vector4<f64>| {
            let mut c = q.column_mut(col);
            c += v;
        };
        add(12, &(jwt * (-w.cross(&g))));
        add(13, &q_t);
        add(14, &q_a);
        // Piston about A_i: COM at A_i - d w, first moment vector -s w.
        let ag = a_a - g;
        add(15, &(jat * ag));
        add(16, &(jat * (-w_dd) - jwt * w.cross(&ag)));
        add(17, &q_t);
        add(18, &q_a);
    }

    let lu = data.jac.transpose().lu();
    let tau_cols = lu.solve(&q).ok_or(ModelError::SingularJacobian)?;
    if !tau_cols.iter().all(|v| v.is_finite()) {
        return Err(ModelError::SingularJacobian);
    }
    out.fill(0.0);
    out.fixed_columns_mut::<N_INERTIAL>(0).copy_from(&tau_cols);
    friction_columns(out, &data.qd, coulomb_velocity);
    for i in 0..4 {
        out[(i, OFFSET + i)] = 1.0;
    }
    Ok(())
}

/// The limb friction's columns of `out` at the limb rates `qd`: tanh(q_dot_i / v_c) and q_dot_i.
pub fn friction_columns(out: &mut RegressorBlock, qd: &Vector4<f64>, coulomb_velocity: f64) {
    for i in 0..4 {
        out[(i, COULOMB + i)] = (qd[i] / coulomb_velocity).tanh();
        out[(i, VISCOUS + i)] = qd[i];
    }
}

/// A random state (x, x_dot, x_dd) across the reference robot's workspace, clear of the yaw
/// singularity at phi_z = 0; rates of both signs, so that tanh spans its range.
pub fn random_state(rng: &mut rand_chacha::ChaCha8Rng) -> [Vector4<f64>; 3] {
    use rand::Rng;
    let x = Vector4::new(
        rng.random_range(0.29..0.34),
        rng.random_range(-0.2..0.2),
        rng.random_range(-0.2..0.2),
        rng.random_range(-0.4..-0.08),
    );
    let xd = Vector4::from_fn(|_, _| rng.random_range(-0.5..0.5));
    let xdd = Vector4::from_fn(|_, _| rng.random_range(-5.0..5.0));
    [x, xd, xdd]
}

/// The part of `a` perpendicular to the unit vector `w`.
#[inline]
fn alpha_perp(a: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    a - w * w.dot(a)
}

#[cfg(test)]
pub(crate) mod tests {
    pub(crate) use super::random_state;
    use super::*;
    use crate::robot::dynamics::{evaluate, inverse_dynamics};
    use crate::robot::Variant;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random valid parameters: every inertial value scaled, the COMs moved.
    fn random_params(rng: &mut ChaCha8Rng) -> RobotParams {
        let mut p = RobotParams::default();
        let mut s = || rng.random_range(0.5..2.0);
        p.platform.mass *= s();
        p.platform.inertia[0][0] *= s();
        p.platform.inertia[1][1] *= s();
        p.platform.inertia[2][2] = 0.9 * (p.platform.inertia[0][0] + p.platform.inertia[1][1]);
        p.platform.inertia[0][1] = 0.002 * s();
        p.platform.inertia[1][0] = p.platform.inertia[0][1];
        p.central.piston_mass *= s();
        for b in [&mut p.leg_cylinder, &mut p.leg_piston] {
            b.mass *= s();
            b.com_offset *= s();
            b.inertia_transverse *= s();
            b.inertia_axial = b.inertia_transverse * 0.3 * s();
        }
        p.platform.com = [0.01 * s(), -0.02 * s(), 0.015 * s()];
        p.validate("random").expect("random parameters are valid");
        p
    }

    #[test]
    fn regressor_times_theta_is_the_inverse_dynamics_plus_friction() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for variant in [Variant::Exact, Variant::Paper] {
            for _ in 0..50 {
                let params = random_params(&mut rng);
                let model = RobotModel::new(&params, variant);
                let fr = LimbFriction {
                    coulomb: std::array::from_fn(|_| rng.random_range(0.0..3.0)),
                    viscous: std::array::from_fn(|_| rng.random_range(0.0..10.0)),
                    offset: std::array::from_fn(|_| rng.random_range(-1.0..1.0)),
                };
                let vc = 2e-3;
                let [x, xd, xdd] = random_state(&mut rng);
                let mut data = ModelData::new();
                let mut y = RegressorBlock::zeros();
                regressor(&model, &mut data, &x, &xd, &xdd, vc, &mut y).unwrap();
                let tau_y = y * theta_from_params(&params, &fr);

                evaluate(&model, &mut data, &x, &xd);
                let mut tau = inverse_dynamics(&data, &xdd, &Vector4::zeros()).unwrap();
                for i in 0..4 {
                    let v = data.qd[i];
                    tau[i] += fr.coulomb[i] * (v / vc).tanh() + fr.viscous[i] * v + fr.offset[i];
                }
                let rel = (tau_y - tau).norm() / tau.norm();
                assert!(rel < 1e-9, "{variant:?}: relative error {rel:e}");
            }
        }
    }

    #[test]
    fn the_cylinder_mass_has_no_effect_and_equal_columns_are_equal() {
        // B_i is fixed, so the cylinder's mass alone does nothing; cylinder and piston share
        // omega_leg, so their inertia columns coincide (docs/identification.md).
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let [x, xd, xdd] = random_state(&mut rng);
        let mut data = ModelData::new();
        let mut y = RegressorBlock::zeros();
        regressor(&model, &mut data, &x, &xd, &xdd, 1e-3, &mut y).unwrap();
        assert_eq!(y.column(11).amax(), 0.0);
        assert!(y.column(13).amax() > 0.0);
        assert!((y.column(13) - y.column(17)).amax() < 1e-12 * y.column(13).amax());
        assert!((y.column(14) - y.column(18)).amax() < 1e-12 * y.column(14).amax().max(1e-300));
    }

    #[test]
    fn a_singular_pose_is_refused() {
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let x = Vector4::new(0.313, 0.0, 0.0, 0.0);
        let mut data = ModelData::new();
        let mut y = RegressorBlock::zeros();
        let z = Vector4::zeros();
        let mut m2 = model.clone();
        m2.a = m2.b; // legs vertical at phi = 0: the yaw column of J is exactly zero
        assert!(regressor(&m2, &mut data, &x, &z, &z, 1e-3, &mut y).is_err());
        let x_ok = Vector4::new(0.313, 0.05, 0.0, -0.2);
        assert!(regressor(&model, &mut data, &x_ok, &z, &z, 1e-3, &mut y).is_ok());
    }
}
