//! MJCF of the robot (issue 4). Placeholder until implemented.

use crate::robot::RobotParams;

pub fn mjcf(_params: &RobotParams) -> String {
    String::from("<mujoco model=\"upsps\"/>\n")
}
