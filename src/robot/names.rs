//! The one home of the robot's names: generalised coordinates, actuated limbs and URDF links.
//! Messages, MCAP channels, tables and the generated models all read them from here.

/// The generalised coordinates x = (z, phi_x, phi_y, phi_z), in order.
pub const AXIS_NAMES: [&str; 4] = ["z", "phi_x", "phi_y", "phi_z"];

/// The actuated limbs as joints (`/joint_states`, limb-force fields): q0 .. q3.
pub const JOINT_NAMES: [&str; 4] = ["central", "leg1", "leg2", "leg3"];

/// The actuated limbs as error messages name them.
pub const LIMB_NAMES: [&str; 4] = ["central limb q0", "leg 1 q1", "leg 2 q2", "leg 3 q3"];

/// The URDF's root link: the fixed frame of the transform tree.
pub const ROOT_LINK: &str = "base";

/// The links whose poses [`crate::robot::link_poses::link_poses`] returns, in order; these are
/// the URDF link names of the bodies.
pub const LINK_NAMES: [&str; 10] = [
    "central_cylinder",
    "central_piston",
    "platform",
    "leg1_cylinder",
    "leg1_piston",
    "leg2_cylinder",
    "leg2_piston",
    "leg3_cylinder",
    "leg3_piston",
    ROOT_LINK,
];

/// The URDF's massless intermediate links, in the order of
/// [`crate::robot::link_poses::intermediate_link_poses`]: the two links between the revolutes of
/// the central S joint (about z, then y, then x) and the cross of each leg's U joint.
pub const INTERMEDIATE_LINK_NAMES: [&str; 5] = [
    "central_s_link1",
    "central_s_link2",
    "leg1_u_cross",
    "leg2_u_cross",
    "leg3_u_cross",
];
