//! What every controller implements: the [`Controller`] trait and its per-period
//! [`ControlOutput`].

use nalgebra::Vector4;

use super::online_model::OnlineModel;
use crate::robot::ModelError;
use crate::robot::State;
use crate::trajectory::Reference;

/// What a controller emits each control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Actuator forces tau = [tau0..tau3] (N), after any force limit.
    pub tau: Vector4<f64>,
    /// The PD gains in force this period (per axis z, phi_x, phi_y, phi_z).
    pub kp: Vector4<f64>,
    pub kd: Vector4<f64>,
    /// cond(J) at the measured pose.
    pub jacobian_condition: f64,
    /// True when a force limit clipped tau this period.
    pub saturated: bool,
}

/// A feedback controller run at a fixed period with zero-order hold.
pub trait Controller {
    /// Short name used in files and tables (`ctc`, `ga-ctc`).
    fn name(&self) -> &'static str;
    /// Forces for this period from the reference at time t and the measured state.
    fn compute(
        &mut self,
        t: f64,
        reference: &Reference,
        measured: &State,
    ) -> Result<ControlOutput, ModelError>;
    /// Takes the model from an online estimate (`[controller] model = "online"`); controllers
    /// without a model of their own to update ignore it.
    fn adopt(&mut self, _model: &OnlineModel) {}
}
