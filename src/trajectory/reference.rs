//! What a trajectory of any kind gives the loop at one instant.

use nalgebra::Vector4;

/// Desired position, velocity and acceleration at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub x: Vector4<f64>,
    pub xd: Vector4<f64>,
    pub xdd: Vector4<f64>,
}
