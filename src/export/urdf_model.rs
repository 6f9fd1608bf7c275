//! The URDF read back (the rapier plant builds from it; the recorder's `/tf` follows its tree): links with their inertials, the joint tree, and the
//! loop-closing joints. `urdf-rs` reads the standard elements (it drops unknown ones), and
//! `roxmltree` reads the `<loop_joint>` elements of the Isaac Sim form. Everything is f64 and
//! in nalgebra types; nothing here knows about rapier, so the forward kinematics is testable on
//! its own (tests/urdf.rs).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

/// A URDF that cannot be used; the message names the file and the element at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {msg}")]
pub struct UrdfError {
    pub origin: String,
    pub msg: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Prismatic,
}

/// Mass, centre of mass and inertia (about the centre of mass), in the link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// None for a massless link (no `<inertial>`, or zero mass).
    pub inertial: Option<Inertial>,
    /// The joint whose child this link is (None for the root).
    pub parent_joint: Option<usize>,
    pub child_joints: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    /// The joint frame in the parent link frame (`<origin>`).
    pub origin: Isometry3<f64>,
    /// The joint axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// `<limit lower upper>` of revolute and prismatic joints.
    pub limits: Option<[f64; 2]>,
}

impl Joint {
    /// The child link frame in the parent link frame at joint coordinate `q` (rad or m).
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let motion = match self.kind {
            JointKind::Fixed => Isometry3::identity(),
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
        };
        self.origin * motion
    }

    /// The joint axis in the parent link frame.
    pub fn axis_in_parent(&self) -> Vector3<f64> {
        self.origin.rotation * self.axis.into_inner()
    }
}

/// A loop-closing spherical joint: the origins of `frame1` on `link1` and `frame2` on `link2`
/// coincide.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopJoint {
    pub name: String,
    pub link1: usize,
    pub frame1: Isometry3<f64>,
    pub link2: usize,
    pub frame2: Isometry3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct UrdfModel {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    pub loops: Vec<LoopJoint>,
    pub root: usize,
    /// Joint indices ordered parents before children.
    pub order: Vec<usize>,
}

impl UrdfModel {
    /// Parses and checks a URDF text; `origin` names its source in error messages.
    pub fn parse(text: &str, origin: &str) -> Result<Self, UrdfError> {
        let err = |msg: String| UrdfError {
            origin: origin.to_string(),
            msg,
        };
        let robot = urdf_rs::read_from_string(text).map_err(|e| err(format!("not a URDF: {e}")))?;

        let mut links = Vec::with_capacity(robot.links.len());
        for l in &robot.links {
            if links.iter().any(|k: &Link| k.name == l.name) {
                return Err(err(format!("link `{}` is defined twice", l.name)));
            }
            links.push(Link {
                name: l.name.clone(),
                inertial: inertial(&l.inertial)
                    .map_err(|m| err(format!("link `{}` <inertial>: {m}", l.name)))?,
                parent_joint: None,
                child_joints: Vec::new(),
            });
        }
        let find = |name: &str, links: &[Link]| links.iter().position(|l| l.name == name);

        let mut joints = Vec::with_capacity(robot.joints.len());
        for (k, j) in robot.joints.iter().enumerate() {
            let what = |m: &str| err(format!("joint `{}`: {m}", j.name));
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    JointKind::Revolute
                }
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(what(&format!(
                        "type {other:?} is not supported (fixed, revolute, continuous, prismatic)"
                    )))
                }
            };
            let parent = find(&j.parent.link, &links)
                .ok_or_else(|| what(&format!("parent link `{}` does not exist", j.parent.link)))?;
            let child = find(&j.child.link, &links)
                .ok_or_else(|| what(&format!("child link `{}` does not exist", j.child.link)))?;
            if let Some(p) = links[child].parent_joint {
                return Err(what(&format!(
                    "link `{}` already has the parent joint `{}`; a URDF is a tree (declare loops as <loop_joint>)",
                    j.child.link, robot.joints[p].name
                )));
            }
            let axis = Vector3::from(j.axis.xyz.0);
            if !(axis.iter().all(|v| v.is_finite()) && axis.norm() > 1e-12) {
                return Err(what(&format!(
                    "axis {:?} is not a non-zero vector",
                    j.axis.xyz.0
                )));
            }
            let limits = match kind {
                JointKind::Fixed => None,
                _ if j.joint_type == urdf_rs::JointType::Continuous => None,
                _ => {
                    let (lo, hi) = (j.limit.lower, j.limit.upper);
                    if lo.is_nan() || hi.is_nan() || lo > hi {
                        return Err(what(&format!("limit lower {lo} > upper {hi}")));
                    }
                    Some([lo, hi])
                }
            };
            links[parent].child_joints.push(k);
            links[child].parent_joint = Some(k);
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                parent,
                child,
                origin: pose(&j.origin.xyz.0, &j.origin.rpy.0)
                    .map_err(|m| what(&format!("<origin> {m}")))?,
                axis: Unit::new_normalize(axis),
                limits,
            });
        }

        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| links[i].parent_joint.is_none())
            .collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&i| links[i].name.as_str()).collect();
            return Err(err(format!(
                "a URDF tree has exactly one root link; found {}: {names:?}",
                roots.len()
            )));
        }
        let root = roots[0];
        // Breadth-first from the root; a cycle would leave links unreached.
        let mut order = Vec::with_capacity(joints.len());
        let mut queue = vec![root];
        while let Some(l) = queue.pop() {
            for &j in &links[l].child_joints {
                order.push(j);
                queue.push(joints[j].child);
            }
        }
        if order.len() != joints.len() {
            return Err(err(
                "the joints do not form a tree rooted at the root link".into()
            ));
        }

        let loops = loop_joints(text, &links).map_err(err)?;
        Ok(Self {
            name: robot.name,
            links,
            joints,
            loops,
            root,
            order,
        })
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// World poses of every link (indexed like `links`) with the root at the identity and
    /// joint coordinates `q` (indexed like `joints`; fixed joints ignore theirs).
    pub fn forward_kinematics(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.order {
            let joint = &self.joints[j];
            poses[joint.child] = poses[joint.parent] * joint.transform(q[j]);
        }
        poses
    }

    /// Joint coordinates from (name, value) pairs; every movable joint must be named.
    pub fn coordinates(&self, named: &[(&str, f64)]) -> Result<Vec<f64>, String> {
        let mut q = vec![0.0; self.joints.len()];
        let mut set = vec![false; self.joints.len()];
        for (name, v) in named {
            let j = self
                .joint_index(name)
                .ok_or_else(|| format!("the URDF has no joint `{name}`"))?;
            q[j] = *v;
            set[j] = true;
        }
        for (j, joint) in self.joints.iter().enumerate() {
            if joint.kind != JointKind::Fixed && !set[j] {
                return Err(format!(
                    "joint `{}` has no coordinate for the initial state",
                    joint.name
                ));
            }
        }
        Ok(q)
    }
}

fn finite3(v: &[f64; 3]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!("{v:?} has a non-finite entry"))
    }
}

/// `xyz` and `rpy` (R = Rz(yaw) Ry(pitch) Rx(roll)) as an isometry.
fn pose(xyz: &[f64; 3], rpy: &[f64; 3]) -> Result<Isometry3<f64>, String> {
    finite3(xyz)?;
    finite3(rpy)?;
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::from(*xyz)),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])),
    ))
}

fn inertial(i: &urdf_rs::Inertial) -> Result<Option<Inertial>, String> {
    let m = i.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(format!("mass {m}; allowed range [0, inf)"));
    }
    if m == 0.0 {
        return Ok(None);
    }
    let t = &i.inertia;
    let local = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let frame = pose(&i.origin.xyz.0, &i.origin.rpy.0)?;
    let r = frame.rotation.to_rotation_matrix().into_inner();
    let inertia = r * local * r.transpose();
    if inertia.iter().any(|v| !v.is_finite())
        || inertia.symmetric_eigenvalues().iter().any(|&e| e <= 0.0)
    {
        return Err("inertia is not positive definite".into());
    }
    Ok(Some(Inertial {
        mass: m,
        com: frame.translation.vector,
        inertia,
    }))
}

/// Three numbers separated by white space.
fn parse3(s: Option<&str>, what: &str) -> Result<[f64; 3], String> {
    let Some(s) = s else {
        return Ok([0.0; 3]);
    };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{what}=\"{s}\" is not three numbers"))?;
    <[f64; 3]>::try_from(v).map_err(|_| format!("{what}=\"{s}\" is not three numbers"))
}

/// The `<loop_joint name type="spherical"><link1 link xyz rpy/><link2 .../></loop_joint>` elements.
fn loop_joints(text: &str, links: &[Link]) -> Result<Vec<LoopJoint>, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("not XML: {e}"))?;
    let mut out = Vec::new();
    for node in doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("loop_joint"))
    {
        let name = node.attribute("name").unwrap_or("").to_string();
        let what = |m: String| format!("<loop_joint name=\"{name}\">: {m}");
        if node.attribute("type") != Some("spherical") {
            return Err(what(format!(
                "type {:?} is not supported (spherical)",
                node.attribute("type")
            )));
        }
        let mut ends = Vec::with_capacity(2);
        for tag in ["link1", "link2"] {
            let e = node
                .children()
                .find(|n| n.has_tag_name(tag))
                .ok_or_else(|| what(format!("has no <{tag}>")))?;
            let link_name = e
                .attribute("link")
                .ok_or_else(|| what(format!("<{tag}> has no link attribute")))?;
            let link = links
                .iter()
                .position(|l| l.name == link_name)
                .ok_or_else(|| what(format!("<{tag}> link `{link_name}` does not exist")))?;
            let xyz = parse3(e.attribute("xyz"), "xyz").map_err(&what)?;
            let rpy = parse3(e.attribute("rpy"), "rpy").map_err(&what)?;
            ends.push((link, pose(&xyz, &rpy).map_err(&what)?));
        }
        out.push(LoopJoint {
            name,
            link1: ends[0].0,
            frame1: ends[0].1,
            link2: ends[1].0,
            frame2: ends[1].1,
        });
    }
    Ok(out)
}
