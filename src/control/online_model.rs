//! The controller's model taken from an online estimate (`[controller] model = "online"`):
//! the platform's inertial parameters and the limb friction that an estimator hands on
//! (`CtcLaw::adopt` takes them). The model is updated in place: [`crate::robot::RobotModel`] holds the platform's mass, centre of
//! mass and inertia as plain fields (nothing else in it is derived from them), so the update is
//! three assignments and allocates nothing.

use nalgebra::{Matrix3, Vector3};

/// What an online estimate hands the controller: physically consistent by construction
/// (mass > 0, a physical inertia, friction >= 0), checked by the estimator's guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineModel {
    /// Platform mass with its payload (kg).
    pub platform_mass: f64,
    /// Centre of mass in the platform frame, relative to A0 (m).
    pub platform_com: Vector3<f64>,
    /// Inertia about the centre of mass, platform frame (kg m^2).
    pub platform_inertia: Matrix3<f64>,
    /// Per-limb Coulomb force (N) and viscous coefficient (N s/m).
    pub coulomb: [f64; 4],
    pub viscous: [f64; 4],
    /// The largest derivative gain (1/s) the sampled loop keeps its margin with on this model:
    /// the estimator's bound on how much heavier than the robot the model may be (docs/online.md,
    /// The stability margin). The law scales an axis's Kp and Kd down together to stay below it.
    pub max_kd: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ctc::CtcLaw;
    use crate::robot::dynamics::{evaluate, inverse_dynamics};
    use crate::robot::{ModelData, RobotModel, RobotParams, Variant};
    use nalgebra::Vector4;

    #[test]
    fn adopting_an_estimate_is_rebuilding_the_model_from_those_parameters() {
        let mut p = RobotParams::default();
        let mut law = CtcLaw::new(RobotModel::new(&p, Variant::Exact), None);
        p.platform.mass = 7.25;
        p.platform.com = [0.01, -0.02, 0.005];
        p.platform.inertia[0][0] *= 1.3;
        let rebuilt = RobotModel::new(&p, Variant::Exact);
        law.adopt(&OnlineModel {
            platform_mass: rebuilt.platform_mass,
            platform_com: rebuilt.platform_com,
            platform_inertia: rebuilt.platform_inertia,
            coulomb: [1.0, 2.0, 3.0, 4.0],
            viscous: [5.0; 4],
            max_kd: f64::INFINITY,
        });
        let (x, xd) = (
            Vector4::new(0.317, 0.05, -0.03, -0.2),
            Vector4::new(0.01, 0.1, -0.1, 0.05),
        );
        let xdd = Vector4::new(0.3, -1.0, 0.5, 2.0);
        let (mut a, mut b) = (ModelData::new(), ModelData::new());
        evaluate(&law.model, &mut a, &x, &xd);
        evaluate(&rebuilt, &mut b, &x, &xd);
        let ta = inverse_dynamics(&a, &xdd, &Vector4::zeros()).unwrap();
        let tb = inverse_dynamics(&b, &xdd, &Vector4::zeros()).unwrap();
        assert_eq!(ta, tb);
        let f = law.friction.unwrap();
        assert_eq!((f.coulomb, f.viscous), ([1.0, 2.0, 3.0, 4.0], [5.0; 4]));
    }
}
