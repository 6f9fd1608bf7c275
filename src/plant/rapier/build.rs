//! From a [`UrdfModel`] to rapier bodies and joints, in one of two [`Articulation`]s.
//!
//! **Impulse joints** (maximal coordinates, every joint a constraint):
//! - A link with an inertial becomes a dynamic body whose frame is the link frame; the root,
//!   and links fixed to it, become fixed bodies.
//! - A joint between two such links becomes the rapier joint of the same kind.
//! - Three revolute joints through massless links whose axes meet in one point (the central S
//!   joint) become one spherical joint: exact, since the massless links carry no dynamics.
//! - Two revolute joints through a massless "cross" pinned to a fixed link (a U joint) cannot
//!   be one rapier joint: rapier locks an angular axis through the relative quaternion, which
//!   does not describe a Cardan joint. The cross becomes a body with a *solver* inertia: its
//!   point is pinned, so its mass never enters the dynamics, and its rotation is about the first
//!   axis only, so only its inertia about that axis does, and that one is made negligible
//!   ([`CROSS_FREE_AXIS_RATIO`]). The heavy, locked directions keep the joint chain well
//!   conditioned for the iterative solver.
//!
//! **Multibody** (reduced coordinates): every URDF joint of the tree becomes a one-degree-of-
//! freedom multibody joint, massless links become massless links, and only the loop closures
//! are constraints. The tree is then exact by construction. Rapier's default multibody damping
//! (0.1 on angular dofs) is cleared.
//!
//! In both, `<loop_joint type="spherical">` becomes a spherical impulse joint, and, when asked,
//! each prismatic joint gets an implicit viscous term whose coefficient the plant sets every
//! step ([`SliderDamping`]): a force-based velocity motor of an impulse joint, the dof damping of
//! a multibody. Joint limits are not handed to rapier: the plant reports a stroke violation as an
//! error instead of stopping the limb (docs/model.md, Checks).

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::{
    DVector, GenericJointBuilder, ImpulseJointHandle, JointAxesMask, JointAxis, MassProperties,
    Matrix, MotorModel, MultibodyJointHandle, PhysicsWorld, Pose, RigidBodyBuilder,
    RigidBodyHandle, Rotation, Vector,
};
use serde::{Deserialize, Serialize};

use crate::export::urdf_model::{JointKind, UrdfModel};
use crate::plant::build_error::UnfitUrdf;

/// Inertia of a U-joint cross about its free axis, relative to its solver inertia about the
/// locked axes (which equals the mean principal inertia of the leg body it carries).
/// The cross adds this much inertia to the leg's rotation about u1: with 1e-4, about 3e-8
/// kg m^2 against the leg's 1e-2 kg m^2 about B_i, a relative 3e-6.
pub const CROSS_FREE_AXIS_RATIO: f64 = 1e-4;

/// How the joint tree is simulated (scenario field `rapier.articulation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Articulation {
    /// Every joint an impulse joint (maximal coordinates).
    #[default]
    Impulse,
    /// The tree as a rapier multibody (reduced coordinates), the loops as impulse joints.
    Multibody,
}

/// What a body stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyRole {
    Fixed,
    /// A link with its own inertial.
    Massive,
    /// A massless link: a U-joint cross with a solver inertia (impulse joints), or a
    /// massless multibody link.
    Massless,
}

/// Viscous damping between two bodies: torque -b * omega_rel (projected on `axis1` if given,
/// in body 1's frame) on body 2 and the opposite on body 1.
#[derive(Debug, Clone, Copy)]
pub struct Damper {
    pub body1: RigidBodyHandle,
    pub body2: RigidBodyHandle,
    pub axis1: Option<Vector3<f64>>,
}

/// A loop-closing joint's two points, in their body frames.
#[derive(Debug, Clone, Copy)]
pub struct LoopProbe {
    pub body1: RigidBodyHandle,
    pub point1: Vector3<f64>,
    pub body2: RigidBodyHandle,
    pub point2: Vector3<f64>,
}

/// The joint coordinates and rates the world starts at (indexed like `UrdfModel::joints`).
pub struct Start<'a> {
    pub q: &'a [f64],
    pub qd: &'a [f64],
}

/// Where the implicit viscous coefficient of a prismatic joint lives.
#[derive(Debug, Clone, Copy)]
pub enum SliderDamping {
    /// The force-based velocity motor (target 0) on the joint's free axis.
    Impulse(ImpulseJointHandle),
    /// The multibody's damping of the joint's dof.
    Multibody(MultibodyJointHandle),
}

impl SliderDamping {
    /// Sets the viscous coefficient (N s/m, >= 0). A motor with zero damping would be a rigid
    /// velocity lock in rapier, so zero switches the motor off instead.
    pub fn set(&self, world: &mut PhysicsWorld, damping: f64) {
        match *self {
            SliderDamping::Impulse(h) => {
                if let Some(j) = world.impulse_joints.get_mut(h, false) {
                    if damping > 0.0 {
                        j.data.set_motor_velocity(JointAxis::LinX, 0.0, damping);
                    } else {
                        j.data.motor_axes.remove(JointAxesMask::LIN_X);
                    }
                }
            }
            SliderDamping::Multibody(h) => {
                if let Some((mb, link)) = world.multibody_joints.get_mut(h) {
                    let dof = mb.link(link).map(|l| l.assembly_id());
                    if let Some(dof) = dof {
                        mb.damping_mut()[dof] = damping;
                    }
                }
            }
        }
    }
}

pub struct Built {
    pub world: PhysicsWorld,
    /// Per URDF joint: the damping handle of each prismatic joint (when asked for).
    pub slider_damping: Vec<Option<SliderDamping>>,
    /// Body of each URDF link (None for merged massless links).
    pub link_body: Vec<Option<RigidBodyHandle>>,
    pub dampers: Vec<Damper>,
    pub loops: Vec<LoopProbe>,
}

pub fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

pub fn from_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

pub fn to_pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation.quaternion();
    Pose::from_parts(
        to_vec(&p.translation.vector),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        from_vec(p.translation).into(),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn to_mat(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        to_vec(&m.column(0).into_owned()),
        to_vec(&m.column(1).into_owned()),
        to_vec(&m.column(2).into_owned()),
    )
}

/// The rotation taking e_x to `axis` (rapier's joints free or lock their local x axis).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Builds the rapier world at joint coordinates `start`, with the tree as `articulation`;
/// with `slider_motors`, every prismatic joint gets a [`SliderDamping`] (initially off).
pub fn build(
    m: &UrdfModel,
    start: &Start,
    articulation: Articulation,
    slider_motors: bool,
) -> Result<Built, UnfitUrdf> {
    let roles = classify(m, articulation);
    let poses = m.forward_kinematics(start.q);
    let vels = com_velocities(m, start);
    let mut world = PhysicsWorld::new();
    let mut link_body = vec![None; m.links.len()];
    for (i, link) in m.links.iter().enumerate() {
        let Some(role) = roles[i] else { continue };
        let builder = match role {
            BodyRole::Fixed => RigidBodyBuilder::fixed(),
            BodyRole::Massive | BodyRole::Massless => {
                let mp = match (link.inertial, articulation) {
                    (Some(inr), _) => MassProperties::with_inertia_matrix(
                        to_vec(&inr.com),
                        inr.mass,
                        to_mat(&inr.inertia),
                    ),
                    (None, Articulation::Impulse) => cross_mass(m, i),
                    (None, Articulation::Multibody) => MassProperties::default(),
                };
                let (v, w) = vels[i];
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(mp)
                    .linvel(to_vec(&v))
                    .angvel(to_vec(&w))
                    .can_sleep(false)
                    .ccd_enabled(false)
            }
        };
        link_body[i] = Some(world.insert_body(builder.pose(to_pose(&poses[i])).build()));
    }

    let mut slider_damping = vec![None; m.joints.len()];
    match articulation {
        Articulation::Impulse => impulse_tree(
            m,
            &roles,
            &link_body,
            &mut world,
            slider_motors,
            &mut slider_damping,
        )?,
        Articulation::Multibody => multibody_tree(
            m,
            start,
            &link_body,
            &mut world,
            slider_motors,
            &mut slider_damping,
        )?,
    }

    let mut loops = Vec::new();
    for lj in &m.loops {
        let body = |l: usize| {
            link_body[l].ok_or_else(|| UnfitUrdf::MasslessLoopLink {
                loop_joint: lj.name.clone(),
                link: m.links[l].name.clone(),
            })
        };
        let (b1, b2) = (body(lj.link1)?, body(lj.link2)?);
        let (p1, p2) = (lj.frame1.translation.vector, lj.frame2.translation.vector);
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_SPHERICAL_AXES)
            .local_anchor1(to_vec(&p1))
            .local_anchor2(to_vec(&p2))
            .contacts_enabled(false);
        world.insert_impulse_joint(b1, b2, joint.build());
        loops.push(LoopProbe {
            body1: b1,
            point1: p1,
            body2: b2,
            point2: p2,
        });
    }
    let dampers = dampers(m, &link_body);
    Ok(Built {
        world,
        slider_damping,
        link_body,
        dampers,
        loops,
    })
}

/// Which links get bodies, and of which kind.
fn classify(m: &UrdfModel, articulation: Articulation) -> Vec<Option<BodyRole>> {
    let mut roles: Vec<Option<BodyRole>> = vec![None; m.links.len()];
    roles[m.root] = Some(BodyRole::Fixed);
    for &j in &m.order {
        let joint = &m.joints[j];
        let c = joint.child;
        let parent_fixed = roles[joint.parent] == Some(BodyRole::Fixed);
        roles[c] = if joint.kind == JointKind::Fixed && parent_fixed {
            Some(BodyRole::Fixed)
        } else if m.links[c].inertial.is_some() {
            Some(BodyRole::Massive)
        } else if articulation == Articulation::Multibody
            || (joint.kind == JointKind::Revolute && parent_fixed && is_cross(m, c))
        {
            Some(BodyRole::Massless)
        } else {
            None // merged into a spherical chain (checked by `impulse_tree`)
        };
    }
    roles
}

/// COM velocities (linear, angular) of every link, by central differences of the forward
/// kinematics along the joint rates.
fn com_velocities(m: &UrdfModel, start: &Start) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut out = vec![(Vector3::zeros(), Vector3::zeros()); m.links.len()];
    if start.qd.iter().all(|v| *v == 0.0) {
        return out;
    }
    let h = 1e-6;
    let shifted = |s: f64| {
        let q: Vec<f64> = start
            .q
            .iter()
            .zip(start.qd)
            .map(|(q, v)| q + s * h * v)
            .collect();
        m.forward_kinematics(&q)
    };
    let (plus, minus) = (shifted(1.0), shifted(-1.0));
    for (i, link) in m.links.iter().enumerate() {
        let com = nalgebra::Point3::from(link.inertial.map(|n| n.com).unwrap_or_default());
        let v = (plus[i] * com - minus[i] * com) / (2.0 * h);
        let w = (plus[i].rotation * minus[i].rotation.inverse()).scaled_axis() / (2.0 * h);
        out[i] = (v, w);
    }
    out
}

/// The joint tree as impulse joints: for every non-fixed body, the joint chain up to the
/// nearest body becomes one rapier joint.
fn impulse_tree(
    m: &UrdfModel,
    roles: &[Option<BodyRole>],
    link_body: &[Option<RigidBodyHandle>],
    world: &mut PhysicsWorld,
    slider_motors: bool,
    slider_damping: &mut [Option<SliderDamping>],
) -> Result<(), UnfitUrdf> {
    for (c, role) in roles.iter().enumerate() {
        if matches!(role, None | Some(BodyRole::Fixed)) {
            continue;
        }
        let mut chain = Vec::new();
        let mut l = c;
        loop {
            let j = m.links[l]
                .parent_joint
                .expect("only the root has no parent");
            chain.push(j);
            l = m.joints[j].parent;
            if roles[l].is_some() {
                break;
            }
        }
        chain.reverse();
        let kinds: Vec<JointKind> = chain.iter().map(|&j| m.joints[j].kind).collect();
        let first = &m.joints[chain[0]];
        let joint = match kinds.as_slice() {
            [JointKind::Fixed] => GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
                .local_frame1(to_pose(&first.origin)),
            [k @ (JointKind::Revolute | JointKind::Prismatic)] => {
                single_joint(first, *k, slider_motors)
            }
            [JointKind::Revolute, JointKind::Revolute, JointKind::Revolute]
                if spherical_chain(m, &chain) =>
            {
                GenericJointBuilder::new(JointAxesMask::LOCKED_SPHERICAL_AXES)
                    .local_anchor1(to_vec(&first.origin.translation.vector))
            }
            _ => {
                return Err(UnfitUrdf::ImpulseChain {
                    link: m.links[c].name.clone(),
                    chain: chain.iter().map(|&j| m.joints[j].name.clone()).collect(),
                    from: m.links[l].name.clone(),
                });
            }
        };
        let (p, cb) = (link_body[l].unwrap(), link_body[c].unwrap());
        let handle = world.insert_impulse_joint(p, cb, joint.contacts_enabled(false).build());
        if slider_motors && kinds == [JointKind::Prismatic] {
            slider_damping[chain[0]] = Some(SliderDamping::Impulse(handle));
        }
    }
    Ok(())
}

/// A revolute or prismatic joint: rapier frees the local x axis of the joint frames, which
/// coincide at joint coordinate 0 and differ by the free motion otherwise. A prismatic joint
/// with `motor` gets a force-based velocity motor model, off until [`SliderDamping::set`].
fn single_joint(
    joint: &crate::export::urdf_model::Joint,
    kind: JointKind,
    motor: bool,
) -> GenericJointBuilder {
    let r = x_to(&joint.axis);
    let mask = match kind {
        JointKind::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
        JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
        JointKind::Fixed => JointAxesMask::LOCKED_FIXED_AXES,
    };
    let b = GenericJointBuilder::new(mask)
        .local_frame1(to_pose(&(joint.origin * r)))
        .local_frame2(to_pose(&Isometry3::from_parts(Default::default(), r)));
    if kind == JointKind::Prismatic && motor {
        b.motor_model(JointAxis::LinX, MotorModel::ForceBased)
    } else {
        b
    }
}

/// The joint tree as rapier multibodies, one joint per URDF joint, set to the start
/// coordinates and rates.
fn multibody_tree(
    m: &UrdfModel,
    start: &Start,
    link_body: &[Option<RigidBodyHandle>],
    world: &mut PhysicsWorld,
    slider_motors: bool,
    slider_damping: &mut [Option<SliderDamping>],
) -> Result<(), UnfitUrdf> {
    let mut inserted = Vec::new();
    for &j in &m.order {
        let joint = &m.joints[j];
        let (Some(mut p), Some(c)) = (link_body[joint.parent], link_body[joint.child]) else {
            continue;
        };
        if world.bodies[c].is_fixed() {
            continue;
        }
        // Each chain that starts at a fixed body gets a fixed root of its own, so that every
        // limb is a small multibody (3 or 4 dofs) instead of one 13-dof tree: rapier rebuilds
        // each multibody's dense mass matrix every sub-step, and the limbs are coupled through
        // the loop constraints anyway. Measured: 219 -> 131 us per period at 1 x 6 x 2.
        if world.bodies[p].is_fixed() {
            let pose = *world.bodies[p].position();
            p = world.insert_body(RigidBodyBuilder::fixed().pose(pose).build());
        }
        let data = single_joint(joint, joint.kind, false)
            .contacts_enabled(false)
            .build();
        let handle = world
            .multibody_joints
            .insert(p, c, data, true)
            .ok_or_else(|| UnfitUrdf::Multibody {
                joint: joint.name.clone(),
            })?;
        inserted.push((j, handle, c));
    }
    for &(j, handle, _) in &inserted {
        let (mb, link_id) = world
            .multibody_joints
            .get_mut(handle)
            .expect("just inserted");
        let dof = mb.link(link_id).expect("the joint's link").assembly_id();
        let ndofs = mb.ndofs();
        mb.damping_mut().fill(0.0);
        if m.joints[j].kind == JointKind::Fixed {
            continue;
        }
        let mut disp = DVector::zeros(ndofs);
        disp[dof] = start.q[j];
        mb.apply_displacements(disp.as_slice());
        mb.generalized_velocity_mut()[dof] = start.qd[j];
    }
    if slider_motors {
        for &(j, handle, _) in &inserted {
            if m.joints[j].kind == JointKind::Prismatic {
                slider_damping[j] = Some(SliderDamping::Multibody(handle));
            }
        }
    }
    let mut roots: Vec<_> = inserted
        .iter()
        .map(|&(_, _, c)| {
            world
                .multibody_joints
                .rigid_body_link(c)
                .expect("a link")
                .multibody
        })
        .collect();
    roots.sort_by_key(|r| r.0);
    roots.dedup();
    for r in roots {
        let mb = world
            .multibody_joints
            .get_multibody_mut(r)
            .expect("a multibody");
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }
    Ok(())
}

/// Passive viscous damping (docs/model.md, Friction) between the links with inertia (or fixed): across a
/// single revolute about its axis; across a chain of two or three revolutes (U, S) and across
/// the loop joints isotropically, -b omega_rel (equal to per-axis damping of perpendicular axes).
fn dampers(m: &UrdfModel, link_body: &[Option<RigidBodyHandle>]) -> Vec<Damper> {
    let anchor = |l: usize| l == m.root || m.links[l].inertial.is_some();
    let mut out = Vec::new();
    for (c, link) in m.links.iter().enumerate() {
        if link.inertial.is_none() || c == m.root {
            continue;
        }
        let mut chain = Vec::new();
        let mut l = c;
        while let Some(j) = m.links[l].parent_joint {
            chain.push(j);
            l = m.joints[j].parent;
            if anchor(l) {
                break;
            }
        }
        if chain
            .iter()
            .any(|&j| m.joints[j].kind != JointKind::Revolute)
        {
            continue;
        }
        let (Some(b1), Some(b2)) = (link_body[l], link_body[c]) else {
            continue;
        };
        let axis1 = (chain.len() == 1).then(|| m.joints[chain[0]].axis_in_parent());
        out.push(Damper {
            body1: b1,
            body2: b2,
            axis1,
        });
    }
    for lj in &m.loops {
        if let (Some(b1), Some(b2)) = (link_body[lj.link1], link_body[lj.link2]) {
            out.push(Damper {
                body1: b1,
                body2: b2,
                axis1: None,
            });
        }
    }
    out
}

/// A massless link with one revolute child joint about the same point, to a massive link.
fn is_cross(m: &UrdfModel, l: usize) -> bool {
    let link = &m.links[l];
    if link.child_joints.len() != 1 {
        return false;
    }
    let j = &m.joints[link.child_joints[0]];
    j.kind == JointKind::Revolute
        && j.origin.translation.vector.norm() < 1e-12
        && m.links[j.child].inertial.is_some()
}

/// Solver mass properties of a pinned cross: the carried body's mass, its mean principal
/// inertia about the locked axes, and a negligible one about the free axis.
fn cross_mass(m: &UrdfModel, l: usize) -> MassProperties {
    let free = m.joints[m.links[l].parent_joint.unwrap()].axis.into_inner();
    let carried = m.links[m.joints[m.links[l].child_joints[0]].child]
        .inertial
        .expect("checked by is_cross");
    let big = carried.inertia.trace() / 3.0;
    let inertia = (Matrix3::identity() - free * free.transpose()) * big
        + free * free.transpose() * (big * CROSS_FREE_AXIS_RATIO);
    MassProperties::with_inertia_matrix(Vector::ZERO, carried.mass, to_mat(&inertia))
}

/// Three revolute joints whose later origins do not translate (axes meet in one point) and
/// whose axes, at the zero configuration, span space.
fn spherical_chain(m: &UrdfModel, chain: &[usize]) -> bool {
    let mut frame = Isometry3::identity();
    let mut axes = Vec::with_capacity(3);
    for (k, &j) in chain.iter().enumerate() {
        let joint = &m.joints[j];
        if k > 0 && joint.origin.translation.vector.norm() > 1e-12 {
            return false;
        }
        frame *= joint.origin;
        axes.push(frame.rotation * joint.axis.into_inner());
    }
    Matrix3::from_columns(&axes).determinant().abs() > 1e-6
}
