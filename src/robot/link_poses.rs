//! World poses of the URDF's link frames at the evaluated state: the bodies ([`link_poses`], in
//! the order of [`LINK_NAMES`](super::names::LINK_NAMES)) and the massless links between them
//! ([`intermediate_link_poses`]), for recordings and the transform tree.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::model::{ModelData, RobotModel};

/// U-joint angles (alpha, beta) of each leg at the given leg directions (docs/model.md,
/// Universal joints):
/// beta = asin(w . u1), alpha = atan2(-w . v, w . e_z), v = e_z x u1.
pub fn u_joint_angles(model: &RobotModel, data: &ModelData) -> [(f64, f64); 3] {
    std::array::from_fn(|i| {
        let u = model.u1[i];
        let v = Vector3::z().cross(&u);
        let w = data.legs[i].w;
        let beta = w.dot(&u).clamp(-1.0, 1.0).asin();
        let alpha = (-w.dot(&v)).atan2(w.dot(&Vector3::z()));
        (alpha, beta)
    })
}

/// World poses of every link frame (names in [`LINK_NAMES`](super::names::LINK_NAMES)) at pose x, after
/// [`super::kinematics::update_kinematics`]. Each frame is the URDF link frame: leg cylinder frames sit at B_i with
/// orientation R_leg = Rot(u1, alpha) Rot(v, beta) R0, pistons at A_i with the same orientation,
/// the platform at A0, the central piston at A0, the central cylinder and base at the origin.
pub fn link_poses(model: &RobotModel, data: &ModelData) -> [Isometry3<f64>; 10] {
    // Shepperd's method (from_rotation_matrix), not the iterative from_matrix: cheap enough to
    // run every recorded period.
    let iso = |p: Vector3<f64>, r: Matrix3<f64>| {
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    };
    let p = Vector3::new(0.0, 0.0, data.x[0]);
    let angles = u_joint_angles(model, data);
    let mut out = [Isometry3::identity(); 10];
    out[1] = iso(p, Matrix3::identity());
    out[2] = iso(p, data.rot);
    for i in 0..3 {
        let u = model.u1[i];
        let v = Vector3::z().cross(&u);
        let r0 = Matrix3::from_columns(&[u, v, Vector3::z()]);
        let (alpha, beta) = angles[i];
        let r1 = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(u), alpha).into_inner();
        let r2 = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(v), beta).into_inner();
        let r_leg = r1 * r2 * r0;
        out[3 + 2 * i] = iso(model.b[i], r_leg);
        out[4 + 2 * i] = iso(model.b[i] + data.legs[i].l, r_leg);
    }
    out
}

/// World poses of the URDF's massless intermediate links (names in [`INTERMEDIATE_LINK_NAMES`](super::names::INTERMEDIATE_LINK_NAMES))
/// from the body poses of [`link_poses`] (or a plant's), so that every URDF link has a frame:
///
/// - `central_s_link1`, `central_s_link2`: at the central piston's frame origin, rotated by
///   Rz(phi_z), then Rz(phi_z) Ry(phi_y), where R_piston^T R_platform = Rz Ry Rx (Eq. 1). The
///   platform is then Rx(phi_x) from `central_s_link2`, as the URDF's revolutes about z, y, x chain.
/// - `leg{i}_u_cross`: at the leg cylinder's frame origin (B_i), oriented Rot(u1, alpha) R0 =
///   R_leg Ry(-beta) with beta = asin(w . u1), w the cylinder's z axis: the cylinder is then
///   Ry(beta) from the cross, the URDF's second U-joint revolute.
///
/// Allocation-free; cheap enough to run every recorded period.
pub fn intermediate_link_poses(
    model: &RobotModel,
    links: &[Isometry3<f64>; 10],
) -> [Isometry3<f64>; 5] {
    let piston = &links[1];
    let r = (piston.rotation.inverse() * links[2].rotation).to_rotation_matrix();
    let r = r.matrix();
    let phi_z = r[(1, 0)].atan2(r[(0, 0)]);
    let phi_y = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    let s1 = piston * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi_z);
    let s2 = s1 * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi_y);
    let mut out = [
        s1,
        s2,
        Isometry3::identity(),
        Isometry3::identity(),
        Isometry3::identity(),
    ];
    for i in 0..3 {
        let cyl = &links[3 + 2 * i];
        let w = cyl.rotation * Vector3::z();
        let beta = w.dot(&model.u1[i]).clamp(-1.0, 1.0).asin();
        out[2 + i] = cyl * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -beta);
    }
    out
}
