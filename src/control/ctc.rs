//! Computed torque control with PD feedback (paper Section 3.1).
//!
//! J^T tau = M(x) (x_dd_d + Kd e_dot + Kp e) + C(x, x_dot) + G(x)   (Eq. 43), e = x_d - x (Eq. 35),
//! so that with a perfect model the error obeys e_dd + Kd e_dot + Kp e = N (Eq. 44).

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use super::{ControlOutput, Controller};
use crate::robot::checks::check_pose;
use crate::robot::dynamics::{evaluate, inverse_dynamics};
use crate::robot::ModelError;
use crate::robot::{ModelData, RobotModel, State};
use crate::trajectory::Reference;

/// PD gains per axis (z, phi_x, phi_y, phi_z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    pub kp: [f64; 4],
    pub kd: [f64; 4],
}

impl Default for Gains {
    /// Table III: Kp = 5000, Kd = 2000 on every axis.
    fn default() -> Self {
        Self {
            kp: [5000.0; 4],
            kd: [2000.0; 4],
        }
    }
}

/// The CTC law with a given model (the controller's belief, nominal parameters).
pub struct CtcLaw {
    pub model: RobotModel,
    pub data: ModelData,
    /// Optional symmetric actuator force limits |tau_i| <= limit_i (N).
    pub force_limit: Option<Vector4<f64>>,
}

impl CtcLaw {
    pub fn new(model: RobotModel, force_limit: Option<Vector4<f64>>) -> Self {
        Self {
            model,
            data: ModelData::new(),
            force_limit,
        }
    }

    /// Evaluates the model at the measured state and checks the pose; returns cond(J).
    pub fn prepare(&mut self, measured: &State) -> Result<f64, ModelError> {
        evaluate(&self.model, &mut self.data, &measured.x, &measured.xd);
        check_pose(&self.model, &self.data)
    }

    /// Eq. 43 with the given gains; [`Self::prepare`] must have run for this state.
    pub fn forces(
        &self,
        reference: &Reference,
        measured: &State,
        kp: &Vector4<f64>,
        kd: &Vector4<f64>,
    ) -> Result<(Vector4<f64>, bool), ModelError> {
        let e = reference.x - measured.x;
        let ed = reference.xd - measured.xd;
        let u = reference.xdd + kd.component_mul(&ed) + kp.component_mul(&e);
        let mut tau = inverse_dynamics(&self.data, &u, &Vector4::zeros())?;
        let mut saturated = false;
        if let Some(lim) = self.force_limit {
            for i in 0..4 {
                let c = tau[i].clamp(-lim[i], lim[i]);
                saturated |= c != tau[i];
                tau[i] = c;
            }
        }
        Ok((tau, saturated))
    }
}

/// Traditional CTC with fixed gains (paper Section 3.1, Table III by default).
///
/// ```text
///                 +------------------------------------------------------------+
///  x_d, x_dot_d ->| e = x_d - x, e_dot = x_dot_d - x_dot          (Eqs. 35-36) |
///  x_dd_d       ->| Kp, Kd fixed (Table III by default)                        | -> tau
///  x, x_dot     ->| J^T tau = M (x_dd_d + Kd e_dot + Kp e) + C + G (Eq. 43)    |
///                 +------------------------------------------------------------+
/// ```
///
/// Inputs are the [`Reference`] (x_d, x_dot_d, x_dd_d) and the measured [`State`] (x, x_dot)
/// of [`Controller::compute`]; the output is the actuator forces tau (N), clipped to an optional
/// force limit, with the gains and cond(J) in [`ControlOutput`]. Inside: a [`CtcLaw`] on the
/// controller's model (M, C, G and J evaluated at the measured state).
pub struct Ctc {
    pub law: CtcLaw,
    pub kp: Vector4<f64>,
    pub kd: Vector4<f64>,
}

impl Ctc {
    pub fn new(model: RobotModel, gains: Gains, force_limit: Option<Vector4<f64>>) -> Self {
        Self {
            law: CtcLaw::new(model, force_limit),
            kp: Vector4::from(gains.kp),
            kd: Vector4::from(gains.kd),
        }
    }
}

impl Controller for Ctc {
    fn name(&self) -> &'static str {
        "ctc"
    }

    fn compute(
        &mut self,
        _t: f64,
        reference: &Reference,
        measured: &State,
    ) -> Result<ControlOutput, ModelError> {
        let cond = self.law.prepare(measured)?;
        let (tau, saturated) = self.law.forces(reference, measured, &self.kp, &self.kd)?;
        Ok(ControlOutput {
            tau,
            kp: self.kp,
            kd: self.kd,
            jacobian_condition: cond,
            saturated,
        })
    }
}
