//! URDF of the robot (issue 3). Placeholder until implemented.

use crate::robot::RobotParams;

pub fn urdf(_params: &RobotParams) -> String {
    String::from("<?xml version=\"1.0\"?>\n<robot name=\"upsps\"/>\n")
}
