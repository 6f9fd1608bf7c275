//! The immutable robot model (as MuJoCo's `mjModel`, Pinocchio's `Model`) and the per-evaluation
//! workspace (`mjData`, `Data`). [`RobotModel`] is compiled once from [`RobotParams`] and keeps
//! the one copy of the parameters the algorithms read; [`ModelData`] is sized at construction
//! (fixed-size nalgebra types, no heap) and reused every step, its fields grouped by the stage
//! that fills them.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, RowVector4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use super::params::RobotParams;

/// Which dynamic model (docs/model.md, Variants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// omega = E(phi) phi_dot and the exact universal-joint leg spin (docs/model.md:
    /// Universal joints, Variants).
    #[default]
    Exact,
    /// The paper's simplifications: omega = phi_dot, no leg spin (Eq. 2b, Eq. 9).
    Paper,
}

impl Variant {
    pub fn as_str(self) -> &'static str {
        match self {
            Variant::Exact => "exact",
            Variant::Paper => "paper",
        }
    }
}

/// Joint-space state of the platform: x = [z, phi_x, phi_y, phi_z] and its rate (Eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    pub x: Vector4<f64>,
    pub xd: Vector4<f64>,
}

/// Default limit on cond(J) above which a pose counts as singular.
pub const DEFAULT_COND_LIMIT: f64 = 1.0e6;

/// Everything the algorithms need of the parameters, in the form they use it: the model keeps
/// no second copy of the parameter file.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub variant: Variant,
    pub gravity: Vector3<f64>,
    /// B_i (base frame).
    pub b: [Vector3<f64>; 3],
    /// A_i (platform frame).
    pub a: [Vector3<f64>; 3],
    /// First U-joint axes u1_i (base frame).
    pub u1: [Vector3<f64>; 3],
    pub platform_mass: f64,
    pub platform_com: Vector3<f64>,
    pub platform_inertia: Matrix3<f64>,
    pub central_piston_mass: f64,
    /// Distance of the central piston's centre of mass below A0, along w0 (m).
    pub central_piston_offset: f64,
    pub cyl_mass: f64,
    pub cyl_offset: f64,
    pub pis_mass: f64,
    pub pis_offset: f64,
    /// Combined (cylinder + piston) transverse and axial inertia of a leg about its axis; both
    /// bodies share the leg's angular velocity, and both are axisymmetric about w_i.
    pub leg_inertia_transverse: f64,
    pub leg_inertia_axial: f64,
    /// Strokes [min, max] of q0..q3.
    pub stroke: [[f64; 2]; 4],
    /// Poses with cond(J) above this are refused as singular.
    pub cond_limit: f64,
}

impl RobotModel {
    pub fn new(params: &RobotParams, variant: Variant) -> Self {
        let v3 = Vector3::from;
        let lc = &params.leg_cylinder;
        let lp = &params.leg_piston;
        Self {
            variant,
            gravity: params.gravity(),
            b: std::array::from_fn(|i| v3(params.legs[i].base)),
            a: std::array::from_fn(|i| v3(params.legs[i].platform)),
            u1: std::array::from_fn(|i| v3(params.legs[i].u_axis)),
            platform_mass: params.platform.mass,
            platform_com: v3(params.platform.com),
            platform_inertia: params.platform_inertia(),
            central_piston_mass: params.central.piston_mass,
            central_piston_offset: params.central.piston_com_offset,
            cyl_mass: lc.mass,
            cyl_offset: lc.com_offset,
            pis_mass: lp.mass,
            pis_offset: lp.com_offset,
            leg_inertia_transverse: lc.inertia_transverse + lp.inertia_transverse,
            leg_inertia_axial: lc.inertia_axial + lp.inertia_axial,
            stroke: [
                params.central.stroke,
                params.legs[0].stroke,
                params.legs[1].stroke,
                params.legs[2].stroke,
            ],
            cond_limit: DEFAULT_COND_LIMIT,
        }
    }

    /// Total mass of the moving bodies (the central cylinder is fixed to the base).
    pub fn moving_mass(&self) -> f64 {
        self.platform_mass + self.central_piston_mass + 3.0 * (self.cyl_mass + self.pis_mass)
    }
}

/// Per-leg kinematic quantities at the current state (world frame).
#[derive(Debug, Clone, Copy, Default)]
pub struct LegData {
    /// R a_i, the platform point relative to A0.
    pub r: Vector3<f64>,
    /// l_i = A_i - B_i (Eq. 5), q_i = |l_i| (Eq. 6), w_i = l_i / q_i.
    pub l: Vector3<f64>,
    pub q: f64,
    pub w: Vector3<f64>,
    /// Velocity of A_i: v_A = J_a x_dot. Every leg-body Jacobian follows from it:
    /// w_dot = P J_a x_dot / q (P = 1 - w w^T), cylinder COM d_c w_dot, piston COM
    /// v_A - d_p w_dot, omega_perp = S(w) J_a x_dot / q (Eq. 9).
    pub j_a: Matrix3x4<f64>,
    /// Spin about w: s = J_spin x_dot (zero in the paper variant). The leg's angular velocity
    /// (shared by cylinder and piston) is omega_leg = S(w) J_a x_dot / q + w J_spin x_dot, so a
    /// torque n on the leg maps to J_a^T (n x w) / q + J_spin^T (w . n).
    pub j_spin: RowVector4<f64>,
    /// The limb Jacobian row dq_i/dx = w^T J_a (Eq. 8).
    pub j_q: RowVector4<f64>,
    pub v_a: Vector3<f64>,
    pub qd: f64,
    pub w_dot: Vector3<f64>,
    pub omega: Vector3<f64>,
    /// Velocity-product (bias) accelerations: the accelerations at x_dd = 0 (Eqs. 19-22).
    pub a_a_bias: Vector3<f64>,
    pub qdd_bias: f64,
    pub w_dd_bias: Vector3<f64>,
    pub omega_dot_bias: Vector3<f64>,
    pub a_cyl_bias: Vector3<f64>,
    pub a_pis_bias: Vector3<f64>,
    /// cos of the angle between the leg and its first U axis, u1 . w.
    pub cos_u: f64,
}

/// The workspace of one model evaluation; reused, never reallocated.
#[derive(Debug, Clone, Default)]
pub struct ModelData {
    // --- the state, set by `kinematics::update_kinematics` ---
    pub x: Vector4<f64>,
    pub xd: Vector4<f64>,

    // --- computed by `kinematics::update_kinematics` (Eqs. 1, 5-23) ---
    /// Platform rotation R (Eq. 1) and the Euler-rate map E: omega = E phi_dot.
    pub rot: Matrix3<f64>,
    pub e_map: Matrix3<f64>,
    pub omega: Vector3<f64>,
    /// E_dot phi_dot: the platform's angular-acceleration bias.
    pub omega_dot_bias: Vector3<f64>,
    /// Platform centre of mass, relative to A0 (world), its velocity Jacobian and bias.
    pub r_com: Vector3<f64>,
    pub j_vpl: Matrix3x4<f64>,
    pub a_pl_bias: Vector3<f64>,
    pub legs: [LegData; 3],
    /// Limb lengths q = [q0..q3] and rates.
    pub q: Vector4<f64>,
    pub qd: Vector4<f64>,
    /// The limb Jacobian J = dq/dx (Eq. 8, with the Euler-rate map in the exact variant).
    pub jac: Matrix4<f64>,

    // --- computed by `dynamics::update_dynamics` (Eqs. 27-30) ---
    /// M(x), C(x, x_dot), G(x) of Eq. 27.
    pub mass: Matrix4<f64>,
    pub coriolis: Vector4<f64>,
    pub gravity: Vector4<f64>,
}

impl ModelData {
    pub fn new() -> Self {
        Self::default()
    }
}

/// Skew-symmetric matrix S(v) of Eq. (10): S(v) u = v x u.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}
