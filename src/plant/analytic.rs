//! The analytic plant: forward dynamics of the virtual-work model (Eq. 34 solved for x_dd),
//! integrated with classical RK4 over a configurable number of sub-steps per control period.
//! It may use other parameters than the controller (mismatch) and adds friction and the
//! disturbance of docs/model.md (Friction, Disturbance).

use nalgebra::{Isometry3, Vector3, Vector4};

use super::imperfections::{Disturbance, Friction};
use super::payload::{Scheduled, Timeline};
use super::{Plant, PlantError, Telemetry};
use crate::robot::checks::{check_finite, check_strokes};
use crate::robot::dynamics::{
    evaluate, forward_dynamics, leg_torque_to_generalised, wrench_to_generalised,
};
use crate::robot::kinematics::{limb_lengths_and_rates, update_kinematics};
use crate::robot::link_poses::link_poses;
use crate::robot::ModelError;
use crate::robot::{ModelData, RobotModel, State};

pub struct AnalyticPlant {
    /// The model of each stretch of the run: the plant's robot, then one per plant event
    /// (built up front, [`Self::with_events`]).
    models: Timeline<RobotModel>,
    /// Control steps taken.
    steps: usize,
    data: ModelData,
    pub friction: Friction,
    pub disturbance: Disturbance,
    state: State,
    t: f64,
    dt: f64,
    substeps: usize,
    telemetry: Telemetry,
}

/// What an analytic plant is built from.
pub struct AnalyticConfig {
    /// The plant's own (possibly mismatched) model.
    pub model: RobotModel,
    pub friction: Friction,
    pub disturbance: Disturbance,
    pub initial: State,
    /// The control period (s).
    pub dt: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
}

impl AnalyticPlant {
    pub fn new(config: AnalyticConfig) -> Result<Self, PlantError> {
        let AnalyticConfig {
            model,
            friction,
            disturbance,
            initial,
            dt,
            substeps,
        } = config;
        check_finite(&initial)?;
        let mut p = Self {
            models: Timeline::new(model),
            steps: 0,
            data: ModelData::new(),
            friction,
            disturbance,
            state: initial,
            t: 0.0,
            dt,
            substeps: substeps.max(1),
            telemetry: Telemetry::default(),
        };
        update_kinematics(p.models.current(), &mut p.data, &initial.x, &initial.xd);
        check_strokes(p.models.current(), &p.data.q)?;
        p.telemetry.q = p.data.q;
        p.telemetry.qd = p.data.qd;
        Ok(p)
    }

    /// The plant with timed events: each entry's model (the plant's robot with the event's
    /// payload, `plant::payload::with_point_mass`) is in force from the start of its step on
    /// (`plant::payload`, When). Built before the run, so a step only switches an index.
    pub fn with_events(mut self, events: Vec<Scheduled<RobotModel>>) -> Self {
        for e in events {
            self.models.push(e);
        }
        self
    }

    /// The model in force (the plant's robot, with the payload of the last event applied).
    pub fn model(&self) -> &RobotModel {
        self.models.current()
    }

    /// Generalised forces of friction and passive-joint damping at the evaluated state in `data`
    /// (friction along each limb through J^T; viscous torques at the U joints, the S joints
    /// at A_i, and the central S joint at A0).
    fn friction_forces(&self, limb_friction: &mut Vector4<f64>) -> Vector4<f64> {
        let d = &self.data;
        for i in 0..4 {
            limb_friction[i] = self.friction.limb_force(i, d.qd[i]);
        }
        let mut q = d.jac.transpose() * *limb_friction;
        let b = self.friction.passive();
        if b > 0.0 {
            let et = d.e_map.transpose();
            // Torque on the platform, as a moment vector, from all S joints.
            let mut n_pl = -d.omega * b; // central S joint (the central piston does not rotate)
            for (i, leg) in d.legs.iter().enumerate() {
                let rel = d.omega - leg.omega; // S joint at A_i
                n_pl -= rel * b;
                // On the leg: the U joint resists omega_leg, the S joint pushes with b * rel.
                let n_leg = -leg.omega * b + rel * b;
                q += leg_torque_to_generalised(d, i, &n_leg);
            }
            let qr: Vector3<f64> = et * n_pl;
            q[1] += qr.x;
            q[2] += qr.y;
            q[3] += qr.z;
        }
        q
    }

    /// x_dd at (x, x_dot) under actuator forces tau and the disturbance wrench at that instant.
    fn acceleration(
        &mut self,
        wrench: &Vector4<f64>,
        x: &Vector4<f64>,
        xd: &Vector4<f64>,
        tau: &Vector4<f64>,
        limb_friction: &mut Vector4<f64>,
    ) -> Result<Vector4<f64>, ModelError> {
        evaluate(self.models.current(), &mut self.data, x, xd);
        let q_ext = wrench_to_generalised(&self.data, wrench) + self.friction_forces(limb_friction);
        forward_dynamics(&self.data, tau, &q_ext)
    }

    /// A stage state that is no longer finite is a divergence at time t, not a model failure
    /// (a NaN would otherwise surface as "mass matrix is not positive definite").
    fn diverged(&self, t: f64, x: &Vector4<f64>, xd: &Vector4<f64>) -> Result<(), PlantError> {
        match check_finite(&State { x: *x, xd: *xd }) {
            Err(ModelError::NonFinite { what, axis, .. }) => Err(PlantError::Diverged {
                what: format!("{what} {axis}"),
                t,
            }),
            _ => Ok(()),
        }
    }
}

impl Plant for AnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> State {
        self.state
    }

    fn step(&mut self, tau: &Vector4<f64>) -> Result<(), PlantError> {
        crate::plant::interface::check_forces(tau, self.t)?;
        self.models.advance_to(self.steps);
        self.steps += 1;
        let h = self.dt / self.substeps as f64;
        let mut fr = Vector4::zeros();
        let mut fr_first = Vector4::zeros();
        // The wrench at each RK4 stage time: the two mid stages share one, and a sub-step's end
        // is the next one's start.
        let mut w0 = self.disturbance.wrench(self.t);
        self.telemetry.disturbance = w0;
        for k in 0..self.substeps {
            let t0 = self.t + k as f64 * h;
            let wm = self.disturbance.wrench(t0 + 0.5 * h);
            let w1 = self.disturbance.wrench(t0 + h);
            let (x, v) = (self.state.x, self.state.xd);
            let a1 = self.acceleration(&w0, &x, &v, tau, &mut fr)?;
            if k == 0 {
                fr_first = fr;
            }
            let (x2, v2) = (x + v * (0.5 * h), v + a1 * (0.5 * h));
            self.diverged(t0 + 0.5 * h, &x2, &v2)?;
            let a2 = self.acceleration(&wm, &x2, &v2, tau, &mut fr)?;
            let (x3, v3) = (x + v2 * (0.5 * h), v + a2 * (0.5 * h));
            self.diverged(t0 + 0.5 * h, &x3, &v3)?;
            let a3 = self.acceleration(&wm, &x3, &v3, tau, &mut fr)?;
            let (x4, v4) = (x + v3 * h, v + a3 * h);
            self.diverged(t0 + h, &x4, &v4)?;
            let a4 = self.acceleration(&w1, &x4, &v4, tau, &mut fr)?;
            self.state.x = x + (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            self.state.xd = v + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
            w0 = w1;
        }
        self.t += self.dt;
        self.diverged(self.t, &self.state.x, &self.state.xd)?;
        // Limb lengths and rates only (the full kinematics is redone by the next step).
        let model = self.models.current();
        let (q, qd) = limb_lengths_and_rates(model, &self.state.x, &self.state.xd);
        self.telemetry.q = q;
        self.telemetry.qd = qd;
        self.telemetry.tau = *tau;
        self.telemetry.friction = fr_first;
        check_strokes(self.models.current(), &q)?;
        Ok(())
    }

    fn telemetry(&self) -> Telemetry {
        self.telemetry
    }

    fn link_poses(&self) -> [Isometry3<f64>; 10] {
        // A scratch workspace (stack, fixed size): `self.data` holds the last RK4 stage.
        let mut d = ModelData::new();
        update_kinematics(self.model(), &mut d, &self.state.x, &self.state.xd);
        link_poses(self.model(), &d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, Variant};
    use crate::trajectory::Septic;

    #[test]
    fn a_non_finite_force_or_state_is_a_divergence_with_its_time() {
        let r = Septic::paper().eval(0.0);
        let mut plant = AnalyticPlant::new(AnalyticConfig {
            model: RobotModel::new(&RobotParams::default(), Variant::Exact),
            friction: Friction::default(),
            disturbance: Disturbance::none(),
            initial: State { x: r.x, xd: r.xd },
            dt: 1e-3,
            substeps: 1,
        })
        .unwrap();
        plant.step(&Vector4::zeros()).unwrap();
        let e = plant.step(&Vector4::new(0.0, f64::NAN, 0.0, 0.0));
        assert_eq!(
            e,
            Err(PlantError::Diverged {
                what: "actuator force tau1 = NaN".into(),
                t: 1e-3
            })
        );
        // A force that overflows the state in one step: the stage that goes non-finite is named.
        let e = plant.step(&Vector4::repeat(f64::MAX)).unwrap_err();
        assert!(matches!(e, PlantError::Diverged { .. }), "{e}");
    }
}
