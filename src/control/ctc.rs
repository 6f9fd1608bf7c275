//! Computed torque control with PD feedback (paper Section 3.1).
//!
//! J^T tau = M(x) (x_dd_d + Kd e_dot + Kp e) + C(x, x_dot) + G(x)   (Eq. 43), e = x_d - x (Eq. 35),
//! so that with a perfect model the error obeys e_dd + Kd e_dot + Kp e = N (Eq. 44).

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use super::online_model::OnlineModel;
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

/// Limb friction the controller believes in and cancels: the force it adds to Eq. 43's tau,
/// c_i tanh(qd_i / v_c) + b_i qd_i along limb i (central, leg1..3). The same law as the plants'
/// limb friction, with per-limb coefficients (e.g. an identification's estimate); all zeros
/// cancel nothing. The limb rates qd are the measured state's (the default) or the reference's
/// (J(x) x_dot_d) ([`RateSource`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionCompensation {
    /// Coulomb force per limb (N).
    pub coulomb: [f64; 4],
    /// Viscous coefficient per limb (N s/m).
    pub viscous: [f64; 4],
    /// Smoothing velocity of the Coulomb term (m/s), as the plants' `friction.coulomb_velocity`.
    pub coulomb_velocity: f64,
    /// Which limb rates the law is evaluated at.
    pub rates: RateSource,
}

/// The limb rates a friction feedforward uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RateSource {
    /// J(x) x_dot at the measured state: cancels the friction the plant actually has.
    Measured,
    /// J(x) x_dot_d: the rates the reference asks for, free of measurement noise, but not the
    /// plant's own near rest, where the Coulomb term is steep.
    Desired,
}

impl Default for FrictionCompensation {
    fn default() -> Self {
        Self {
            coulomb: [0.0; 4],
            viscous: [0.0; 4],
            coulomb_velocity: 1e-3,
            rates: RateSource::Measured,
        }
    }
}

impl FrictionCompensation {
    /// The force that cancels the believed friction at limb rates `qd` (N, along each limb).
    #[inline]
    pub fn force(&self, qd: &Vector4<f64>) -> Vector4<f64> {
        Vector4::from_fn(|i, _| {
            self.coulomb[i] * (qd[i] / self.coulomb_velocity).tanh() + self.viscous[i] * qd[i]
        })
    }
}

/// The CTC law with a given model (the controller's belief: nominal or identified parameters).
pub struct CtcLaw {
    pub model: RobotModel,
    pub data: ModelData,
    /// Optional symmetric actuator force limits |tau_i| <= limit_i (N).
    pub force_limit: Option<Vector4<f64>>,
    /// Optional limb-friction feedforward, added before the force limit.
    pub friction: Option<FrictionCompensation>,
    /// The largest Kd an online model allows (1/s; infinite on a fixed model):
    /// [`OnlineModel::max_kd`].
    pub max_kd: f64,
}

impl CtcLaw {
    pub fn new(model: RobotModel, force_limit: Option<Vector4<f64>>) -> Self {
        Self {
            model,
            data: ModelData::new(),
            force_limit,
            friction: None,
            max_kd: f64::INFINITY,
        }
    }

    /// Evaluates the model at the measured state and checks the pose; returns cond(J).
    pub fn prepare(&mut self, measured: &State) -> Result<f64, ModelError> {
        evaluate(&self.model, &mut self.data, &measured.x, &measured.xd);
        check_pose(&self.model, &self.data)
    }

    /// [`Self::forces`] as a controller's output, with the cond(J) [`Self::prepare`] returned.
    pub fn output(
        &mut self,
        reference: &Reference,
        measured: &State,
        kp: &Vector4<f64>,
        kd: &Vector4<f64>,
        jacobian_condition: f64,
    ) -> Result<ControlOutput, ModelError> {
        // An axis whose Kd an online model does not allow runs on both gains scaled down
        // together (the slow pole Kp / Kd stays); the output records the gains applied.
        let scale = kd.map(|k| (self.max_kd / k).min(1.0));
        let (kp, kd) = (kp.component_mul(&scale), kd.component_mul(&scale));
        let (tau, saturated) = self.forces(reference, measured, &kp, &kd)?;
        Ok(ControlOutput {
            tau,
            kp,
            kd,
            jacobian_condition,
            saturated,
        })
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
        if let Some(f) = &self.friction {
            tau += match f.rates {
                RateSource::Desired => f.force(&(self.data.jac * reference.xd)),
                RateSource::Measured => f.force(&self.data.qd),
            };
        }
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

impl CtcLaw {
    /// Takes the platform's parameters and the friction compensation from an online estimate,
    /// in place (no allocation). The Coulomb smoothing velocity and the rate source of an
    /// existing friction compensation are kept; a new one runs on the desired rates, so that it
    /// adds no feedback: on the measured rates its Coulomb slope c / v_c at rest is a negative
    /// damping, and the paper's gains (Kd dt = 2 at 1 kHz) leave no margin for one.
    pub fn adopt(&mut self, m: &OnlineModel) {
        self.model.platform_mass = m.platform_mass;
        self.model.platform_com = m.platform_com;
        self.model.platform_inertia = m.platform_inertia;
        let f = self.friction.get_or_insert(FrictionCompensation {
            rates: RateSource::Desired,
            ..FrictionCompensation::default()
        });
        f.coulomb = m.coulomb;
        f.viscous = m.viscous;
        self.max_kd = m.max_kd;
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
        self.law
            .output(reference, measured, &self.kp, &self.kd, cond)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, Variant};
    use crate::trajectory::Septic;

    #[test]
    fn an_online_models_kd_bound_scales_both_gains_of_an_axis_and_is_recorded() {
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let mut law = CtcLaw::new(model, None);
        let measured = State {
            x: Vector4::new(0.313, 0.05, -0.03, -0.3),
            xd: Vector4::zeros(),
        };
        let reference = Reference {
            x: measured.x + Vector4::repeat(1e-4),
            xd: Vector4::zeros(),
            xdd: Vector4::zeros(),
        };
        let kp = Vector4::new(5000.0, 5000.0, 100.0, 5000.0);
        let kd = Vector4::new(2000.0, 2000.0, 10.0, 500.0);
        let cond = law.prepare(&measured).unwrap();
        let fixed = law.output(&reference, &measured, &kp, &kd, cond).unwrap();
        assert_eq!(
            (fixed.kp, fixed.kd),
            (kp, kd),
            "a fixed model: the gains as given"
        );
        law.max_kd = 1000.0;
        let out = law.output(&reference, &measured, &kp, &kd, cond).unwrap();
        assert_eq!(out.kd, Vector4::new(1000.0, 1000.0, 10.0, 500.0));
        assert_eq!(out.kp, Vector4::new(2500.0, 2500.0, 100.0, 5000.0));
        let (tau, _) = law.forces(&reference, &measured, &out.kp, &out.kd).unwrap();
        assert_eq!(out.tau, tau, "the forces are those of the gains recorded");
    }

    #[test]
    fn friction_compensation_adds_the_friction_law_at_the_limb_rates() {
        let f = FrictionCompensation {
            coulomb: [1.0, 2.0, 3.0, 4.0],
            viscous: [5.0, 6.0, 7.0, 8.0],
            coulomb_velocity: 1e-3,
            rates: RateSource::Measured,
        };
        let v = Vector4::new(0.01, -0.01, 0.0, 1e-4);
        let got = f.force(&v);
        assert!((got[0] - (1.0 * 10f64.tanh() + 0.05)).abs() < 1e-12);
        assert!((got[1] + (2.0 * 10f64.tanh() + 0.06)).abs() < 1e-12);
        assert_eq!(got[2], 0.0);
        assert!((got[3] - (4.0 * 0.1f64.tanh() + 8e-4)).abs() < 1e-12);

        // In the law: the forces differ from plain CTC by exactly the compensation at the
        // limb rates of the state (measured) or of the reference (desired).
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let reference = Septic::paper().eval(4.0);
        let measured = State {
            x: reference.x + Vector4::new(1e-4, -2e-4, 1e-4, 0.0),
            xd: reference.xd * 1.1,
        };
        let (kp, kd) = (Vector4::repeat(5000.0), Vector4::repeat(2000.0));
        let mut plain = CtcLaw::new(model.clone(), None);
        plain.prepare(&measured).unwrap();
        let (t0, _) = plain.forces(&reference, &measured, &kp, &kd).unwrap();
        for rates in [RateSource::Measured, RateSource::Desired] {
            let mut law = CtcLaw::new(model.clone(), None);
            law.friction = Some(FrictionCompensation { rates, ..f });
            law.prepare(&measured).unwrap();
            let (t1, _) = law.forces(&reference, &measured, &kp, &kd).unwrap();
            let qd = match rates {
                RateSource::Measured => law.data.qd,
                RateSource::Desired => law.data.jac * reference.xd,
            };
            assert!((t1 - t0 - f.force(&qd)).norm() < 1e-9, "{rates:?}");
            assert!(f.force(&qd).norm() > 1.0, "the rates move the limbs");
        }
        // The Jacobian maps platform rates to limb rates.
        assert!((plain.data.jac * measured.xd - plain.data.qd).norm() < 1e-12);
    }
}
