//! [`RapierPlant`]: the rapier3d world of one run, stepped at the control period; see the
//! module doc of [`crate::plant::rapier`] for how it is built and what it measures.

use super::build::{self, from_pose, from_vec, to_vec, Damper, LoopProbe, SliderDamping};
use super::settings::{RapierSettings, NEAR_REST_COULOMB_VELOCITIES};
use crate::export::urdf::{joint_positions, urdf};
use crate::export::urdf_model::{JointKind, UrdfModel};
use crate::plant::imperfections::{Disturbance, Friction};
use crate::plant::payload::{advance, Payload, Scheduled};
use crate::plant::{Plant, PlantBuildError, PlantError, Telemetry, UnfitUrdf};
use crate::robot::checks::{check_finite, check_strokes};
use crate::robot::kinematics::{euler_rate_map, update_kinematics};
use crate::robot::names::LIMB_NAMES;
use crate::robot::names::LINK_NAMES;
use crate::robot::ModelError;
use crate::robot::{ModelData, RobotModel, RobotParams, State, Variant};
use nalgebra::{Isometry3, Vector3, Vector4};
use rapier3d_f64::dynamics::RigidBodyAdditionalMassProps;
use rapier3d_f64::prelude::{MassProperties, PhysicsWorld, RigidBodyHandle, Vector};

/// An actuated prismatic joint: the limb length is the child link origin's coordinate along
/// the joint axis in the parent link frame (for the generated URDF: |A_i - B_i|, and z).
#[derive(Debug, Clone, Copy)]
struct Slider {
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    /// Axis in the parent body frame (unit).
    axis_parent: Vector3<f64>,
    /// Limb length stroke [min, max] (m), from the URDF limits.
    stroke: [f64; 2],
    /// Where the implicit part of the limb friction goes.
    damping: Option<SliderDamping>,
    /// A velocity motor between two moving bodies (a leg's cylinder and piston): its stiff
    /// secant near rest needs the step's extra sweeps ([`RapierSettings::near_rest_pgs_iterations`]).
    needs_sweeps_near_rest: bool,
}

/// The links whose parent prismatic joints are the actuators q0..q3.
const ACTUATED_LINKS: [&str; 4] = [
    "central_piston",
    "leg1_piston",
    "leg2_piston",
    "leg3_piston",
];
const PLATFORM: &str = "platform";

/// Everything the plant needs to be built, besides the URDF text.
pub struct RapierConfig<'a> {
    /// The plant's robot (after any mismatch): gravity, and the analytic inverse kinematics
    /// that gives the URDF joint coordinates of the initial state.
    pub params: &'a RobotParams,
    pub settings: &'a RapierSettings,
    pub friction: Friction,
    pub disturbance: Disturbance,
    pub initial: State,
    /// Control period (s).
    pub dt: f64,
    /// Largest allowed loop-closure error (m).
    pub closure_bound: f64,
}

pub struct RapierPlant {
    world: PhysicsWorld,
    platform: RigidBodyHandle,
    sliders: [Slider; 4],
    dampers: Vec<Damper>,
    loops: Vec<LoopProbe>,
    /// Bodies in the order of [`LINK_NAMES`].
    link_bodies: [RigidBodyHandle; 10],
    /// Every body with its URDF link name, for messages.
    body_names: Vec<(RigidBodyHandle, String)>,
    friction: Friction,
    /// Implicitness of the limb friction ([`RapierSettings::friction_theta`]).
    theta: f64,
    /// Each limb's rate at the start of the last rapier step (None before the first).
    last_rate: [Option<f64>; 4],
    /// Where in the step the friction's secant is taken, as a fraction of the step's rate
    /// change: (n + 1) / (2 n) for n solver sub-steps (see [`Self::apply_forces`]).
    secant_lead: f64,
    /// PGS sweeps of a step away from rest and of one with a leg near rest.
    pgs: [usize; 2],
    /// Per limb, the rate under which its step takes the near-rest sweeps: 0 (never) unless a
    /// leg's implicit Coulomb friction is on.
    near_rest_rate: [f64; 4],
    disturbance: Disturbance,
    closure_bound: f64,
    /// Leg (1..3) of the largest closure error of the last measurement.
    worst_leg: usize,
    state: State,
    t: f64,
    dt: f64,
    substeps: usize,
    telemetry: Telemetry,
    /// The platform body's mass properties from each plant event's step on (built up front,
    /// [`Self::with_events`]), and the next one due.
    payloads: Vec<Scheduled<MassProperties>>,
    next_payload: usize,
    /// Control steps taken.
    steps: usize,
}

impl RapierPlant {
    /// The plant for `cfg.params`, from `cfg.settings.urdf` or else from the URDF generated
    /// from the parameters.
    pub fn new(cfg: RapierConfig) -> Result<Self, PlantError> {
        let (text, origin) = match &cfg.settings.urdf {
            Some(path) => (
                std::fs::read_to_string(path).map_err(|e| PlantBuildError::Read {
                    file: path.display().to_string(),
                    reason: e.to_string(),
                })?,
                path.display().to_string(),
            ),
            None => (
                urdf(cfg.params),
                "<URDF generated from the robot parameters>".into(),
            ),
        };
        Self::from_urdf(&text, &origin, cfg)
    }

    /// The plant built from a URDF text (`origin` names it in errors).
    pub fn from_urdf(text: &str, origin: &str, cfg: RapierConfig) -> Result<Self, PlantError> {
        let m = UrdfModel::parse(text, origin).map_err(PlantBuildError::from)?;
        let fail = |fault: UnfitUrdf| unfit(origin, fault);
        check_finite(&cfg.initial)?;
        let (q, qd) = start_coordinates(&m, &cfg, origin)?;
        let theta = cfg.settings.friction_theta;
        let implicit = cfg.friction.enabled && theta > 0.0;
        let start = build::Start { q: &q, qd: &qd };
        let built = build::build(&m, &start, cfg.settings.articulation, implicit).map_err(fail)?;
        let body_of = |name: &str| -> Result<RigidBodyHandle, PlantError> {
            m.link_index(name)
                .and_then(|l| built.link_body[l])
                .ok_or_else(|| {
                    fail(UnfitUrdf::NoBody {
                        link: name.to_string(),
                    })
                })
        };
        let sliders = sliders(&m, &built, origin)?;
        let mut link_bodies = [body_of(LINK_NAMES[0])?; 10];
        for (k, name) in LINK_NAMES.iter().enumerate() {
            link_bodies[k] = body_of(name)?;
        }
        if built.loops.len() != 3 {
            return Err(fail(UnfitUrdf::LoopCount {
                count: built.loops.len(),
            }));
        }

        let body_names = m
            .links
            .iter()
            .zip(&built.link_body)
            .filter_map(|(l, b)| b.map(|b| (b, l.name.clone())))
            .collect();
        let platform = body_of(PLATFORM)?;
        let mut world = built.world;
        world.gravity = to_vec(&cfg.params.gravity());
        let s = cfg.settings;
        let ip = &mut world.integration_parameters;
        ip.dt = cfg.dt / s.substeps as f64;
        ip.num_solver_iterations = s.solver_iterations;
        ip.num_internal_pgs_iterations = s.pgs_iterations;
        ip.num_internal_stabilization_iterations = s.stabilization_iterations;
        ip.max_ccd_substeps = 0;

        let near_rest_rate = std::array::from_fn(|i| {
            let stiff = sliders[i].needs_sweeps_near_rest
                && cfg.friction.enabled
                && theta > 0.0
                && cfg.friction.coulomb[i] > 0.0;
            if stiff {
                NEAR_REST_COULOMB_VELOCITIES * cfg.friction.coulomb_velocity
            } else {
                0.0
            }
        });
        let mut plant = Self {
            platform,
            world,
            sliders,
            dampers: built.dampers,
            loops: built.loops,
            link_bodies,
            body_names,
            friction: cfg.friction,
            theta,
            last_rate: [None; 4],
            secant_lead: (s.solver_iterations + 1) as f64 / (2 * s.solver_iterations) as f64,
            pgs: [
                s.pgs_iterations,
                s.near_rest_pgs_iterations.max(s.pgs_iterations),
            ],
            near_rest_rate,
            disturbance: cfg.disturbance,
            closure_bound: cfg.closure_bound,
            worst_leg: 1,
            state: cfg.initial,
            t: 0.0,
            dt: cfg.dt,
            substeps: s.substeps,
            telemetry: Telemetry::default(),
            payloads: Vec::new(),
            next_payload: 0,
            steps: 0,
        };
        plant.measure()?;
        if plant.telemetry.closure_error > 1e-9 {
            return Err(fail(UnfitUrdf::Unclosed {
                error: plant.telemetry.closure_error,
            }));
        }
        plant.check()?;
        Ok(plant)
    }

    /// The plant with timed events: from the start of each entry's step on (`plant::payload`,
    /// When) the platform body carries its own inertia plus the entry's point mass, at its
    /// position in the platform frame (the body's frame). The mass properties are combined
    /// here, before the run; a step only hands them to rapier, which boxes them (one small
    /// allocation per event, none between events).
    pub fn with_events(mut self, events: &[Scheduled<Payload>]) -> Self {
        let mprops = self.world.bodies[self.platform].mass_properties();
        let own = match mprops.additional_local_mprops.as_deref() {
            Some(RigidBodyAdditionalMassProps::MassProps(p)) => *p,
            _ => mprops.local_mprops,
        };
        for e in events {
            let p = &e.value;
            let value = if p.mass == 0.0 {
                own
            } else {
                own + MassProperties::new(to_vec(&p.position), p.mass, Vector::ZERO)
            };
            self.payloads.push(Scheduled {
                step: e.step,
                value,
            });
        }
        self
    }

    /// Hands the platform the payload of an event due at this step, if any.
    fn apply_events(&mut self) {
        if let Some(i) = advance(&self.payloads, &mut self.next_payload, self.steps) {
            let props = self.payloads[i].value;
            self.world.bodies[self.platform].set_additional_mass_properties(props, true);
        }
        self.steps += 1;
    }

    /// Limb length and rate of a slider.
    fn slide(&self, s: &Slider) -> (f64, f64) {
        let (p, c) = (&self.world.bodies[s.parent], &self.world.bodies[s.child]);
        let axis = p.rotation() * to_vec(&s.axis_parent);
        let origin = c.translation();
        let q = p
            .position()
            .inverse_transform_point(origin)
            .dot(to_vec(&s.axis_parent));
        let qd = (c.velocity_at_point(origin) - p.velocity_at_point(origin)).dot(axis);
        (q, qd)
    }

    /// Forces of one rapier step: actuators, friction, passive damping, disturbance. Returns
    /// whether a leg's friction is stiff in this step (its rate near rest).
    fn apply_forces(&mut self, tau: &Vector4<f64>, t: f64, friction: &mut Vector4<f64>) -> bool {
        let mut near_rest = false;
        for h in self.link_bodies {
            if let Some(b) = self.world.bodies.get_mut(h) {
                b.reset_forces(false);
                b.reset_torques(false);
            }
        }
        for i in 0..4 {
            let s = self.sliders[i];
            let (_, qd) = self.slide(&s);
            friction[i] = self.friction.limb_force(i, qd);
            // The theta method on the law's secant d = -f(v) / v: rapier applies -theta d v_j
            // implicitly at the end rate v_j of each of its n solver sub-steps, the rest is an
            // explicit force. So d is taken at the mean of those rates, predicted from the last
            // step's change: v + (n + 1) / (2 n) (v - v_last). At the starting rate it would add
            // an apparent mass of (n + 1) / (2 n) F_c dt / |v| to each limb, at the step's end
            // rate one of -(n - 1) / (2 n) F_c dt / |v| (docs/rapier.md, Forces).
            let predicted =
                self.last_rate[i].map_or(qd, |last| qd + self.secant_lead * (qd - last));
            self.last_rate[i] = Some(qd);
            near_rest |= predicted.abs() < self.near_rest_rate[i];
            let explicit = match s.damping {
                Some(h) if self.theta > 0.0 => {
                    h.set(
                        &mut self.world,
                        self.theta * self.friction.limb_secant(i, predicted),
                    );
                    (1.0 - self.theta) * friction[i]
                }
                _ => friction[i],
            };
            let axis = self.world.bodies[s.parent].rotation() * to_vec(&s.axis_parent);
            let f = axis * (tau[i] + explicit);
            self.world.bodies[s.child].add_force(f, false);
            self.world.bodies[s.parent].add_force(-f, false);
        }
        let b = self.friction.passive();
        if b > 0.0 {
            for d in &self.dampers {
                let (w1, w2) = (
                    self.world.bodies[d.body1].angvel(),
                    self.world.bodies[d.body2].angvel(),
                );
                let mut rel = w2 - w1;
                if let Some(a) = d.axis1 {
                    let a = self.world.bodies[d.body1].rotation() * to_vec(&a);
                    rel = a * rel.dot(a);
                }
                self.world.bodies[d.body2].add_torque(-rel * b, false);
                self.world.bodies[d.body1].add_torque(rel * b, false);
            }
        }
        let w = self.disturbance.wrench(t);
        let pl = &mut self.world.bodies[self.platform];
        let a0 = pl.translation();
        pl.add_force_at_point(to_vec(&Vector3::new(0.0, 0.0, w[0])), a0, false);
        pl.add_torque(to_vec(&Vector3::new(w[1], w[2], w[3])), false);
        near_rest
    }

    /// State, limb lengths and closure error from the bodies (fails only on non-finite values).
    fn measure(&mut self) -> Result<(), PlantError> {
        let pl = &self.world.bodies[self.platform];
        let pose = from_pose(pl.position());
        let (roll, pitch, yaw) = pose.rotation.euler_angles();
        let x = Vector4::new(pose.translation.z, roll, pitch, yaw);
        let v = from_vec(pl.velocity_at_point(pl.translation()));
        let omega = from_vec(pl.angvel());
        let (e, _) = euler_rate_map(Variant::Exact, &x, &Vector4::zeros());
        let phid = e
            .try_inverse()
            .map(|ei| ei * omega)
            .unwrap_or(Vector3::repeat(f64::NAN));
        let state = State {
            x,
            xd: Vector4::new(v.z, phid.x, phid.y, phid.z),
        };
        if let Err(ModelError::NonFinite { what, axis, .. }) = check_finite(&state) {
            return Err(PlantError::Diverged {
                what: format!("platform {what} {axis}"),
                t: self.t,
            });
        }
        self.state = state;
        for i in 0..4 {
            let (q, qd) = self.slide(&self.sliders[i]);
            self.telemetry.q[i] = q;
            self.telemetry.qd[i] = qd;
        }
        let mut worst = (0.0, 0);
        for (k, lp) in self.loops.iter().enumerate() {
            let p1 = self.world.bodies[lp.body1]
                .position()
                .transform_point(to_vec(&lp.point1));
            let p2 = self.world.bodies[lp.body2]
                .position()
                .transform_point(to_vec(&lp.point2));
            let e = (p1 - p2).length();
            if !e.is_finite() {
                return Err(PlantError::Diverged {
                    what: format!("loop-closure error of leg {}", k + 1),
                    t: self.t,
                });
            }
            if e > worst.0 {
                worst = (e, k);
            }
        }
        self.telemetry.closure_error = worst.0;
        self.worst_leg = worst.1 + 1;
        Ok(())
    }

    /// Integrity of the last measurement: loop closure within its bound, limbs within strokes.
    fn check(&self) -> Result<(), PlantError> {
        if self.telemetry.closure_error > self.closure_bound {
            return Err(PlantError::Closure {
                leg: self.worst_leg,
                error: self.telemetry.closure_error,
                bound: self.closure_bound,
            });
        }
        for (i, s) in self.sliders.iter().enumerate() {
            let q = self.telemetry.q[i];
            if !(q >= s.stroke[0] && q <= s.stroke[1]) {
                return Err(PlantError::Model(ModelError::StrokeLimit {
                    limb: LIMB_NAMES[i],
                    length: q,
                    min: s.stroke[0],
                    max: s.stroke[1],
                }));
            }
        }
        Ok(())
    }

    /// Rapier's integration parameters (for benchmarks and reports).
    pub fn integration_parameters(&self) -> &rapier3d_f64::prelude::IntegrationParameters {
        &self.world.integration_parameters
    }
}

/// A URDF of `origin` that does not fit the robot.
fn unfit(origin: &str, fault: UnfitUrdf) -> PlantError {
    PlantBuildError::Unfit {
        origin: origin.to_string(),
        fault,
    }
    .into()
}

/// The URDF joint coordinates of the initial state, from the analytic inverse kinematics, and
/// their rates by central differences along x_dot.
fn start_coordinates(
    m: &UrdfModel,
    cfg: &RapierConfig,
    origin: &str,
) -> Result<(Vec<f64>, Vec<f64>), PlantError> {
    let model = RobotModel::new(cfg.params, Variant::Exact);
    let coords_at = |x: &Vector4<f64>| -> Result<Vec<f64>, PlantError> {
        let mut data = ModelData::new();
        update_kinematics(&model, &mut data, x, &Vector4::zeros());
        check_strokes(&model, &data.q)?;
        m.coordinates(&joint_positions(&model, &data))
            .map_err(|e| unfit(origin, e.into()))
    };
    let (x0, xd0) = (cfg.initial.x, cfg.initial.xd);
    let q = coords_at(&x0)?;
    let mut qd = vec![0.0; q.len()];
    if xd0 != Vector4::zeros() {
        let h = 1e-6;
        let (plus, minus) = (coords_at(&(x0 + xd0 * h))?, coords_at(&(x0 - xd0 * h))?);
        for (v, (p, n)) in qd.iter_mut().zip(plus.iter().zip(&minus)) {
            *v = (p - n) / (2.0 * h);
        }
    }
    Ok((q, qd))
}

/// The four actuated prismatic joints, in the order of [`ACTUATED_LINKS`].
fn sliders(m: &UrdfModel, built: &build::Built, origin: &str) -> Result<[Slider; 4], PlantError> {
    let fail = |fault: UnfitUrdf| unfit(origin, fault);
    let mut sliders = Vec::with_capacity(4);
    for (i, name) in ACTUATED_LINKS.iter().enumerate() {
        let l = m.link_index(name).ok_or_else(|| {
            fail(UnfitUrdf::NoLink {
                link: name.to_string(),
            })
        })?;
        let j = &m.joints[m.links[l].parent_joint.ok_or_else(|| {
            fail(UnfitUrdf::RootLimb {
                link: name.to_string(),
            })
        })?];
        if j.kind != JointKind::Prismatic || built.link_body[j.parent].is_none() {
            return Err(fail(UnfitUrdf::NotPrismatic {
                joint: j.name.clone(),
                limb: LIMB_NAMES[i],
            }));
        }
        let axis = j.axis_in_parent();
        let offset = j.origin.translation.vector.dot(&axis);
        let [lo, hi] = j.limits.ok_or_else(|| {
            fail(UnfitUrdf::NoStroke {
                joint: j.name.clone(),
            })
        })?;
        let parent = built.link_body[j.parent].unwrap();
        let damping = built.slider_damping[m.links[l].parent_joint.unwrap()];
        sliders.push(Slider {
            parent,
            child: built.link_body[l].unwrap(),
            axis_parent: axis,
            stroke: [offset + lo, offset + hi],
            damping,
            needs_sweeps_near_rest: matches!(damping, Some(SliderDamping::Impulse(_)))
                && built.world.bodies[parent].is_dynamic(),
        });
    }
    Ok(sliders.try_into().expect("four sliders"))
}

impl Plant for RapierPlant {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> State {
        self.state
    }

    fn step(&mut self, tau: &Vector4<f64>) -> Result<(), PlantError> {
        crate::plant::interface::check_forces(tau, self.t)?;
        self.apply_events();
        let h = self.dt / self.substeps as f64;
        let mut fr = Vector4::zeros();
        self.telemetry.disturbance = self.disturbance.wrench(self.t);
        for k in 0..self.substeps {
            let near_rest = self.apply_forces(tau, self.t + k as f64 * h, &mut fr);
            self.world
                .integration_parameters
                .num_internal_pgs_iterations = self.pgs[near_rest as usize];
            if k == 0 {
                self.telemetry.friction = fr;
            }
            self.world.step();
            // Rapier disables (and rolls back) a body whose state went non-finite.
            if let Some(&b) = self.world.quarantine().bodies().first() {
                let name = self
                    .body_names
                    .iter()
                    .find(|(h, _)| *h == b)
                    .map_or("?", |(_, n)| n.as_str());
                return Err(PlantError::Diverged {
                    what: format!("the state of link `{name}` (rapier quarantined it)"),
                    t: self.t + (k + 1) as f64 * h,
                });
            }
        }
        self.t += self.dt;
        self.telemetry.tau = *tau;
        self.measure()?;
        self.check()
    }

    fn telemetry(&self) -> Telemetry {
        self.telemetry
    }

    fn link_poses(&self) -> [Isometry3<f64>; 10] {
        std::array::from_fn(|k| from_pose(self.world.bodies[self.link_bodies[k]].position()))
    }
}
