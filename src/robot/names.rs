//! The one home of the robot's names: generalised coordinates, actuated limbs and URDF links.
//! Messages, MCAP channels, tables and the generated models all read them from here.

/// The generalised coordinates x = (z, phi_x, phi_y, phi_z), in order.
pub const AXIS_NAMES: [&str; 4] = ["z", "phi_x", "phi_y", "phi_z"];

/// The actuated limbs as joints (`/joint_states`, limb-force fields): q0 .. q3.
pub const JOINT_NAMES: [&str; 4] = ["central", "leg1", "leg2", "leg3"];

/// The actuated limbs as error messages name them.
pub const LIMB_NAMES: [&str; 4] = ["central limb q0", "leg 1 q1", "leg 2 q2", "leg 3 q3"];

/// The links whose poses [`crate::robot::kinematics::link_poses`] returns, in order; these are
/// the URDF link names.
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
    "base",
];
