//! The bodies for Foxglove's 3D panel: `foxglove.SceneUpdate`, each body's shape in its own link
//! frame, frame-locked, so Foxglove moves it with the transform tree of `/tf` ([`super::tf`]).
//!
//! Link frames are those of [`crate::robot::link_poses::link_poses`] (= the URDF link frames):
//! a leg cylinder's frame sits at B_i with its z axis along the leg (its body spans
//! z in [0, length]); a piston's frame sits at its tip A_i (its body spans z in [-length, 0]);
//! the central cylinder's frame is the base origin and the central piston's and the platform's
//! frames are at A0. Shapes come from `models/robot.toml`.

use foxglove::messages::{
    Color, CylinderPrimitive, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Vector3,
};

use super::tf::timestamp;
use crate::robot::names::LINK_NAMES;
use crate::robot::RobotParams;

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
    // LINK_NAMES: central cylinder, central piston, platform, (cylinder, piston) x 3, base.
    add(
        LINK_NAMES[9],
        vec![cylinder(base_r, 0.01, -0.005, base_grey)],
        vec![],
    );
    add(
        LINK_NAMES[0],
        vec![cylinder(
            c.cylinder_radius,
            c.cylinder_length,
            0.5 * c.cylinder_length,
            cylinder_c,
        )],
        vec![],
    );
    add(
        LINK_NAMES[1],
        vec![cylinder(
            c.piston_radius,
            c.piston_length,
            -0.5 * c.piston_length,
            piston_c,
        )],
        vec![sphere(0.0, 0.0, 0.0, joint_d, joint_c)],
    );
    add(
        LINK_NAMES[2],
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
            LINK_NAMES[3 + 2 * i],
            vec![cylinder(lc.radius, lc.length, 0.5 * lc.length, cylinder_c)],
            vec![sphere(0.0, 0.0, 0.0, joint_d, joint_c)],
        );
        add(
            LINK_NAMES[4 + 2 * i],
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
    fn scene_has_one_entity_per_body_in_its_own_frame() {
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
            .all(|e| e.frame_locked && e.frame_id == e.id && !e.cylinders.is_empty()));
    }
}
