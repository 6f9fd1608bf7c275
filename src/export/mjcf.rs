//! MJCF (MuJoCo) description of the robot, generated from [`RobotParams`] for the MuJoCo
//! cross-check (`validation/`, docs/validation.md).
//!
//! The same tree as the URDF with MuJoCo's native joints:
//!
//! ```text
//! world
//! └─ base (fixed; an explicit zero inertial)
//!    ├─ central_cylinder (fixed)
//!    │  └─ central_piston   slide `central_slide` along e_z          qpos = q0 = z
//!    │     └─ platform      ball `platform_ball` at A0                qpos = quat(R), w,x,y,z
//!    └─ leg{i}_cylinder     at B_i, orientation R0 = [u1, v, e_z] (docs/model.md, Universal joints)
//!       │                   hinge `leg{i}_u1` axis "1 0 0" (= u1)    qpos = alpha_i
//!       │                   hinge `leg{i}_u2` axis "0 1 0" (= v)     qpos = beta_i
//!       └─ leg{i}_piston    slide `leg{i}_slide` along the leg      qpos = q_i
//! ```
//!
//! Frames follow [`crate::robot::link_poses::link_poses`]: cylinders at B_i (and the base
//! origin), pistons and the platform at their tips A_i (A0). Slides carry `ref` = the assembled
//! length, so a slide's qpos is the limb length itself, and the hinges' qpos are the U-joint
//! angles (alpha about u1, then beta about v; docs/model.md, Universal joints). The three S
//! joints at A_i are `<connect>` equality constraints between the sites `leg{i}_tip` (piston)
//! and `leg{i}_anchor` (platform).
//!
//! A leg body's frame is R0 and its hinges are "1 0 0" then "0 1 0", so the angles are exactly
//! those of [`crate::robot::link_poses::u_joint_angles`]; MuJoCo's `qpos0` therefore has the
//! legs upright. The closed pose is the keyframe `assembled` (the paper trajectory's start):
//! load it with `mj_resetDataKeyframe(m, d, 0)`.
//! qpos order: `central_slide`, `platform_ball` (4), then `leg{i}_u1`, `leg{i}_u2`,
//! `leg{i}_slide` for i = 1, 2, 3 (nq = 14, nv = 13). Actuators: `motor` on each slide, gear 1,
//! unlimited: `central_motor`, `leg1_motor`, `leg2_motor`, `leg3_motor` (ctrl = tau0..tau3, N).
//!
//! Inertias are explicit (`inertiafromgeom="false"`); geoms are visual only (contact disabled).
//! The static `base` too has an `<inertial>`, of zero mass: it is welded to the world, so
//! MuJoCo's dynamics are the same with or without it, and parsers that take every body's
//! inertia from `<inertial>` or from its geoms (Pinocchio's MJCF reader) then load the file
//! instead of refusing a body with geoms and no inertial.
//! Slides carry their stroke as `range` with `limited="false"`: like the other plants, a MuJoCo
//! run must report a stroke violation, not stop at a joint limit (docs/model.md, Checks).

use std::fmt::Write;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3, Vector4};

use super::{num, vec3};
use crate::robot::kinematics::update_kinematics;
use crate::robot::link_poses::u_joint_angles;
use crate::robot::{ModelData, RobotModel, RobotParams, Variant};
use crate::trajectory::Septic;

/// Names of the four actuators, in the order of tau.
pub const ACTUATOR_NAMES: [&str; 4] = ["central_motor", "leg1_motor", "leg2_motor", "leg3_motor"];

/// Integration step written into the file (the control period of the paper's setup).
pub const TIMESTEP: f64 = 1e-3;

/// Loop-closure softness: solref (time constant at its refsafe minimum 2 * timestep, critical
/// damping) and solimp (impedance 0.9999, the largest MuJoCo accepts): as stiff as RK4 at
/// 1 ms allows.
const SOLREF: &str = "0.002 1";
const SOLIMP: &str = "0.9999 0.9999 0.001 0.5 2";

/// The MJCF text of the robot, assembled at the paper trajectory's start (keyframe `assembled`).
pub fn mjcf(params: &RobotParams) -> String {
    let x0 = Septic::paper().start;
    let mut s = String::new();
    write_model(&mut s, params, &x0).expect("writing to a String cannot fail");
    s
}

/// The assembled joint coordinates at pose `x0`, in qpos order (see the module docs).
pub fn assembled_qpos(params: &RobotParams, x0: &Vector4<f64>) -> [f64; 14] {
    let model = RobotModel::new(params, Variant::Exact);
    let mut data = ModelData::new();
    update_kinematics(&model, &mut data, x0, &Vector4::zeros());
    let quat = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(data.rot));
    // Keep w >= 0 (the same rotation; a canonical sign keeps the file stable).
    let sign = if quat.w < 0.0 { -1.0 } else { 1.0 };
    let angles = u_joint_angles(&model, &data);
    let mut qpos = [0.0; 14];
    qpos[0] = x0[0];
    qpos[1] = sign * quat.w;
    qpos[2] = sign * quat.i;
    qpos[3] = sign * quat.j;
    qpos[4] = sign * quat.k;
    for i in 0..3 {
        qpos[5 + 3 * i] = angles[i].0;
        qpos[6 + 3 * i] = angles[i].1;
        qpos[7 + 3 * i] = data.q[i + 1];
    }
    qpos
}

/// `<inertial>` with a diagonal or full inertia (full only when off-diagonal terms exist, so
/// that a diagonal inertia is stored exactly, with no principal-axis rotation).
fn inertial(pos: &[f64; 3], mass: f64, i: &Matrix3<f64>) -> String {
    let off = [i[(0, 1)], i[(0, 2)], i[(1, 2)]];
    if off.iter().all(|v| *v == 0.0) {
        format!(
            "<inertial pos=\"{}\" mass=\"{}\" diaginertia=\"{} {} {}\"/>",
            vec3(pos),
            num(mass),
            num(i[(0, 0)]),
            num(i[(1, 1)]),
            num(i[(2, 2)])
        )
    } else {
        format!(
            "<inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
            vec3(pos),
            num(mass),
            num(i[(0, 0)]),
            num(i[(1, 1)]),
            num(i[(2, 2)]),
            num(off[0]),
            num(off[1]),
            num(off[2])
        )
    }
}

/// Inertia of an axisymmetric body about its own z axis.
fn axisymmetric(transverse: f64, axial: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(transverse, transverse, axial))
}

fn write_model(s: &mut String, p: &RobotParams, x0: &Vector4<f64>) -> std::fmt::Result {
    let qpos = assembled_qpos(p, x0);
    write_header(s, p, x0)?;
    write_base(s, p)?;
    write_central_limb(s, p, qpos[0])?;
    write_legs(s, p, &qpos)?;
    writeln!(s, "    </body>")?;
    writeln!(s, "  </worldbody>")?;
    write_closures_and_actuators(s)?;
    write_keyframe(s, &qpos)
}

/// The XML declaration, the comment naming the joints and actuators, and the compiler, option
/// and default elements.
fn write_header(s: &mut String, p: &RobotParams, x0: &Vector4<f64>) -> std::fmt::Result {
    writeln!(s, "<?xml version=\"1.0\"?>")?;
    writeln!(
        s,
        "<!-- Generated by `upsps-twin models` from the robot parameters ({}). Do not edit.",
        p.name.replace("--", "-")
    )?;
    writeln!(
        s,
        "     Joints: central_slide (qpos = z), platform_ball (quaternion w x y z of R), leg{{i}}_u1 / leg{{i}}_u2"
    )?;
    writeln!(
        s,
        "     (U-joint angles alpha, beta about u1 and v), leg{{i}}_slide (qpos = leg length q_i)."
    )?;
    writeln!(
        s,
        "     Actuators: central_motor, leg1_motor, leg2_motor, leg3_motor (ctrl = tau0..tau3 in N)."
    )?;
    writeln!(
        s,
        "     Closed pose: keyframe \"assembled\" (x = [{}, {}, {}, {}]); qpos0 has the legs upright. -->",
        num(x0[0]),
        num(x0[1]),
        num(x0[2]),
        num(x0[3])
    )?;
    writeln!(s, "<mujoco model=\"upsps\">")?;
    writeln!(
        s,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>"
    )?;
    writeln!(
        s,
        "  <option timestep=\"{}\" integrator=\"RK4\" gravity=\"{}\" solver=\"Newton\" tolerance=\"1e-12\" iterations=\"100\">",
        num(TIMESTEP),
        vec3(&p.gravity)
    )?;
    writeln!(s, "    <flag contact=\"disable\"/>")?;
    writeln!(s, "  </option>")?;
    writeln!(s, "  <default>")?;
    writeln!(
        s,
        "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.6 0.6 0.65 1\"/>"
    )?;
    writeln!(s, "  </default>")?;
    Ok(())
}

/// Opens the world body and the static base (closed after the legs).
fn write_base(s: &mut String, p: &RobotParams) -> std::fmt::Result {
    let lc = &p.leg_cylinder;
    writeln!(s, "  <worldbody>")?;
    writeln!(s, "    <body name=\"base\">")?;
    // Static (welded to the world): a zero inertial changes nothing in MuJoCo and lets
    // Pinocchio's MJCF reader, which wants an inertia for every body with geoms, load the file.
    writeln!(
        s,
        "      <inertial pos=\"0 0 0\" mass=\"0\" diaginertia=\"0 0 0\"/>"
    )?;
    // Visual only: a thin plate under the base points.
    let base_r = p
        .legs
        .iter()
        .map(|l| Vector3::from(l.base).norm())
        .fold(0.0, f64::max)
        + 2.0 * lc.radius;
    writeln!(
        s,
        "      <geom name=\"base_plate\" type=\"cylinder\" pos=\"0 0 -0.005\" size=\"{} 0.005\" rgba=\"0.3 0.3 0.3 1\"/>",
        num(base_r)
    )?;
    Ok(())
}

/// The central PS limb: the cylinder is fixed along w0 = e_z, from the base origin up, its
/// piston at `z0` carries the platform.
fn write_central_limb(s: &mut String, p: &RobotParams, z0: f64) -> std::fmt::Result {
    let c = &p.central;
    writeln!(s, "      <body name=\"central_cylinder\">")?;
    let cyl_i = axisymmetric(
        c.cylinder_mass * (3.0 * c.cylinder_radius.powi(2) + c.cylinder_length.powi(2)) / 12.0,
        0.5 * c.cylinder_mass * c.cylinder_radius.powi(2),
    );
    writeln!(
        s,
        "        {}",
        inertial(
            &[0.0, 0.0, 0.5 * c.cylinder_length],
            c.cylinder_mass,
            &cyl_i
        )
    )?;
    writeln!(
        s,
        "        <geom type=\"cylinder\" fromto=\"0 0 0 0 0 {}\" size=\"{}\"/>",
        num(c.cylinder_length),
        num(c.cylinder_radius)
    )?;
    writeln!(
        s,
        "        <body name=\"central_piston\" pos=\"0 0 {}\">",
        num(z0)
    )?;
    writeln!(
        s,
        "          <joint name=\"central_slide\" type=\"slide\" axis=\"0 0 1\" ref=\"{}\" limited=\"false\" range=\"{} {}\"/>",
        num(z0),
        num(c.stroke[0]),
        num(c.stroke[1])
    )?;
    writeln!(
        s,
        "          {}",
        inertial(
            &[0.0, 0.0, -c.piston_com_offset],
            c.piston_mass,
            &axisymmetric(c.piston_inertia_transverse, c.piston_inertia_axial)
        )
    )?;
    writeln!(
        s,
        "          <geom type=\"cylinder\" fromto=\"0 0 {} 0 0 0\" size=\"{}\" rgba=\"0.8 0.8 0.85 1\"/>",
        num(-c.piston_length),
        num(c.piston_radius)
    )?;
    writeln!(s, "          <body name=\"platform\">")?;
    writeln!(
        s,
        "            <joint name=\"platform_ball\" type=\"ball\" pos=\"0 0 0\"/>"
    )?;
    writeln!(
        s,
        "            {}",
        inertial(&p.platform.com, p.platform.mass, &p.platform_inertia())
    )?;
    writeln!(
        s,
        "            <geom type=\"cylinder\" size=\"{} {}\" rgba=\"0.2 0.45 0.8 0.8\"/>",
        num(p.platform.radius),
        num(0.5 * p.platform.thickness)
    )?;
    for (i, leg) in p.legs.iter().enumerate() {
        writeln!(
            s,
            "            <site name=\"leg{}_anchor\" pos=\"{}\" size=\"0.006\"/>",
            i + 1,
            vec3(&leg.platform)
        )?;
    }
    writeln!(s, "          </body>")?;
    writeln!(s, "        </body>")?;
    writeln!(s, "      </body>")?;
    Ok(())
}

/// The UPS legs: cylinder at B_i with orientation R0 = [u1, v, e_z], two hinges, then the
/// piston at its assembled length in `qpos`.
fn write_legs(s: &mut String, p: &RobotParams, qpos: &[f64]) -> std::fmt::Result {
    let (lc, lp) = (&p.leg_cylinder, &p.leg_piston);
    let cyl_leg_i = axisymmetric(lc.inertia_transverse, lc.inertia_axial);
    let pis_leg_i = axisymmetric(lp.inertia_transverse, lp.inertia_axial);
    for (i, leg) in p.legs.iter().enumerate() {
        let n = i + 1;
        let u = Vector3::from(leg.u_axis);
        let v = Vector3::z().cross(&u);
        let qi = qpos[7 + 3 * i];
        writeln!(
            s,
            "      <body name=\"leg{n}_cylinder\" pos=\"{}\" xyaxes=\"{} {} {} {} {} {}\">",
            vec3(&leg.base),
            num(u.x),
            num(u.y),
            num(u.z),
            num(v.x),
            num(v.y),
            num(v.z)
        )?;
        writeln!(
            s,
            "        <joint name=\"leg{n}_u1\" type=\"hinge\" axis=\"1 0 0\"/>"
        )?;
        writeln!(
            s,
            "        <joint name=\"leg{n}_u2\" type=\"hinge\" axis=\"0 1 0\"/>"
        )?;
        writeln!(
            s,
            "        {}",
            inertial(&[0.0, 0.0, lc.com_offset], lc.mass, &cyl_leg_i)
        )?;
        writeln!(
            s,
            "        <geom type=\"cylinder\" fromto=\"0 0 0 0 0 {}\" size=\"{}\"/>",
            num(lc.length),
            num(lc.radius)
        )?;
        writeln!(
            s,
            "        <body name=\"leg{n}_piston\" pos=\"0 0 {}\">",
            num(qi)
        )?;
        writeln!(
            s,
            "          <joint name=\"leg{n}_slide\" type=\"slide\" axis=\"0 0 1\" ref=\"{}\" limited=\"false\" range=\"{} {}\"/>",
            num(qi),
            num(leg.stroke[0]),
            num(leg.stroke[1])
        )?;
        writeln!(
            s,
            "          {}",
            inertial(&[0.0, 0.0, -lp.com_offset], lp.mass, &pis_leg_i)
        )?;
        writeln!(
            s,
            "          <geom type=\"cylinder\" fromto=\"0 0 {} 0 0 0\" size=\"{}\" rgba=\"0.8 0.8 0.85 1\"/>",
            num(-lp.length),
            num(lp.radius)
        )?;
        writeln!(
            s,
            "          <site name=\"leg{n}_tip\" pos=\"0 0 0\" size=\"0.005\"/>"
        )?;
        writeln!(s, "        </body>")?;
        writeln!(s, "      </body>")?;
    }
    Ok(())
}

/// The S joints as `<connect>` equalities and a motor on each slide.
fn write_closures_and_actuators(s: &mut String) -> std::fmt::Result {
    writeln!(s, "  <equality>")?;
    for n in 1..=3 {
        writeln!(
            s,
            "    <connect name=\"leg{n}_closure\" site1=\"leg{n}_tip\" site2=\"leg{n}_anchor\" solref=\"{SOLREF}\" solimp=\"{SOLIMP}\"/>"
        )?;
    }
    writeln!(s, "  </equality>")?;

    writeln!(s, "  <actuator>")?;
    let joints = ["central_slide", "leg1_slide", "leg2_slide", "leg3_slide"];
    for (name, joint) in ACTUATOR_NAMES.iter().zip(joints) {
        writeln!(
            s,
            "    <motor name=\"{name}\" joint=\"{joint}\" gear=\"1\" ctrllimited=\"false\"/>"
        )?;
    }
    writeln!(s, "  </actuator>")?;
    Ok(())
}

/// The closed pose as the keyframe `assembled`, and the end of the file.
fn write_keyframe(s: &mut String, qpos: &[f64]) -> std::fmt::Result {
    writeln!(s, "  <keyframe>")?;
    let q: Vec<String> = qpos.iter().map(|v| num(*v)).collect();
    writeln!(s, "    <key name=\"assembled\" qpos=\"{}\"/>", q.join(" "))?;
    writeln!(s, "  </keyframe>")?;
    writeln!(s, "</mujoco>")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_mjcf_is_current() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/upsps.xml");
        let committed = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            committed == mjcf(&RobotParams::default()),
            "{path} is stale: run `cargo run --release -- models` and commit the result"
        );
    }

    #[test]
    fn is_well_formed_with_the_stable_names() {
        let text = mjcf(&RobotParams::default());
        let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
        let bodies: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("body"))
            .filter_map(|n| n.attribute("name"))
            .collect();
        for name in crate::robot::names::LINK_NAMES {
            assert!(bodies.contains(&name), "body {name} missing");
        }
        let motors = doc
            .descendants()
            .filter(|n| n.has_tag_name("motor"))
            .count();
        let connects = doc
            .descendants()
            .filter(|n| n.has_tag_name("connect"))
            .count();
        assert_eq!((motors, connects), (4, 3));
    }

    #[test]
    fn keyframe_closes_every_loop() {
        // Rebuild the piston tips from the keyframe's joint coordinates the way MuJoCo does
        // (B_i + R0 Rx(alpha) Ry(beta) e_z q_i) and compare with the platform points.
        let p = RobotParams::default();
        let x0 = Septic::paper().start;
        let qpos = assembled_qpos(&p, &x0);
        let quat = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            qpos[1], qpos[2], qpos[3], qpos[4],
        ));
        let pz = Vector3::new(0.0, 0.0, qpos[0]);
        for (i, leg) in p.legs.iter().enumerate() {
            let u = Vector3::from(leg.u_axis);
            let r0 = Matrix3::from_columns(&[u, Vector3::z().cross(&u), Vector3::z()]);
            let (a, b, q) = (qpos[5 + 3 * i], qpos[6 + 3 * i], qpos[7 + 3 * i]);
            let r = r0
                * Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner()
                * Rotation3::from_axis_angle(&Vector3::y_axis(), b).into_inner();
            let tip = Vector3::from(leg.base) + r * Vector3::z() * q;
            let anchor = pz + quat * Vector3::from(leg.platform);
            assert!(
                (tip - anchor).norm() < 1e-15,
                "leg {}: {}",
                i + 1,
                tip - anchor
            );
        }
    }
}
