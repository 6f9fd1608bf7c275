//! The generated URDF: a valid tree, the inertials of robot.toml, and forward kinematics that
//! puts every link where the analytic model does.

use nalgebra::{Isometry3, Point3, Vector3, Vector4};
use upsps_twin::export::urdf::{home_pose, joint_positions, urdf, PRISMATIC};
use upsps_twin::export::urdf_model::{JointKind, UrdfModel};
use upsps_twin::plant::imperfections::Mismatch;
use upsps_twin::robot::kinematics::update_kinematics;
use upsps_twin::robot::link_poses::link_poses;
use upsps_twin::robot::names::LINK_NAMES;
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};
use upsps_twin::trajectory::Septic;

fn params_with_payload() -> RobotParams {
    Mismatch {
        payload_mass: 0.7,
        payload_position: [0.03, -0.02, 0.01],
        leg_com_offset: 0.01,
        ..Default::default()
    }
    .apply(&RobotParams::default())
}

/// The tree checked with urdf-rs directly (independently of the plant's reader).
#[test]
fn urdf_is_a_tree_rooted_at_base_with_every_stable_link() {
    let text = urdf(&RobotParams::default());
    let robot = urdf_rs::read_from_string(&text).expect("urdf-rs reads the URDF");
    let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    for name in LINK_NAMES {
        assert!(names.contains(&name), "link {name} missing");
    }
    let mut parents = vec![0usize; robot.links.len()];
    for j in &robot.joints {
        let c = names.iter().position(|n| *n == j.child.link).unwrap();
        assert!(names.contains(&j.parent.link.as_str()), "{}", j.parent.link);
        parents[c] += 1;
    }
    let roots: Vec<&str> = (0..names.len())
        .filter(|&i| parents[i] == 0)
        .map(|i| names[i])
        .collect();
    assert_eq!(roots, ["base"], "exactly one root");
    assert!(parents.iter().all(|&p| p <= 1), "every link has one parent");
    assert_eq!(robot.joints.len(), robot.links.len() - 1);

    // The plant's reader agrees and finds the three spherical loop joints.
    let m = UrdfModel::parse(&text, "generated").unwrap();
    assert_eq!(m.links[m.root].name, "base");
    assert_eq!(m.loops.len(), 3);
    for (i, lj) in m.loops.iter().enumerate() {
        assert_eq!(m.links[lj.link1].name, format!("leg{}_piston", i + 1));
        assert_eq!(m.links[lj.link2].name, "platform");
    }
    // A cycle in the tree, or a second root, is refused with a message naming it.
    let twice = text.replacen(
        "<child link=\"central_cylinder\"/>",
        "<child link=\"platform\"/>",
        1,
    );
    let e = UrdfModel::parse(&twice, "bad.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.urdf") && e.contains("platform"), "{e}");
}

#[test]
fn inertials_equal_robot_toml() {
    for p in [RobotParams::default(), params_with_payload()] {
        let m = UrdfModel::parse(&urdf(&p), "generated").unwrap();
        let inertial = |name: &str| m.links[m.link_index(name).unwrap()].inertial.unwrap();
        let pl = inertial("platform");
        assert_eq!(pl.mass, p.platform.mass);
        assert_eq!(pl.com, Vector3::from(p.platform.com));
        assert_eq!(pl.inertia, p.platform_inertia());
        let cp = inertial("central_piston");
        assert_eq!(cp.mass, p.central.piston_mass);
        assert_eq!(cp.com, Vector3::new(0.0, 0.0, -p.central.piston_com_offset));
        assert_eq!(cp.inertia[(0, 0)], p.central.piston_inertia_transverse);
        assert_eq!(cp.inertia[(2, 2)], p.central.piston_inertia_axial);
        assert_eq!(inertial("central_cylinder").mass, p.central.cylinder_mass);
        for i in 1..=3 {
            let c = inertial(&format!("leg{i}_cylinder"));
            let s = inertial(&format!("leg{i}_piston"));
            assert_eq!(c.mass, p.leg_cylinder.mass);
            assert_eq!(c.com, Vector3::new(0.0, 0.0, p.leg_cylinder.com_offset));
            assert_eq!(c.inertia[(1, 1)], p.leg_cylinder.inertia_transverse);
            assert_eq!(c.inertia[(2, 2)], p.leg_cylinder.inertia_axial);
            assert_eq!(s.mass, p.leg_piston.mass);
            assert_eq!(s.com, Vector3::new(0.0, 0.0, -p.leg_piston.com_offset));
            assert_eq!(s.inertia[(0, 0)], p.leg_piston.inertia_transverse);
            assert_eq!(s.inertia[(2, 2)], p.leg_piston.inertia_axial);
        }
        // Intermediate links are massless; the total moving mass is the model's.
        let model = RobotModel::new(&p, Variant::Exact);
        let total: f64 = m
            .links
            .iter()
            .filter(|l| l.name != "central_cylinder")
            .filter_map(|l| l.inertial.map(|n| n.mass))
            .sum();
        assert!((total - model.moving_mass()).abs() < 1e-12);
    }
}

#[test]
fn stroke_limits_are_the_strokes_of_robot_toml() {
    let p = RobotParams::default();
    let m = UrdfModel::parse(&urdf(&p), "generated").unwrap();
    let strokes = [
        p.central.stroke,
        p.legs[0].stroke,
        p.legs[1].stroke,
        p.legs[2].stroke,
    ];
    for (name, stroke) in PRISMATIC.iter().zip(strokes) {
        let j = &m.joints[m.joint_index(name).unwrap()];
        assert_eq!(j.kind, JointKind::Prismatic);
        let offset = j.origin.translation.vector.dot(&j.axis_in_parent());
        let [lo, hi] = j.limits.unwrap();
        assert!((offset + lo - stroke[0]).abs() < 1e-15, "{name}");
        assert!((offset + hi - stroke[1]).abs() < 1e-15, "{name}");
    }
}

fn max_pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.inverse() * b.rotation).angle();
    dp.max(dr)
}

/// At each pose: URDF forward kinematics at the analytic joint coordinates gives the analytic
/// link poses, and every loop closes (piston tip on its platform point).
fn check_fk_at(params: &RobotParams, x: &Vector4<f64>) -> f64 {
    let model = RobotModel::new(params, Variant::Exact);
    let mut data = ModelData::new();
    update_kinematics(&model, &mut data, x, &Vector4::zeros());
    let expected = link_poses(&model, &data);
    let m = UrdfModel::parse(&urdf(params), "generated").unwrap();
    let q = m.coordinates(&joint_positions(&model, &data)).unwrap();
    let poses = m.forward_kinematics(&q);
    let mut worst = 0.0f64;
    for (k, name) in LINK_NAMES.iter().enumerate() {
        let got = poses[m.link_index(name).unwrap()];
        let e = max_pose_error(&got, &expected[k]);
        assert!(e < 1e-12, "link {name} at x = {x:?}: error {e:e}");
        worst = worst.max(e);
    }
    for lj in &m.loops {
        let e = (poses[lj.link1] * Point3::from(lj.frame1.translation.vector)
            - poses[lj.link2] * Point3::from(lj.frame2.translation.vector))
        .norm();
        assert!(e < 1e-12, "loop {} at x = {x:?}: {e:e}", lj.name);
    }
    worst
}

#[test]
fn forward_kinematics_matches_the_analytic_link_poses() {
    let p = RobotParams::default();
    // The zero configuration is the assembled home pose.
    let m = UrdfModel::parse(&urdf(&p), "generated").unwrap();
    let zero = m.forward_kinematics(&vec![0.0; m.joints.len()]);
    let model = RobotModel::new(&p, Variant::Exact);
    let mut data = ModelData::new();
    update_kinematics(&model, &mut data, &home_pose(), &Vector4::zeros());
    let home = link_poses(&model, &data);
    for (k, name) in LINK_NAMES.iter().enumerate() {
        let e = max_pose_error(&zero[m.link_index(name).unwrap()], &home[k]);
        assert!(e < 1e-12, "zero configuration, link {name}: {e:e}");
    }
    // Along the paper trajectory and at off-trajectory poses, also with other parameters.
    let tr = Septic::paper();
    let mut worst = 0.0f64;
    for k in 0..=10 {
        worst = worst.max(check_fk_at(&p, &tr.eval(k as f64).x));
    }
    let d = std::f64::consts::PI / 180.0;
    for x in [
        Vector4::new(0.30, 5.0 * d, -8.0 * d, -20.0 * d),
        Vector4::new(0.34, -12.0 * d, 6.0 * d, 15.0 * d),
    ] {
        worst = worst.max(check_fk_at(&p, &x));
        worst = worst.max(check_fk_at(&params_with_payload(), &x));
    }
    eprintln!("URDF forward kinematics vs analytic link poses: max error {worst:.2e} (m, rad)");
}
