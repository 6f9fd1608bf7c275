//! The twin meets data: measured runs in, the robot's inertial and friction parameters out
//! (identification), and the model's forces along a recorded run (replay).
