//! The 3D side of a run for the viewers: `foxglove.FrameTransforms` (every link's pose in the
//! `base` frame) and `foxglove.SceneUpdate` (each body's shape in its own link frame,
//! frame-locked, so Foxglove moves it with the transforms).
//!
//! Link frames are those of [`crate::robot::kinematics::link_poses`] (= the URDF link frames):
//! a leg cylinder's frame sits at B_i with its z axis along the leg (its body spans
//! z in [0, length]); a piston's frame sits at its tip A_i (its body spans z in [-length, 0]);
//! the central cylinder's frame is the base origin and the central piston's and the platform's
//! frames are at A0. Shapes come from `models/robot.toml`.

use foxglove::messages::{
    Color, CylinderPrimitive, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use nalgebra::Isometry3;

use crate::robot::kinematics::LINK_NAMES;
use crate::robot::RobotParams;

/// The fixed frame every transform is expressed in (the URDF's root link).
pub const ROOT_FRAME: &str = "base";

/// A foxglove timestamp from nanoseconds since the epoch.
pub fn timestamp(stamp_ns: u64) -> Timestamp {
    Timestamp::new(
        (stamp_ns / 1_000_000_000) as u32,
        (stamp_ns % 1_000_000_000) as u32,
    )
}

/// Index of the root link in [`LINK_NAMES`].
fn root_index() -> usize {
    LINK_NAMES
        .iter()
        .position(|n| *n == ROOT_FRAME)
        .expect("LINK_NAMES holds the root link")
}

/// A reusable `/tf` message: one transform per moving link, updated in place each period so
/// that recording allocates nothing.
pub struct TfMessage {
    pub msg: FrameTransforms,
    /// For each transform, its index in [`LINK_NAMES`] (and in `link_poses`).
    links: Vec<usize>,
}

impl Default for TfMessage {
    fn default() -> Self {
        Self::new()
    }
}

impl TfMessage {
    pub fn new() -> Self {
        let root = root_index();
        let links: Vec<usize> = (0..LINK_NAMES.len()).filter(|i| *i != root).collect();
        let transforms = links
            .iter()
            .map(|&i| FrameTransform {
                timestamp: Some(timestamp(0)),
                parent_frame_id: ROOT_FRAME.into(),
                child_frame_id: LINK_NAMES[i].into(),
                translation: Some(Vector3::default()),
                rotation: Some(Quaternion {
                    w: 1.0,
                    ..Default::default()
                }),
            })
            .collect();
        Self {
            msg: FrameTransforms { transforms },
            links,
        }
    }

    /// Sets every transform from the links' world (= base) poses.
    pub fn update(&mut self, stamp_ns: u64, poses: &[Isometry3<f64>; 10]) {
        let ts = timestamp(stamp_ns);
        for (tf, &i) in self.msg.transforms.iter_mut().zip(&self.links) {
            let p = &poses[i];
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

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn at(x: f64, y: f64, z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            w: 1.0,
            ..Default::default()
        }),
    })
}

/// A cylinder along its frame's z axis, centred at height `zc`.
fn cylinder(radius: f64, length: f64, zc: f64, c: Option<Color>) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: at(0.0, 0.0, zc),
        size: Some(Vector3 {
            x: 2.0 * radius,
            y: 2.0 * radius,
            z: length,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: c,
    }
}

fn sphere(x: f64, y: f64, z: f64, diameter: f64, c: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: at(x, y, z),
        size: Some(Vector3 {
            x: diameter,
            y: diameter,
            z: diameter,
        }),
        color: c,
    }
}

/// Every body's shape in its own frame, frame-locked (the `/scene` message).
pub fn scene_update(params: &RobotParams, stamp_ns: u64) -> SceneUpdate {
    let base_grey = color(0.55, 0.57, 0.6, 1.0);
    let cylinder_c = color(0.25, 0.27, 0.3, 1.0);
    let piston_c = color(0.85, 0.86, 0.88, 1.0);
    let platform_c = color(0.2, 0.45, 0.85, 0.85);
    let joint_c = color(0.95, 0.6, 0.1, 1.0);
    let joint_d = 2.5 * params.leg_cylinder.radius;

    let base_r = params
        .legs
        .iter()
        .map(|l| l.base[0].hypot(l.base[1]))
        .fold(0.0, f64::max)
        + 0.03;
    let c = &params.central;
    let (lc, lp) = (&params.leg_cylinder, &params.leg_piston);
    let pl = &params.platform;

    let mut entities: Vec<SceneEntity> = Vec::new();
    let mut add =
        |frame: &str, cylinders: Vec<CylinderPrimitive>, spheres: Vec<SpherePrimitive>| {
            entities.push(SceneEntity {
                timestamp: Some(timestamp(stamp_ns)),
                frame_id: frame.into(),
                id: frame.into(),
                frame_locked: true,
                cylinders,
                spheres,
                ..Default::default()
            });
        };
    add(
        "base",
        vec![cylinder(base_r, 0.01, -0.005, base_grey)],
        vec![],
    );
    add(
        "central_cylinder",
        vec![cylinder(
            c.cylinder_radius,
            c.cylinder_length,
            0.5 * c.cylinder_length,
            cylinder_c,
        )],
        vec![],
    );
    add(
        "central_piston",
        vec![cylinder(
            c.piston_radius,
            c.piston_length,
            -0.5 * c.piston_length,
            piston_c,
        )],
        vec![sphere(0.0, 0.0, 0.0, joint_d, joint_c)],
    );
    add(
        "platform",
        vec![cylinder(pl.radius, pl.thickness, 0.0, platform_c)],
        params
            .legs
            .iter()
            .map(|l| {
                sphere(
                    l.platform[0],
                    l.platform[1],
                    l.platform[2],
                    joint_d,
                    joint_c,
                )
            })
            .collect(),
    );
    for i in 0..params.legs.len() {
        add(
            &format!("leg{}_cylinder", i + 1),
            vec![cylinder(lc.radius, lc.length, 0.5 * lc.length, cylinder_c)],
            vec![sphere(0.0, 0.0, 0.0, joint_d, joint_c)],
        );
        add(
            &format!("leg{}_piston", i + 1),
            vec![cylinder(lp.radius, lp.length, -0.5 * lp.length, piston_c)],
            vec![],
        );
    }
    SceneUpdate {
        deletions: vec![],
        entities,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_has_one_entity_per_link_and_tf_every_moving_link() {
        let p = RobotParams::default();
        let s = scene_update(&p, 5);
        let mut ids: Vec<_> = s.entities.iter().map(|e| e.id.as_str()).collect();
        let mut names = LINK_NAMES.to_vec();
        ids.sort();
        names.sort();
        assert_eq!(ids, names);
        assert!(s
            .entities
            .iter()
            .all(|e| e.frame_locked && e.frame_id == e.id));
        let tf = TfMessage::new();
        assert_eq!(tf.msg.transforms.len(), LINK_NAMES.len() - 1);
        assert!(tf
            .msg
            .transforms
            .iter()
            .all(|t| t.parent_frame_id == ROOT_FRAME && t.child_frame_id != ROOT_FRAME));
    }
}
