//! The URDF read back (the rapier plant builds from it; the recorder's `/tf` follows its tree): links with their inertials, the joint tree, and the
//! loop-closing joints. `urdf-rs` reads the standard elements (it drops unknown ones), and
//! `roxmltree` reads the `<loop_joint>` elements of the Isaac Sim form. Everything is f64 and
//! in nalgebra types; nothing here knows about rapier, so the forward kinematics is testable on
//! its own (tests/urdf.rs).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

/// A URDF that cannot be used; the message names the file and the element at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {fault}")]
pub struct UrdfError {
    pub origin: String,
    pub fault: UrdfFault,
}

/// What is wrong with a URDF, naming the element at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfFault {
    /// `urdf-rs` cannot read it (its message).
    #[error("not a URDF: {reason}")]
    NotUrdf { reason: String },
    /// `roxmltree` cannot read it (its message).
    #[error("not XML: {reason}")]
    NotXml { reason: String },
    #[error("link `{link}` is defined twice")]
    DuplicateLink { link: String },
    #[error("link `{link}` <inertial>: {fault}")]
    Inertial { link: String, fault: InertialFault },
    #[error("joint `{joint}`: {fault}")]
    Joint { joint: String, fault: JointFault },
    #[error("a URDF tree has exactly one root link; found {}: {roots:?}", roots.len())]
    Roots { roots: Vec<String> },
    #[error("the joints do not form a tree rooted at the root link")]
    NotATree,
    #[error("<loop_joint name=\"{name}\">: {fault}")]
    LoopJoint { name: String, fault: LoopJointFault },
    #[error("the URDF has no joint `{joint}`")]
    NoSuchJoint { joint: String },
    #[error("joint `{joint}` has no coordinate for the initial state")]
    NoCoordinate { joint: String },
}

/// Three numbers of an `xyz` or `rpy` that are not all finite.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{values:?} has a non-finite entry")]
pub struct NonFinite {
    pub values: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InertialFault {
    #[error("mass {mass}; allowed range [0, inf)")]
    Mass { mass: f64 },
    #[error(transparent)]
    Origin(#[from] NonFinite),
    #[error("inertia is not positive definite")]
    NotPositiveDefinite,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointFault {
    #[error("type {kind} is not supported (fixed, revolute, continuous, prismatic)")]
    UnsupportedType { kind: String },
    #[error("parent link `{link}` does not exist")]
    NoParent { link: String },
    #[error("child link `{link}` does not exist")]
    NoChild { link: String },
    #[error("link `{link}` already has the parent joint `{joint}`; a URDF is a tree (declare loops as <loop_joint>)")]
    SecondParent { link: String, joint: String },
    #[error("axis {axis:?} is not a non-zero vector")]
    Axis { axis: [f64; 3] },
    #[error("limit lower {lower} > upper {upper}")]
    Limits { lower: f64, upper: f64 },
    #[error("<origin> {0}")]
    Origin(#[from] NonFinite),
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoopJointFault {
    #[error("type {kind:?} is not supported (spherical)")]
    UnsupportedType { kind: Option<String> },
    #[error("has no <{tag}>")]
    NoEnd { tag: &'static str },
    #[error("<{tag}> has no link attribute")]
    NoLinkAttribute { tag: &'static str },
    #[error("<{tag}> link `{link}` does not exist")]
    NoSuchLink { tag: &'static str, link: String },
    #[error("{attribute}=\"{text}\" is not three numbers")]
    NotThreeNumbers {
        attribute: &'static str,
        text: String,
    },
    #[error(transparent)]
    Pose(#[from] NonFinite),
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
        let err = |fault| UrdfError {
            origin: origin.to_string(),
            fault,
        };
        let robot = urdf_rs::read_from_string(text).map_err(|e| {
            err(UrdfFault::NotUrdf {
                reason: e.to_string(),
            })
        })?;
        let mut links = read_links(&robot).map_err(err)?;
        let mut joints = Vec::with_capacity(robot.joints.len());
        for (k, j) in robot.joints.iter().enumerate() {
            let joint = read_joint(j, &robot, &links).map_err(|fault| {
                err(UrdfFault::Joint {
                    joint: j.name.clone(),
                    fault,
                })
            })?;
            links[joint.parent].child_joints.push(k);
            links[joint.child].parent_joint = Some(k);
            joints.push(joint);
        }
        let (root, order) = tree_order(&links, &joints).map_err(err)?;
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
    pub fn coordinates(&self, named: &[(&str, f64)]) -> Result<Vec<f64>, UrdfFault> {
        let mut q = vec![0.0; self.joints.len()];
        let mut set = vec![false; self.joints.len()];
        for (name, v) in named {
            let j = self
                .joint_index(name)
                .ok_or_else(|| UrdfFault::NoSuchJoint {
                    joint: name.to_string(),
                })?;
            q[j] = *v;
            set[j] = true;
        }
        for (j, joint) in self.joints.iter().enumerate() {
            if joint.kind != JointKind::Fixed && !set[j] {
                return Err(UrdfFault::NoCoordinate {
                    joint: joint.name.clone(),
                });
            }
        }
        Ok(q)
    }
}

/// The links, unconnected yet, each once.
fn read_links(robot: &urdf_rs::Robot) -> Result<Vec<Link>, UrdfFault> {
    let mut links = Vec::with_capacity(robot.links.len());
    for l in &robot.links {
        if links.iter().any(|k: &Link| k.name == l.name) {
            return Err(UrdfFault::DuplicateLink {
                link: l.name.clone(),
            });
        }
        links.push(Link {
            name: l.name.clone(),
            inertial: inertial(&l.inertial).map_err(|fault| UrdfFault::Inertial {
                link: l.name.clone(),
                fault,
            })?,
            parent_joint: None,
            child_joints: Vec::new(),
        });
    }
    Ok(links)
}

/// One `<joint>`, its links found among `links` (which record the parents given so far).
fn read_joint(
    j: &urdf_rs::Joint,
    robot: &urdf_rs::Robot,
    links: &[Link],
) -> Result<Joint, JointFault> {
    let find = |name: &str| links.iter().position(|l| l.name == name);
    let kind = match j.joint_type {
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(JointFault::UnsupportedType {
                kind: format!("{other:?}"),
            })
        }
    };
    let parent = find(&j.parent.link).ok_or_else(|| JointFault::NoParent {
        link: j.parent.link.clone(),
    })?;
    let child = find(&j.child.link).ok_or_else(|| JointFault::NoChild {
        link: j.child.link.clone(),
    })?;
    if let Some(p) = links[child].parent_joint {
        return Err(JointFault::SecondParent {
            link: j.child.link.clone(),
            joint: robot.joints[p].name.clone(),
        });
    }
    let axis = Vector3::from(j.axis.xyz.0);
    if !(axis.iter().all(|v| v.is_finite()) && axis.norm() > 1e-12) {
        return Err(JointFault::Axis { axis: j.axis.xyz.0 });
    }
    let limits = match kind {
        JointKind::Fixed => None,
        _ if j.joint_type == urdf_rs::JointType::Continuous => None,
        _ => {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(JointFault::Limits {
                    lower: lo,
                    upper: hi,
                });
            }
            Some([lo, hi])
        }
    };
    Ok(Joint {
        name: j.name.clone(),
        kind,
        parent,
        child,
        origin: pose(&j.origin.xyz.0, &j.origin.rpy.0)?,
        axis: Unit::new_normalize(axis),
        limits,
    })
}

/// The one root link, and the joints ordered parents before children.
fn tree_order(links: &[Link], joints: &[Joint]) -> Result<(usize, Vec<usize>), UrdfFault> {
    let roots: Vec<usize> = (0..links.len())
        .filter(|&i| links[i].parent_joint.is_none())
        .collect();
    if roots.len() != 1 {
        return Err(UrdfFault::Roots {
            roots: roots.iter().map(|&i| links[i].name.clone()).collect(),
        });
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
        return Err(UrdfFault::NotATree);
    }
    Ok((root, order))
}

fn finite3(v: &[f64; 3]) -> Result<(), NonFinite> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(NonFinite { values: *v })
    }
}

/// `xyz` and `rpy` (R = Rz(yaw) Ry(pitch) Rx(roll)) as an isometry.
fn pose(xyz: &[f64; 3], rpy: &[f64; 3]) -> Result<Isometry3<f64>, NonFinite> {
    finite3(xyz)?;
    finite3(rpy)?;
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::from(*xyz)),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])),
    ))
}

fn inertial(i: &urdf_rs::Inertial) -> Result<Option<Inertial>, InertialFault> {
    let m = i.mass.value;
    if !(m.is_finite() && m >= 0.0) {
        return Err(InertialFault::Mass { mass: m });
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
        return Err(InertialFault::NotPositiveDefinite);
    }
    Ok(Some(Inertial {
        mass: m,
        com: frame.translation.vector,
        inertia,
    }))
}

/// Three numbers separated by white space.
fn parse3(s: Option<&str>, attribute: &'static str) -> Result<[f64; 3], LoopJointFault> {
    let Some(s) = s else {
        return Ok([0.0; 3]);
    };
    let bad = || LoopJointFault::NotThreeNumbers {
        attribute,
        text: s.to_string(),
    };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    <[f64; 3]>::try_from(v).map_err(|_| bad())
}

/// The `<loop_joint name type="spherical"><link1 link xyz rpy/><link2 .../></loop_joint>` elements.
fn loop_joints(text: &str, links: &[Link]) -> Result<Vec<LoopJoint>, UrdfFault> {
    let doc = roxmltree::Document::parse(text).map_err(|e| UrdfFault::NotXml {
        reason: e.to_string(),
    })?;
    let mut out = Vec::new();
    for node in doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("loop_joint"))
    {
        let name = node.attribute("name").unwrap_or("").to_string();
        let ends = loop_ends(node, links).map_err(|fault| UrdfFault::LoopJoint {
            name: name.clone(),
            fault,
        })?;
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

/// A `<loop_joint>`'s two ends: link index and frame.
fn loop_ends(
    node: roxmltree::Node,
    links: &[Link],
) -> Result<[(usize, Isometry3<f64>); 2], LoopJointFault> {
    if node.attribute("type") != Some("spherical") {
        return Err(LoopJointFault::UnsupportedType {
            kind: node.attribute("type").map(str::to_string),
        });
    }
    let end = |tag: &'static str| -> Result<(usize, Isometry3<f64>), LoopJointFault> {
        let e = node
            .children()
            .find(|n| n.has_tag_name(tag))
            .ok_or(LoopJointFault::NoEnd { tag })?;
        let link_name = e
            .attribute("link")
            .ok_or(LoopJointFault::NoLinkAttribute { tag })?;
        let link = links
            .iter()
            .position(|l| l.name == link_name)
            .ok_or_else(|| LoopJointFault::NoSuchLink {
                tag,
                link: link_name.to_string(),
            })?;
        let xyz = parse3(e.attribute("xyz"), "xyz")?;
        let rpy = parse3(e.attribute("rpy"), "rpy")?;
        Ok((link, pose(&xyz, &rpy)?))
    };
    Ok([end("link1")?, end("link2")?])
}
