//! GA-CTC (paper Section 3.2, Fig. 5): the CTC law of Eq. 43 with the PD gains that the
//! genetic algorithm ([`GaTuner`]) retunes every `tuning_period_steps` control periods, from the
//! error measured now and an online estimate of the N of Eq. 44.
//!
//! - **N estimated online** as the model residual in acceleration units: over the last period
//!   e_dd was constant (zero-order hold), so
//!   N_hat = (e_dot_k - e_dot_{k-1}) / dt + Kd e_dot_{k-1} + Kp e_{k-1} (the gains then in
//!   force), low-pass filtered (`n_filter_time`), and held constant over the horizon.
//!
//! No heap allocation in [`Controller::compute`]: every array is sized in [`GaCtc::new`].

use nalgebra::Vector4;

use super::algorithm::GaTuner;
use super::error_equation::Prediction;
use super::settings::GaSettings;
use crate::control::ctc::CtcLaw;
use crate::control::online_model::OnlineModel;
use crate::control::{ControlOutput, Controller};
use crate::robot::ModelError;
use crate::robot::{RobotModel, State};
use crate::trajectory::Reference;

/// GA-CTC: the CTC law of Eq. 43 with the gains of the GA tuner.
///
/// ```text
///                 +------------------------------------------------------------+
///  x_d, x_dot_d ->| e = x_d - x, e_dot = x_dot_d - x_dot          (Eqs. 35-36) |
///  x_dd_d       ->| each tuning period: GA on Eq. 44, N_hat -> Kp, Kd (Fig. 5) | -> tau
///  x, x_dot     ->| J^T tau = M (x_dd_d + Kd e_dot + Kp e) + C + G (Eq. 43)    |
///                 +------------------------------------------------------------+
/// ```
///
/// Inputs are the [`Reference`] (x_d, x_dot_d, x_dd_d) and the measured [`State`] (x, x_dot)
/// of [`Controller::compute`]; the output is the actuator forces tau (N), with the gains in
/// force and cond(J) in [`ControlOutput`]. Inside: a [`CtcLaw`] on the controller's model, a
/// [`GaTuner`] and the N estimate.
pub struct GaCtc {
    pub law: CtcLaw,
    pub tuner: GaTuner,
    dt: f64,
    step: usize,
    kp: Vector4<f64>,
    kd: Vector4<f64>,
    /// The gains the law applied in the last period: the GA's, unless an online model's Kd
    /// bound scaled them down ([`CtcLaw::output`]); the residual and the prediction use these.
    applied: (Vector4<f64>, Vector4<f64>),
    /// Filtered N estimate and the last period's error and rate (for the residual).
    n_hat: Vector4<f64>,
    prev: Option<(Vector4<f64>, Vector4<f64>)>,
}

impl GaCtc {
    /// `dt` is the control period; `seed` the scenario seed.
    pub fn new(
        model: RobotModel,
        settings: GaSettings,
        dt: f64,
        seed: u64,
        force_limit: Option<Vector4<f64>>,
    ) -> Self {
        // Replaced by the tuning event at t = 0 unless no candidate is feasible: then the
        // fallback is the softest stiffness, critically damped within the bounds.
        let kp = settings.kp_bounds[0];
        let kd = (2.0 * kp.sqrt()).clamp(settings.kd_bounds[0], settings.kd_bounds[1]);
        Self {
            law: CtcLaw::new(model, force_limit),
            tuner: GaTuner::new(settings, seed),
            dt,
            step: 0,
            kp: Vector4::repeat(kp),
            kd: Vector4::repeat(kd),
            applied: (Vector4::repeat(kp), Vector4::repeat(kd)),
            n_hat: Vector4::zeros(),
            prev: None,
        }
    }

    /// The current N estimate of Eq. 44 per axis.
    pub fn n_estimate(&self) -> Vector4<f64> {
        self.n_hat
    }

    /// Updates N_hat from the residual of the last period (e_dd was constant over it).
    fn update_n(&mut self, e: &Vector4<f64>, ed: &Vector4<f64>) {
        if let Some((e0, ed0)) = self.prev {
            let tau = self.tuner.settings.n_filter_time;
            let alpha = self.dt / (tau + self.dt);
            for j in 0..4 {
                let (kp, kd) = (self.applied.0[j], self.applied.1[j]);
                let raw = (ed[j] - ed0[j]) / self.dt + kd * ed0[j] + kp * e0[j];
                self.n_hat[j] += alpha * (raw - self.n_hat[j]);
            }
        }
        self.prev = Some((*e, *ed));
    }
}

impl Controller for GaCtc {
    fn name(&self) -> &'static str {
        "ga-ctc"
    }

    fn adopt(&mut self, model: &OnlineModel) {
        self.law.adopt(model);
    }

    fn compute(
        &mut self,
        _t: f64,
        reference: &Reference,
        measured: &State,
    ) -> Result<ControlOutput, ModelError> {
        let cond = self.law.prepare(measured)?;
        let e = reference.x - measured.x;
        let ed = reference.xd - measured.xd;
        self.update_n(&e, &ed);
        if self.step % self.tuner.settings.tuning_period_steps == 0 {
            let use_n = self.tuner.settings.estimate_n;
            let p = std::array::from_fn(|j| Prediction {
                e: e[j],
                ed: ed[j],
                n: if use_n { self.n_hat[j] } else { 0.0 },
                dt: self.dt,
                kp_now: if self.step == 0 {
                    0.0
                } else {
                    self.applied.0[j]
                },
                kd_now: if self.step == 0 {
                    0.0
                } else {
                    self.applied.1[j]
                },
            });
            self.tuner.tune(&p, &mut self.kp, &mut self.kd);
        }
        self.step += 1;
        let out = self
            .law
            .output(reference, measured, &self.kp, &self.kd, cond)?;
        self.applied = (out.kp, out.kd);
        Ok(out)
    }
}
