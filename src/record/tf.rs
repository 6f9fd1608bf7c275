//! The `/tf` transform tree, as ROS's robot_state_publisher publishes it: one
//! `foxglove.FrameTransform` per URDF joint, parent_frame_id = the joint's parent link,
//! child_frame_id = its child link, transform = the child's pose in the parent's frame at the
//! current state. Every link of the URDF has a frame and exactly one parent; the root (`base`)
//! has none. A viewer that draws the URDF from the transform tree (Rerun) or frame-locks shapes
//! in link frames (Foxglove's 3D panel, `/scene`) finds every frame it needs.
//!
//! The tree is read from the URDF text itself (the one published on `/robot_description`) by the
//! project's URDF reader ([`crate::export::urdf_model`]), so the two cannot disagree. The links' world poses come from the plant
//! ([`crate::robot::link_poses::link_poses`] for the bodies) and
//! [`crate::robot::link_poses::intermediate_link_poses`] (the massless links of the S and U
//! joints); each transform is parent^-1 * child. The loop-closing `<loop_joint>`s are not part
//! of the tree (robot_state_publisher ignores them too).

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use nalgebra::Isometry3;

use crate::export::urdf_model::{UrdfError, UrdfModel};
use crate::robot::link_poses::intermediate_link_poses;
use crate::robot::names::{INTERMEDIATE_LINK_NAMES, LINK_NAMES, ROOT_LINK};
use crate::robot::{RobotModel, RobotParams, Variant};

/// Number of link frames with a pose: the bodies, then the intermediate links.
const POSES: usize = LINK_NAMES.len() + INTERMEDIATE_LINK_NAMES.len();

/// A foxglove timestamp from nanoseconds since the epoch.
pub fn timestamp(stamp_ns: u64) -> Timestamp {
    Timestamp::new(
        (stamp_ns / 1_000_000_000) as u32,
        (stamp_ns % 1_000_000_000) as u32,
    )
}

/// Index of a link in the pose table (bodies in [`LINK_NAMES`] order, then
/// [`INTERMEDIATE_LINK_NAMES`]).
fn pose_index(link: &str) -> Option<usize> {
    LINK_NAMES
        .iter()
        .chain(INTERMEDIATE_LINK_NAMES.iter())
        .position(|n| *n == link)
}

/// A URDF whose tree the recorder cannot publish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    #[error("the URDF's tree must have the root `{expected}`, it has `{found}`")]
    Root {
        expected: &'static str,
        found: String,
    },
    #[error("URDF link `{link}` has no pose in the twin")]
    NoPose { link: String },
}

/// A reusable `/tf` message over the URDF tree, updated in place each period so that recording
/// allocates nothing.
pub struct TfTree {
    pub msg: FrameTransforms,
    /// For each transform (URDF joint): the pose-table indices of its parent and child.
    edges: Vec<(usize, usize)>,
    model: RobotModel,
    /// World poses of every link frame, bodies then intermediate links.
    world: [Isometry3<f64>; POSES],
}

impl TfTree {
    /// The tree of `urdf` (the file published with the run) for the robot `params`. Errors when
    /// the URDF is not a tree rooted at `base` or names a link without a pose.
    pub fn new(urdf: &str, params: &RobotParams) -> Result<Self, TfError> {
        let tree = UrdfModel::parse(urdf, "the URDF")?;
        let root = &tree.links[tree.root].name;
        if root != ROOT_LINK {
            return Err(TfError::Root {
                expected: ROOT_LINK,
                found: root.clone(),
            });
        }
        let mut edges = Vec::with_capacity(tree.joints.len());
        let mut transforms = Vec::with_capacity(tree.joints.len());
        for j in &tree.joints {
            let (parent, child) = (&tree.links[j.parent].name, &tree.links[j.child].name);
            let index = |l: &str| {
                pose_index(l).ok_or_else(|| TfError::NoPose {
                    link: l.to_string(),
                })
            };
            edges.push((index(parent)?, index(child)?));
            transforms.push(FrameTransform {
                timestamp: Some(timestamp(0)),
                parent_frame_id: parent.clone(),
                child_frame_id: child.clone(),
                translation: Some(Vector3::default()),
                rotation: Some(Quaternion {
                    w: 1.0,
                    ..Default::default()
                }),
            });
        }
        Ok(Self {
            msg: FrameTransforms { transforms },
            edges,
            model: RobotModel::new(params, Variant::Exact),
            world: [Isometry3::identity(); POSES],
        })
    }

    /// Sets every transform from the bodies' world (= base) poses.
    pub fn update(&mut self, stamp_ns: u64, poses: &[Isometry3<f64>; 10]) {
        let n = poses.len();
        self.world[..n].copy_from_slice(poses);
        self.world[n..].copy_from_slice(&intermediate_link_poses(&self.model, poses));
        let ts = timestamp(stamp_ns);
        for (tf, &(parent, child)) in self.msg.transforms.iter_mut().zip(&self.edges) {
            let p = self.world[parent].inv_mul(&self.world[child]);
            let t = p.translation.vector;
            let q = p.rotation.quaternion();
            tf.timestamp = Some(ts);
            tf.translation = Some(Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            });
            tf.rotation = Some(Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generated_urdf_is_a_tree_over_every_link_with_a_pose() {
        let p = RobotParams::default();
        let urdf = crate::export::urdf::urdf(&p);
        let tf = TfTree::new(&urdf, &p).unwrap();
        // Every link but the root is a child exactly once; every pose-table link is in the URDF.
        let t = &tf.msg.transforms;
        assert_eq!(t.len(), POSES - 1);
        for name in LINK_NAMES.iter().chain(INTERMEDIATE_LINK_NAMES.iter()) {
            let n = t.iter().filter(|e| e.child_frame_id == *name).count();
            assert_eq!(n, usize::from(*name != ROOT_LINK), "{name}");
        }
    }

    #[test]
    fn a_urdf_that_is_not_a_tree_is_refused() {
        let two_parents = r#"<robot name="r"><link name="base"/><link name="a"/><link name="b"/>
            <joint name="j1" type="fixed"><parent link="base"/><child link="a"/></joint>
            <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
        let p = RobotParams::default();
        let err = TfTree::new(two_parents, &p).err().unwrap().to_string();
        assert!(err.contains("already has the parent joint `j1`"), "{err}");
        let two_roots = r#"<robot name="r"><link name="base"/><link name="a"/></robot>"#;
        let err = TfTree::new(two_roots, &p).err().unwrap().to_string();
        assert!(err.contains("one root"), "{err}");
        let other_root = r#"<robot name="r"><link name="world"/><link name="base"/>
            <joint name="j" type="fixed"><parent link="world"/><child link="base"/></joint></robot>"#;
        let err = TfTree::new(other_root, &p).err().unwrap();
        assert!(
            matches!(&err, TfError::Root { found, .. } if found == "world"),
            "{err}"
        );
        assert!(err.to_string().contains("root `base`"), "{err}");
        let unknown = r#"<robot name="r"><link name="base"/><link name="wheel"/>
            <joint name="j" type="fixed"><parent link="base"/><child link="wheel"/></joint></robot>"#;
        let err = TfTree::new(unknown, &RobotParams::default()).err().unwrap();
        assert_eq!(
            err,
            TfError::NoPose {
                link: "wheel".into()
            }
        );
        assert!(err.to_string().contains("`wheel` has no pose"), "{err}");
    }
}
