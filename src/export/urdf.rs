//! URDF of the robot, generated from [`RobotParams`]; the rapier plant is built from it.
//!
//! The tree is rooted at `base` (a fixed link). Every link frame is the frame that
//! [`crate::robot::link_poses::link_poses`] reports for that link:
//!
//! ```text
//! base ─fixed─ central_cylinder ─prismatic z─ central_piston ─rev z─ central_s_link1 ─rev y─
//!      central_s_link2 ─rev x─ platform                        (the central S joint, R = Rz Ry Rx, Eq. 1)
//! base ─rev u1─ leg{i}_u_cross ─rev v─ leg{i}_cylinder ─prismatic z─ leg{i}_piston
//!                                                  (the U joint, R_leg = Rot(u1, α) Rot(v, β) R0, docs/model.md, Universal joints)
//! leg{i}_piston ═ loop_joint (spherical) ═ platform at A_i   (read by Isaac Sim; other tools ignore it)
//! ```
//!
//! **Zero configuration.** The file is written in the assembled home pose x_home = the paper
//! trajectory's start [0.313 m, 0, 0, -10 deg] ([`home_pose`]): with every joint at 0 the three loops
//! are closed. Each joint coordinate is the offset of its physical coordinate from home:
//! prismatic = q_i - q_i,home (m), U joint = α_i - α_i,home and β_i - β_i,home, central S =
//! φ_z - φ_z,home, φ_y - φ_y,home, φ_x - φ_x,home (rad). [`joint_positions`] maps an analytic
//! state to these coordinates. Stroke limits are written in the same offsets.
//!
//! The intermediate links (`leg{i}_u_cross`, `central_s_link1`, `central_s_link2`) are massless and have
//! no `<inertial>`; every other moving link carries exactly the inertial of `robot.toml`. The
//! central cylinder's inertia is not in `robot.toml` (it is fixed to the base): it is written as
//! a solid cylinder of the given mass, radius and length. Passive revolute joints carry a full
//! turn [-π, π] as their (never reached) limit, because URDF requires one.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3, Vector4};

use super::{num, vec3};
use crate::robot::kinematics::update_kinematics;
use crate::robot::link_poses::u_joint_angles;
use crate::robot::names::INTERMEDIATE_LINK_NAMES;
use crate::robot::{ModelData, RobotModel, RobotParams, Variant};
use crate::trajectory::Septic;

/// Name of the fixed joint holding the central cylinder on the base.
pub const CENTRAL_MOUNT: &str = "central_cylinder_mount";
/// The actuated prismatic joints, in the order of q = [q0, q1, q2, q3].
pub const PRISMATIC: [&str; 4] = [
    "central_prismatic",
    "leg1_prismatic",
    "leg2_prismatic",
    "leg3_prismatic",
];
/// The central S joint's revolutes, about z, y, x (R = Rz Ry Rx, Eq. 1).
pub const CENTRAL_S: [&str; 3] = ["central_s_z", "central_s_y", "central_s_x"];
/// The first U-joint revolute of each leg (about u1, fixed in the base).
pub const U_ALPHA: [&str; 3] = ["leg1_u_alpha", "leg2_u_alpha", "leg3_u_alpha"];
/// The second U-joint revolute of each leg (about v carried by the first).
pub const U_BETA: [&str; 3] = ["leg1_u_beta", "leg2_u_beta", "leg3_u_beta"];
/// The loop-closing spherical joints (leg piston tip to platform point A_i).
pub const LOOP_S: [&str; 3] = ["leg1_s", "leg2_s", "leg3_s"];
/// Intermediate (massless) links, named in [`INTERMEDIATE_LINK_NAMES`]: the central S joint's
/// two, then each leg's U-joint cross.
pub const CENTRAL_S_LINKS: [&str; 2] = [INTERMEDIATE_LINK_NAMES[0], INTERMEDIATE_LINK_NAMES[1]];
pub const U_CROSS: [&str; 3] = [
    INTERMEDIATE_LINK_NAMES[2],
    INTERMEDIATE_LINK_NAMES[3],
    INTERMEDIATE_LINK_NAMES[4],
];

/// `robot.toml` gives no actuator limits, but URDF requires `effort` and `velocity` on every
/// limited joint: the actuated joints get these large, never-binding values (N, m/s).
pub const ACTUATOR_EFFORT: f64 = 1.0e4;
pub const ACTUATOR_VELOCITY: f64 = 10.0;

/// The assembled pose the file is written in: the paper trajectory's start (docs/model.md,
/// Trajectory).
pub fn home_pose() -> Vector4<f64> {
    Septic::paper().start
}

/// Every joint of the tree with its coordinate at the analytic state in `data` (after
/// [`update_kinematics`] at that state), in the offsets-from-home convention of this module.
/// 13 joints: 4 prismatic, 3 central S revolutes, 3 x 2 U-joint revolutes.
pub fn joint_positions(model: &RobotModel, data: &ModelData) -> [(&'static str, f64); 13] {
    let home = Home::new(model);
    let angles = u_joint_angles(model, data);
    let x = data.x;
    let mut out = [("", 0.0); 13];
    for i in 0..4 {
        out[i] = (PRISMATIC[i], data.q[i] - home.q[i]);
    }
    // central_s_z, _y, _x take phi_z, phi_y, phi_x.
    for (k, axis) in [3usize, 2, 1].into_iter().enumerate() {
        out[4 + k] = (CENTRAL_S[k], x[axis] - home.x[axis]);
    }
    for i in 0..3 {
        out[7 + 2 * i] = (U_ALPHA[i], angles[i].0 - home.angles[i].0);
        out[8 + 2 * i] = (U_BETA[i], angles[i].1 - home.angles[i].1);
    }
    out
}

/// The home-pose quantities the file is written with.
struct Home {
    x: Vector4<f64>,
    q: Vector4<f64>,
    angles: [(f64, f64); 3],
    /// R_leg at home.
    r_leg: [Matrix3<f64>; 3],
    rot: Matrix3<f64>,
}

impl Home {
    fn new(model: &RobotModel) -> Self {
        let x = home_pose();
        let mut data = ModelData::new();
        update_kinematics(model, &mut data, &x, &Vector4::zeros());
        let angles = u_joint_angles(model, &data);
        let r_leg = std::array::from_fn(|i| {
            let (u, v) = (model.u1[i], leg_v(&model.u1[i]));
            let (alpha, beta) = angles[i];
            rot_axis(&u, alpha) * rot_axis(&v, beta) * r0(&u)
        });
        Self {
            x,
            q: data.q,
            angles,
            r_leg,
            rot: data.rot,
        }
    }
}

fn leg_v(u: &Vector3<f64>) -> Vector3<f64> {
    Vector3::z().cross(u)
}

/// Reference leg frame R0 = [u1, v, e_z] (docs/model.md, Universal joints).
fn r0(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[*u, leg_v(u), Vector3::z()])
}

fn rot_axis(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(*axis), angle).into_inner()
}

/// URDF roll-pitch-yaw of a rotation (R = Rz(yaw) Ry(pitch) Rx(roll)).
fn rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let (roll, pitch, yaw) = Rotation3::from_matrix(r).euler_angles();
    [roll, pitch, yaw]
}

/// The URDF text, exact to the last digit (numbers by [`num`]).
pub fn urdf(params: &RobotParams) -> String {
    let model = RobotModel::new(params, Variant::Exact);
    let home = Home::new(&model);
    let mut w = UrdfWriter::default();
    write_header(&mut w, &home);
    write_base(&mut w, &model);
    write_central_limb(&mut w, params, &home);
    write_central_s_and_platform(&mut w, params, &home);
    for i in 0..3 {
        write_leg(&mut w, params, &model, &home, i);
    }
    write_loop_closures(&mut w, &model, &home);
    w.line("</robot>");
    w.out
}

/// The XML declaration, the comment on the zero configuration, and the materials.
fn write_header(w: &mut UrdfWriter, home: &Home) {
    let xh = home.x;
    w.line(r#"<?xml version="1.0"?>"#);
    w.line("<!-- Generated by `upsps-twin models` from models/robot.toml; do not edit (a test fails when");
    w.line("     this copy is stale). Zero configuration = the assembled home pose");
    w.line(&format!(
        "     x = [z, phi_x, phi_y, phi_z] = [{}, {}, {}, {}] (m, rad): every joint coordinate is the",
        num(xh[0]),
        num(xh[1]),
        num(xh[2]),
        num(xh[3])
    ));
    w.line("     offset from home. The loop joints follow Isaac Sim's <loop_joint>; other tools ignore them. -->");
    w.line(r#"<robot name="upsps">"#);
    for (name, rgba) in [
        ("base_grey", "0.35 0.35 0.38 1"),
        ("cylinder_blue", "0.20 0.35 0.75 1"),
        ("piston_steel", "0.80 0.80 0.82 1"),
        ("platform_orange", "0.95 0.55 0.15 1"),
    ] {
        w.line(&format!(
            r#"  <material name="{name}"><color rgba="{rgba}"/></material>"#
        ));
    }
}

/// The base: a fixed root with a disc under the base points.
fn write_base(w: &mut UrdfWriter, model: &RobotModel) {
    let base_r = model.b.iter().map(|b| b.norm()).fold(0.0, f64::max) + 0.03;
    w.open_link("base");
    w.visual_cylinder(&[0.0, 0.0, -0.005], base_r, 0.01, "base_grey");
    w.close_link();
}

/// The central PS limb: the fixed cylinder, the piston and their prismatic joint.
fn write_central_limb(w: &mut UrdfWriter, params: &RobotParams, home: &Home) {
    let c = &params.central;
    let (m, r, l) = (c.cylinder_mass, c.cylinder_radius, c.cylinder_length);
    w.open_link("central_cylinder");
    w.inertial(
        m,
        &[0.0, 0.0, 0.5 * l],
        &Matrix3::from_diagonal(&Vector3::new(
            m * (3.0 * r * r + l * l) / 12.0,
            m * (3.0 * r * r + l * l) / 12.0,
            0.5 * m * r * r,
        )),
    );
    w.visual_cylinder(&[0.0, 0.0, 0.5 * l], r, l, "cylinder_blue");
    w.close_link();
    w.joint_fixed(CENTRAL_MOUNT, "base", "central_cylinder");

    w.open_link("central_piston");
    w.inertial(
        c.piston_mass,
        &[0.0, 0.0, -c.piston_com_offset],
        &axisymmetric(c.piston_inertia_transverse, c.piston_inertia_axial),
    );
    w.visual_cylinder(
        &[0.0, 0.0, -0.5 * c.piston_length],
        c.piston_radius,
        c.piston_length,
        "piston_steel",
    );
    w.close_link();
    w.joint(&Joint {
        name: PRISMATIC[0],
        kind: "prismatic",
        parent: "central_cylinder",
        child: "central_piston",
        xyz: [0.0, 0.0, home.q[0]],
        rpy: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        limit: Some(stroke_limit(c.stroke, home.q[0])),
    });
}

/// The central S joint, revolutes about z, y, x through two massless links (R = Rz Ry Rx),
/// and the platform it carries.
fn write_central_s_and_platform(w: &mut UrdfWriter, params: &RobotParams, home: &Home) {
    let xh = home.x;
    let s_chain = [
        (
            "central_piston",
            CENTRAL_S_LINKS[0],
            [0.0, 0.0, xh[3]],
            [0.0, 0.0, 1.0],
        ),
        (
            CENTRAL_S_LINKS[0],
            CENTRAL_S_LINKS[1],
            [0.0, xh[2], 0.0],
            [0.0, 1.0, 0.0],
        ),
        (
            CENTRAL_S_LINKS[1],
            "platform",
            [xh[1], 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ),
    ];
    for (k, (parent, child, rpy, axis)) in s_chain.into_iter().enumerate() {
        if k < 2 {
            w.empty_link(child);
        }
        w.joint(&Joint {
            name: CENTRAL_S[k],
            kind: "revolute",
            parent,
            child,
            xyz: [0.0; 3],
            rpy,
            axis,
            limit: Some(passive_limit()),
        });
    }
    let pl = &params.platform;
    w.open_link("platform");
    w.inertial(pl.mass, &pl.com, &params.platform_inertia());
    w.visual_cylinder(&[0.0; 3], pl.radius, pl.thickness, "platform_orange");
    w.close_link();
}

/// Leg `i`: U joint at B_i (two revolutes through a massless cross), prismatic limb.
fn write_leg(w: &mut UrdfWriter, params: &RobotParams, model: &RobotModel, home: &Home, i: usize) {
    let (lc, lp) = (&params.leg_cylinder, &params.leg_piston);
    let n = i + 1;
    let u = model.u1[i];
    let (alpha_h, beta_h) = home.angles[i];
    let cross = U_CROSS[i];
    let cyl = format!("leg{n}_cylinder");
    let pis = format!("leg{n}_piston");
    w.empty_link(cross);
    w.joint(&Joint {
        name: U_ALPHA[i],
        kind: "revolute",
        parent: "base",
        child: cross,
        xyz: model.b[i].into(),
        // Frame R0 Rx(alpha_h): its x axis is still u1.
        rpy: rpy(&(rot_axis(&u, alpha_h) * r0(&u))),
        axis: [1.0, 0.0, 0.0],
        limit: Some(passive_limit()),
    });
    w.open_link(&cyl);
    w.inertial(
        lc.mass,
        &[0.0, 0.0, lc.com_offset],
        &axisymmetric(lc.inertia_transverse, lc.inertia_axial),
    );
    w.visual_cylinder(
        &[0.0, 0.0, 0.5 * lc.length],
        lc.radius,
        lc.length,
        "cylinder_blue",
    );
    w.close_link();
    w.joint(&Joint {
        name: U_BETA[i],
        kind: "revolute",
        parent: cross,
        child: &cyl,
        xyz: [0.0; 3],
        // R0 Rx(alpha) Ry(beta) = Rot(u1, alpha) Rot(v, beta) R0 (docs/model.md, Universal joints).
        rpy: [0.0, beta_h, 0.0],
        axis: [0.0, 1.0, 0.0],
        limit: Some(passive_limit()),
    });
    w.open_link(&pis);
    w.inertial(
        lp.mass,
        &[0.0, 0.0, -lp.com_offset],
        &axisymmetric(lp.inertia_transverse, lp.inertia_axial),
    );
    w.visual_cylinder(
        &[0.0, 0.0, -0.5 * lp.length],
        lp.radius,
        lp.length,
        "piston_steel",
    );
    w.close_link();
    w.joint(&Joint {
        name: PRISMATIC[i + 1],
        kind: "prismatic",
        parent: &cyl,
        child: &pis,
        xyz: [0.0, 0.0, home.q[i + 1]],
        rpy: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        limit: Some(stroke_limit(params.legs[i].stroke, home.q[i + 1])),
    });
}

/// Loop closures: the piston tip frame (its link frame at A_i) and the platform point A_i,
/// oriented so that both frames coincide in the home pose.
fn write_loop_closures(w: &mut UrdfWriter, model: &RobotModel, home: &Home) {
    for (i, name) in LOOP_S.iter().enumerate() {
        let frame2 = home.rot.transpose() * home.r_leg[i];
        w.line(&format!(r#"  <loop_joint name="{name}" type="spherical">"#));
        w.line(&format!(
            r#"    <link1 link="leg{}_piston" xyz="0 0 0" rpy="0 0 0"/>"#,
            i + 1
        ));
        w.line(&format!(
            r#"    <link2 link="platform" xyz="{}" rpy="{}"/>"#,
            vec3(&model.a[i].into()),
            vec3(&rpy(&frame2))
        ));
        w.line("  </loop_joint>");
    }
}

fn axisymmetric(transverse: f64, axial: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(transverse, transverse, axial))
}

/// A stroke [min, max] of limb length as limits of the offset-from-home coordinate.
fn stroke_limit(stroke: [f64; 2], home: f64) -> Limit {
    Limit {
        lower: stroke[0] - home,
        upper: stroke[1] - home,
        effort: ACTUATOR_EFFORT,
        velocity: ACTUATOR_VELOCITY,
    }
}

fn passive_limit() -> Limit {
    Limit {
        lower: -std::f64::consts::PI,
        upper: std::f64::consts::PI,
        effort: 0.0,
        velocity: ACTUATOR_VELOCITY,
    }
}

struct Limit {
    lower: f64,
    upper: f64,
    effort: f64,
    velocity: f64,
}

struct Joint<'a> {
    name: &'a str,
    kind: &'a str,
    parent: &'a str,
    child: &'a str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limit: Option<Limit>,
}

#[derive(Default)]
struct UrdfWriter {
    out: String,
}

impl UrdfWriter {
    fn line(&mut self, s: &str) {
        self.out.push_str(s);
        self.out.push('\n');
    }

    fn open_link(&mut self, name: &str) {
        self.line(&format!(r#"  <link name="{name}">"#));
    }

    fn close_link(&mut self) {
        self.line("  </link>");
    }

    /// A massless intermediate link: no inertial, no visual.
    fn empty_link(&mut self, name: &str) {
        self.line(&format!(r#"  <link name="{name}"/>"#));
    }

    fn inertial(&mut self, mass: f64, com: &[f64; 3], i: &Matrix3<f64>) {
        self.line("    <inertial>");
        self.line(&format!(
            r#"      <origin xyz="{}" rpy="0 0 0"/>"#,
            vec3(com)
        ));
        self.line(&format!(r#"      <mass value="{}"/>"#, num(mass)));
        self.line(&format!(
            r#"      <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/>"#,
            num(i[(0, 0)]),
            num(i[(0, 1)]),
            num(i[(0, 2)]),
            num(i[(1, 1)]),
            num(i[(1, 2)]),
            num(i[(2, 2)])
        ));
        self.line("    </inertial>");
    }

    fn visual_cylinder(&mut self, xyz: &[f64; 3], radius: f64, length: f64, material: &str) {
        self.line("    <visual>");
        self.line(&format!(
            r#"      <origin xyz="{}" rpy="0 0 0"/>"#,
            vec3(xyz)
        ));
        self.line(&format!(
            r#"      <geometry><cylinder radius="{}" length="{}"/></geometry>"#,
            num(radius),
            num(length)
        ));
        self.line(&format!(r#"      <material name="{material}"/>"#));
        self.line("    </visual>");
    }

    fn joint_fixed(&mut self, name: &str, parent: &str, child: &str) {
        self.line(&format!(r#"  <joint name="{name}" type="fixed">"#));
        self.line(r#"    <origin xyz="0 0 0" rpy="0 0 0"/>"#);
        self.line(&format!(r#"    <parent link="{parent}"/>"#));
        self.line(&format!(r#"    <child link="{child}"/>"#));
        self.line("  </joint>");
    }

    fn joint(&mut self, j: &Joint) {
        self.line(&format!(r#"  <joint name="{}" type="{}">"#, j.name, j.kind));
        self.line(&format!(
            r#"    <origin xyz="{}" rpy="{}"/>"#,
            vec3(&j.xyz),
            vec3(&j.rpy)
        ));
        self.line(&format!(r#"    <parent link="{}"/>"#, j.parent));
        self.line(&format!(r#"    <child link="{}"/>"#, j.child));
        self.line(&format!(r#"    <axis xyz="{}"/>"#, vec3(&j.axis)));
        if let Some(l) = &j.limit {
            self.line(&format!(
                r#"    <limit lower="{}" upper="{}" effort="{}" velocity="{}"/>"#,
                num(l.lower),
                num(l.upper),
                num(l.effort),
                num(l.velocity)
            ));
        }
        self.line("  </joint>");
    }
}
