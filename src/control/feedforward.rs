//! Open-loop feedforward: the actuator forces of the analytic inverse dynamics along the
//! reference, with no feedback (Eq. 43 with Kp = Kd = 0 and the model evaluated at x_d, x_dot_d):
//! J(x_d)^T tau = M(x_d) x_dd_d + C(x_d, x_dot_d) + G(x_d).
//!
//! It ignores the measured state, so every plant driven by it receives the same force history:
//! the forward-agreement check (docs/model.md, Checks) replays those forces in MuJoCo and rapier.

use nalgebra::Vector4;

use super::{ControlOutput, Controller};
use crate::robot::checks::check_pose;
use crate::robot::dynamics::{evaluate, inverse_dynamics};
use crate::robot::ModelError;
use crate::robot::{ModelData, RobotModel, State};
use crate::trajectory::Reference;

pub struct Feedforward {
    pub model: RobotModel,
    data: ModelData,
}

impl Feedforward {
    pub fn new(model: RobotModel) -> Self {
        Self {
            model,
            data: ModelData::new(),
        }
    }
}

impl Controller for Feedforward {
    fn name(&self) -> &'static str {
        "feedforward"
    }

    fn compute(
        &mut self,
        _t: f64,
        reference: &Reference,
        _measured: &State,
    ) -> Result<ControlOutput, ModelError> {
        evaluate(&self.model, &mut self.data, &reference.x, &reference.xd);
        let cond = check_pose(&self.model, &self.data)?;
        let tau = inverse_dynamics(&self.data, &reference.xdd, &Vector4::zeros())?;
        Ok(ControlOutput {
            tau,
            kp: Vector4::zeros(),
            kd: Vector4::zeros(),
            jacobian_condition: cond,
            saturated: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::analytic::{AnalyticConfig, AnalyticPlant};
    use crate::plant::imperfections::{Disturbance, DisturbanceConfig, Friction};
    use crate::plant::Plant;
    use crate::robot::{RobotParams, Variant};
    use crate::trajectory::Septic;

    /// Max |x - x_d| over 0.5 s of a fast (1-s) move, open loop on a matched, frictionless
    /// plant, with the forces of the reference sampled at `offset` (s) into each period.
    fn open_loop_drift(offset: f64) -> f64 {
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let traj = Septic::new(Septic::paper().start, Septic::paper().end, 1.0);
        let start = traj.eval(0.0);
        let off = Disturbance::new(
            DisturbanceConfig {
                enabled: false,
                ..DisturbanceConfig::default()
            },
            1.0,
            1e-3,
            1,
        );
        let friction = Friction {
            enabled: false,
            ..Friction::default()
        };
        let initial = State {
            x: start.x,
            xd: start.xd,
        };
        let mut plant = AnalyticPlant::new(AnalyticConfig {
            model: model.clone(),
            friction,
            disturbance: off,
            initial,
            dt: 1e-3,
            substeps: 4,
        })
        .unwrap();
        let mut ff = Feedforward::new(model);
        let mut worst: f64 = 0.0;
        for k in 0..500 {
            let t = k as f64 * 1e-3;
            let out = ff
                .compute(t, &traj.eval(t + offset), &plant.state())
                .unwrap();
            plant.step(&out.tau).unwrap();
            worst = worst.max((plant.state().x - traj.eval(t + 1e-3).x).amax());
        }
        worst
    }

    #[test]
    fn drives_a_matched_plant_along_the_reference() {
        // Zero-order hold of the period-start force lags by half a period: an O(dt) drift
        // (about 2e-4 over a 0.087-rad travel). Sampling at mid-period removes the lag, so
        // what remains is O(dt^2): the forces are the plant's own inverse dynamics.
        let zoh = open_loop_drift(0.0);
        let mid = open_loop_drift(0.5e-3);
        assert!(zoh < 1e-3, "open-loop drift {zoh:e}");
        assert!(
            mid < zoh / 20.0,
            "mid-period drift {mid:e} vs zero-order hold {zoh:e}"
        );
    }
}
