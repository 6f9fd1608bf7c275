//! The online estimator of a run (docs/online.md): each control period it takes what a robot
//! measures, the limb lengths (after the sensor's noise) and the force it commanded, filters
//! them causally, finds the pose by forward kinematics, evaluates the regressor of the offline
//! identification ([`crate::robot::regressor`]) and updates the parameters it follows. The
//! forces of the parameters it does not follow (the legs, and what `estimate` leaves out) are
//! the prior's and are taken out first, as the offline fit does. Its copy for the controller is
//! made physically consistent and passed through the [`Guard`]. No allocation per update.

use nalgebra::{Matrix3, Vector3, Vector4};

use super::causal_filter::{self, CausalSignals};
use super::guard::Guard;
use super::parameter_filter::{Checkpoint, OnlineBlock, OnlineVector, ParameterFilter, N_ONLINE};
use super::sample::EstimateSample;
use super::settings::EstimatorConfig;
use super::significance::{Significance, GROUPS};
use crate::control::ctc::{FrictionCompensation, RateSource};
use crate::control::online_model::OnlineModel;
use crate::robot::forward_kinematics::solve_limb_lengths;
use crate::robot::kinematics::{limb_accelerations, update_kinematics};
use crate::robot::parameter_groups::Group;
use crate::robot::params::COM_BODY_MULTIPLE;
use crate::robot::regressor::{
    friction_columns, inertia_from_vec, inertia_to_vec, pseudo_inertia, regressor_at_kinematics,
    set_pseudo_inertia, theta_from_params, LimbFriction, RegressorBlock, Theta, COULOMB,
    PSEUDO_INERTIA_FLOOR,
};
use crate::robot::{ModelData, RobotModel, RobotParams};

/// A reopened variance as a fraction of the start bound's: just inside it, so that what was
/// handed on stays handed on.
const CHANGE_REOPEN: f64 = 0.99;
/// Filter delays after a detected change before another can be detected.
const CHANGE_QUIET_DELAYS: f64 = 10.0;
/// The sampled loop's error mode nearest -1 is kept within this radius on a model heavier than
/// the robot by the tolerance (docs/online.md, The stability margin).
const NYQUIST_RADIUS: f64 = 0.99;

/// The regressor column of each online parameter: the platform's ten, then the Coulomb and
/// viscous columns of the four limbs.
pub const ONLINE_COLUMNS: [usize; N_ONLINE] = {
    let mut c = [0; N_ONLINE];
    let mut j = 0;
    while j < N_ONLINE {
        c[j] = if j < 10 { j } else { COULOMB + j - 10 };
        j += 1;
    }
    c
};

/// Everything of a run the estimator needs besides its section.
pub struct EstimatorInput<'a> {
    /// The controller's robot: the prior, and the kinematics the estimator inverts.
    pub robot: &'a RobotParams,
    pub model: RobotModel,
    /// The controller's friction compensation: the friction prior (none: zero).
    pub friction: Option<FrictionCompensation>,
    /// A pose near the start (the reference's), where forward kinematics begins.
    pub start_pose: Vector4<f64>,
    pub control_period: f64,
    /// Whether the controller takes the estimate (`[controller] model = "online"`).
    pub hand_on: bool,
}

pub struct OnlineEstimator {
    model: RobotModel,
    data: ModelData,
    signals: CausalSignals,
    filter: ParameterFilter,
    guard: Guard,
    /// All parameters at the prior, with the online ones zeroed: the forces taken out.
    fixed: Theta,
    y_full: RegressorBlock,
    x: Vector4<f64>,
    coulomb_velocity: f64,
    max_com: f64,
    mass_floor: f64,
    hand_on: bool,
    prior: OnlineVector,
    /// A parameter is handed on once its std is below this (the prior's std x start_fraction).
    start_std: OnlineVector,
    inertia_margin: f64,
    inertia_tolerance: f64,
    control_period: f64,
    friction_rates: RateSource,
    /// The prior's inertia about the centre of mass (kg m^2).
    prior_inertia: Matrix3<f64>,
    /// The latest consistent copy of the estimate, and its controller view once handed on.
    consistent: OnlineVector,
    handed: OnlineModel,
    sample: EstimateSample,
    change: ChangeDetector,
    significance: Significance,
}

/// A payload change seen in the innovation (docs/online.md, Changes): its exponential average
/// over `change_time` leaves `change_threshold` on some limb. The payload's variances are then
/// reopened to just below their start bound, so the estimate follows the change within a few
/// filter delays, instead of the random walk's slow drift, and stays handed on.
#[derive(Debug, Clone)]
struct ChangeDetector {
    average: Vector4<f64>,
    gain: f64,
    threshold: f64,
    /// The payload's variances a change reopens (0 for friction: a payload leaves it).
    reopen: OnlineVector,
    /// No second detection before this time (s): the estimate has to settle first.
    quiet_until: f64,
    quiet: f64,
    /// Changes detected, and when the last one was.
    count: u32,
    last: Option<f64>,
    /// The recursion's state at two past instants, one `lag` apart: a change is undone back to
    /// the older, which predates its onset (docs/online.md, Changes).
    checkpoints: [Checkpoint; 2],
    next_checkpoint: f64,
    /// When the payload's variances are reopened a second time: one `lag` after a detection,
    /// once the causal filter's transition between the two payloads has passed.
    again_at: Option<f64>,
    lag: f64,
}

impl ChangeDetector {
    /// Takes this period's checkpoint when one is due.
    fn keep(&mut self, t: f64, filter: &ParameterFilter) {
        if t >= self.next_checkpoint {
            self.checkpoints = [self.checkpoints[1], filter.checkpoint()];
            self.next_checkpoint = t + self.lag;
        }
    }

    /// Whether this period's innovation completes a change.
    fn push(&mut self, t: f64, innovation: &Vector4<f64>) -> bool {
        self.average += (innovation - self.average) * self.gain;
        if t < self.quiet_until || self.average.amax() <= self.threshold {
            return false;
        }
        self.average = Vector4::zeros();
        self.quiet_until = t + self.quiet;
        self.count += 1;
        self.last = Some(t);
        true
    }
}

impl OnlineEstimator {
    pub fn new(config: &EstimatorConfig, input: EstimatorInput) -> Self {
        let friction = input.friction.unwrap_or_default();
        let prior = theta_from_params(
            input.robot,
            &LimbFriction {
                coulomb: friction.coulomb,
                viscous: friction.viscous,
                offset: [0.0; 4],
            },
        );
        let set = config.set();
        let (mean, std) = prior_of(config, input.robot, &prior, input.friction.as_ref());
        let estimated = OnlineVector::from_fn(|j, _| {
            let on = set.contains(Group::of_column(ONLINE_COLUMNS[j]));
            if on {
                1.0
            } else {
                0.0
            }
        });
        let std_est = std.component_mul(&estimated);
        let mut fixed = prior;
        for c in ONLINE_COLUMNS {
            fixed[c] = 0.0;
        }
        let dt = input.control_period;
        let filter = ParameterFilter::new(
            config.kind,
            mean,
            std_est,
            std_est * (config.drift * dt.sqrt()),
            config.forgetting,
            config.covariance_floor,
            config.force_noise_std,
        );
        let guard = Guard::new(mean, &std, config.max_rate, dt);
        let handed = online_model(&mean);
        let start = filter.checkpoint();
        let mut e = Self {
            model: input.model,
            data: ModelData::new(),
            signals: CausalSignals::new(config.cutoff, dt),
            filter,
            guard,
            fixed,
            y_full: RegressorBlock::zeros(),
            x: input.start_pose,
            coulomb_velocity: friction.coulomb_velocity,
            max_com: COM_BODY_MULTIPLE * input.robot.platform.radius,
            mass_floor: 1e-3 * input.robot.platform.mass,
            hand_on: input.hand_on,
            prior: mean,
            start_std: std * config.start_fraction,
            inertia_margin: config.inertia_margin,
            inertia_tolerance: config.inertia_tolerance,
            control_period: dt,
            friction_rates: config.friction_rates,
            prior_inertia: input.robot.platform_inertia(),
            consistent: mean,
            handed,
            sample: EstimateSample::default(),
            significance: Significance::default(),
            change: ChangeDetector {
                average: Vector4::zeros(),
                gain: (dt / config.change_time).min(1.0),
                threshold: config.change_threshold,
                reopen: OnlineVector::from_fn(|j, _| {
                    let s = CHANGE_REOPEN * std[j] * config.start_fraction * estimated[j];
                    if j < 10 {
                        s * s
                    } else {
                        0.0
                    }
                }),
                quiet_until: 0.0,
                quiet: CHANGE_QUIET_DELAYS * causal_filter::estimator_delay(config.cutoff, dt),
                count: 0,
                last: None,
                checkpoints: [start; 2],
                next_checkpoint: 0.0,
                again_at: None,
                lag: causal_filter::estimator_delay(config.cutoff, dt) + config.change_time,
            },
        };
        e.sample = e.describe(&mean, Vector4::zeros(), false);
        e
    }

    /// One control period at time t: the limb lengths measured now, the force commanded over
    /// the period that ended and the reference's task rates now. Returns the model to hand the
    /// controller, if any.
    pub fn update(
        &mut self,
        t: f64,
        q: &Vector4<f64>,
        last_tau: &Vector4<f64>,
        xd_desired: &Vector4<f64>,
    ) -> Option<&OnlineModel> {
        let out = self.regress(t, q, last_tau, xd_desired);
        // From the raw state: the projection of a poorly determined parameter (the centre of
        // mass's height on a move without tilt) must not move the well-determined ones.
        let target = out.as_ref().map(|_| self.target());
        let ready = self.filter.std(0) <= self.start_std[0];
        let live = self.guard.step(t, target.as_ref(), ready);
        let residual = match out {
            Some((c, innovation)) => {
                self.consistent = c;
                // Only a change of what was learnt counts: not the start-up's convergence.
                let learnt = self
                    .guard
                    .started_at
                    .is_some_and(|s| t >= s + self.change.quiet);
                if learnt && self.change.push(t, &innovation) {
                    // What the filter learnt between the change's onset and its detection
                    // mixes the two payloads, and the friction, whose variance is small, keeps
                    // it: undone, before the payload's variance is reopened.
                    self.filter.restore(&self.change.checkpoints[0]);
                    self.filter.reopen(&self.change.reopen);
                    self.guard.unlimited_until = self.change.quiet_until;
                    self.change.again_at = Some(t + self.change.lag);
                }
                // The first reopening's variance is spent on samples the causal filter still
                // mixes from both payloads: reopened once more when they have passed.
                if self.change.again_at.is_some_and(|a| t >= a) {
                    self.change.again_at = None;
                    self.filter.reopen(&self.change.reopen);
                }
                self.change.keep(t, &self.filter);
                innovation
            }
            None => Vector4::zeros(),
        };
        self.sample = self.describe(&self.consistent, residual, live);
        if live && self.hand_on {
            self.handed = online_model(&self.guard.handed);
            self.handed.max_kd = self.max_kd();
            Some(&self.handed)
        } else {
            None
        }
    }

    /// The regression of this period: the consistent copy of the estimate and the innovation,
    /// or `None` when no update was made (warm-up, forward kinematics or the regressor failed).
    fn regress(
        &mut self,
        t: f64,
        q: &Vector4<f64>,
        last_tau: &Vector4<f64>,
        xd_desired: &Vector4<f64>,
    ) -> Option<(OnlineVector, Vector4<f64>)> {
        let s = self.signals.push(q, last_tau, xd_desired)?;
        // The Newton iteration leaves the kinematics at x in `data`, J included.
        let x = solve_limb_lengths(&self.model, &mut self.data, &s.q, &self.x).ok()?;
        self.x = x;
        let lu = self.data.jac.lu();
        let xd = lu.solve(&s.qd)?;
        update_kinematics(&self.model, &mut self.data, &x, &xd);
        let bias = limb_accelerations(&self.data, &Vector4::zeros());
        let xdd = lu.solve(&(s.qdd - bias))?;
        let vc = self.coulomb_velocity;
        let (model, data, y_full) = (&self.model, &self.data, &mut self.y_full);
        regressor_at_kinematics(model, data, &xdd, vc, y_full).ok()?;
        // The friction columns at the reference's limb rates, when asked: free of the noise that
        // shrinks the steep Coulomb term (errors in variables), wrong while the robot is off its
        // reference (docs/online.md, The causal filter).
        if self.friction_rates == RateSource::Desired {
            friction_columns(y_full, &(data.jac * s.xd_desired), vc);
        }
        let mut y = s.tau - *y_full * self.fixed;
        // For the quiet span after a change the friction is held: the filter's transition from
        // one payload's forces to the other's is the payload's to explain (docs/online.md,
        // Changes). A reopened payload has no covariance with the friction, so zero columns
        // leave the friction and its covariance as they are.
        let hold = self.change.last.is_some() && t < self.change.quiet_until;
        if hold {
            for j in 10..N_ONLINE {
                y -= y_full.column(ONLINE_COLUMNS[j]) * self.filter.theta[j];
            }
        }
        let block = OnlineBlock::from_fn(|r, j| {
            if hold && j >= 10 {
                0.0
            } else {
                y_full[(r, ONLINE_COLUMNS[j])]
            }
        });
        let innovation = self.filter.update(&block, &y)?;
        Some((self.project(&self.filter.theta), innovation))
    }

    /// What the guard steers the controller towards: each of the mass, first moment and
    /// friction of the raw estimate whose std is below its start bound and whose group the
    /// data show away from the prior ([`Significance`]), the prior's value for the rest; the
    /// inertia about the centre of mass the prior's (docs/online.md, The guard: on slow moves
    /// its columns are buried in the differentiated noise, which
    /// biases it towards zero); then its nearest consistent copy. The margin against a model
    /// heavier than the robot is in the gains ([`Self::max_kd`]), not in the parameters.
    fn target(&mut self) -> OnlineVector {
        let raw = self.filter.theta;
        let determined: [bool; N_ONLINE] = std::array::from_fn(|j| {
            !(4..10).contains(&j) && self.filter.std(j) <= self.start_std[j]
        });
        let moved = self
            .significance
            .update(&raw, &self.prior, &self.filter.cov, &determined);
        let mut th = OnlineVector::from_fn(|j, _| {
            let group = GROUPS.iter().position(|g| g.contains(&j));
            if determined[j] && group.is_some_and(|g| moved[g]) {
                raw[j]
            } else {
                self.prior[j]
            }
        });
        let m = th[0];
        let c = Vector3::new(th[1], th[2], th[3]) / m;
        let i_a0 = self.prior_inertia + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
        th.fixed_rows_mut::<6>(4).copy_from(&inertia_to_vec(&i_a0));
        self.project(&th)
    }

    /// The largest Kd with which the sampled loop's mode nearest -1 stays within
    /// [`NYQUIST_RADIUS`] on a model heavier than the robot by the tolerance plus
    /// `inertia_margin` standard deviations of the mass: under zero-order hold that mode is
    /// 1 - r Kd dt for a model r times the robot's (docs/online.md, The stability margin).
    fn max_kd(&self) -> f64 {
        let heavier = self.inertia_tolerance
            + self.inertia_margin * self.filter.std(0) / self.guard.handed[0].max(self.mass_floor);
        (1.0 + NYQUIST_RADIUS) / (self.control_period * (1.0 + heavier))
    }

    /// The nearest physically consistent copy: friction >= 0, mass above a floor, the centre of
    /// mass within [`COM_BODY_MULTIPLE`] platform radii, and the platform's pseudo-inertia's
    /// eigenvalues at least [`PSEUDO_INERTIA_FLOOR`] of its trace (as the offline fit's).
    fn project(&self, raw: &OnlineVector) -> OnlineVector {
        let mut th = *raw;
        for j in 10..N_ONLINE {
            th[j] = th[j].max(0.0);
        }
        th[0] = th[0].max(self.mass_floor);
        let h = Vector3::new(th[1], th[2], th[3]);
        let limit = self.max_com * th[0];
        if h.norm() > limit {
            th.fixed_rows_mut::<3>(1)
                .copy_from(&(h * (limit / h.norm())));
        }
        let mut full = Theta::zeros();
        full.fixed_rows_mut::<10>(0)
            .copy_from(&th.fixed_rows::<10>(0));
        let j = pseudo_inertia(&full);
        let floor = PSEUDO_INERTIA_FLOOR * j.trace().abs().max(1e-12);
        // Every eigenvalue >= floor exactly when J - floor 1 has a Cholesky factor: the cheap
        // test first, the eigendecomposition only for a set that needs clipping.
        if (j - nalgebra::Matrix4::identity() * floor)
            .cholesky()
            .is_none()
        {
            let eig = j.symmetric_eigen();
            let clipped = eig.eigenvalues.map(|l| l.max(floor));
            let d = nalgebra::Matrix4::from_diagonal(&clipped);
            set_pseudo_inertia(
                &mut full,
                &(eig.eigenvectors * d * eig.eigenvectors.transpose()),
            );
            th.fixed_rows_mut::<10>(0)
                .copy_from(&full.fixed_rows::<10>(0));
        }
        th
    }

    /// The recorded view of a (consistent) estimate, with the standard deviations of the raw
    /// state (first order for the centre of mass c = h / m).
    fn describe(&self, th: &OnlineVector, residual: Vector4<f64>, live: bool) -> EstimateSample {
        let m = th[0];
        let p = &self.filter.cov;
        let com = Vector3::new(th[1], th[2], th[3]) / m;
        let com_std = std::array::from_fn(|i| {
            let v = p[(1 + i, 1 + i)] - 2.0 * com[i] * p[(0, 1 + i)] + com[i] * com[i] * p[(0, 0)];
            v.max(0.0).sqrt() / m
        });
        EstimateSample {
            mass: m,
            mass_std: self.filter.std(0),
            com: com.into(),
            com_std,
            coulomb: std::array::from_fn(|i| th[10 + i]),
            coulomb_std: std::array::from_fn(|i| self.filter.std(10 + i)),
            viscous: std::array::from_fn(|i| th[14 + i]),
            viscous_std: std::array::from_fn(|i| self.filter.std(14 + i)),
            residual: residual.into(),
            handed_on: live && self.hand_on,
            started_at: self.guard.started_at,
            changes: self.change.count,
            last_change_at: self.change.last,
        }
    }

    /// What the estimator shows of the latest period (recorded, and the run's final estimate).
    pub fn sample(&self) -> EstimateSample {
        self.sample
    }

    /// The raw state of the recursion (not projected) and its covariance.
    pub fn raw(&self) -> (&OnlineVector, &super::parameter_filter::OnlineMatrix) {
        (&self.filter.theta, &self.filter.cov)
    }
}

/// The prior mean and standard deviation of the online parameters, as the offline prior
/// scales them (docs/identification.md, The prior): mass std, first moment mass std x size,
/// inertia mass std x size^2; Coulomb and viscous per limb.
fn prior_of(
    config: &EstimatorConfig,
    robot: &RobotParams,
    prior: &Theta,
    friction: Option<&FrictionCompensation>,
) -> (OnlineVector, OnlineVector) {
    let (coulomb_std, viscous_std) = config.friction_std(friction);
    let m = config.payload_mass_std.unwrap_or(robot.platform.mass);
    let size = config.payload_size.unwrap_or(robot.platform.radius);
    let mean = OnlineVector::from_fn(|j, _| prior[ONLINE_COLUMNS[j]]);
    let std = OnlineVector::from_fn(|j, _| match j {
        0 => m,
        1..=3 => m * size,
        4..=9 => m * size * size,
        10..=13 => coulomb_std,
        _ => viscous_std,
    });
    (mean, std)
}

/// The controller's view of an online parameter vector: mass, centre of mass, inertia about it.
pub fn online_model(th: &OnlineVector) -> OnlineModel {
    let m = th[0];
    let c = Vector3::new(th[1], th[2], th[3]) / m;
    let i_a0 = inertia_from_vec(&th.as_slice()[4..10]);
    let i_com = i_a0 - (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
    OnlineModel {
        platform_mass: m,
        platform_com: c,
        platform_inertia: i_com,
        coulomb: std::array::from_fn(|i| th[10 + i]),
        viscous: std::array::from_fn(|i| th[14 + i]),
        max_kd: f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Variant;

    fn estimator() -> OnlineEstimator {
        let robot = RobotParams::default();
        OnlineEstimator::new(
            &EstimatorConfig::default(),
            EstimatorInput {
                robot: &robot,
                model: RobotModel::new(&robot, Variant::Exact),
                friction: None,
                start_pose: Vector4::new(0.313, 0.0, 0.0, -0.3),
                control_period: 1e-3,
                hand_on: true,
            },
        )
    }

    #[test]
    fn the_consistent_copy_of_an_unphysical_estimate_is_physical_and_the_prior_is_kept() {
        let e = estimator();
        let prior = *e.raw().0;
        assert_eq!(e.project(&prior), prior, "a consistent set is left alone");
        let mut bad = prior;
        bad[0] = -1.0; // negative mass
        bad[4] = -0.5; // an inertia about A0 no body has
        bad[12] = -3.0; // negative Coulomb friction
        bad[3] = 10.0; // a centre of mass far outside the platform
        let c = e.project(&bad);
        let mut full = Theta::zeros();
        full.fixed_rows_mut::<10>(0)
            .copy_from(&c.fixed_rows::<10>(0));
        assert!(
            pseudo_inertia(&full).symmetric_eigenvalues().min() > 0.0,
            "{c:?}"
        );
        assert!(
            c[0] > 0.0 && c.rows(10, 8).iter().all(|v| *v >= 0.0),
            "{c:?}"
        );
        let model = online_model(&c);
        assert!(model.platform_inertia.symmetric_eigenvalues().min() > 0.0);
        assert!(model.platform_com.norm() <= e.max_com * (1.0 + 1e-9));
        // The handed-on view of the prior is the robot file's platform.
        let robot = RobotParams::default();
        let m = online_model(&prior);
        assert_eq!(m.platform_mass, robot.platform.mass);
        assert!((m.platform_inertia - robot.platform_inertia()).amax() < 1e-15);
    }

    #[test]
    fn a_change_is_a_step_of_the_average_innovation_once_per_quiet_span() {
        let mut d = ChangeDetector {
            average: Vector4::zeros(),
            gain: 0.05,
            threshold: 1.0,
            reopen: OnlineVector::zeros(),
            quiet_until: 0.0,
            quiet: 0.1,
            count: 0,
            last: None,
            checkpoints: [estimator().filter.checkpoint(); 2],
            next_checkpoint: 0.0,
            again_at: None,
            lag: 0.03,
        };
        let dt = 1e-3;
        // 0.9 N held for a second: under the threshold, never a change.
        for k in 0..1000 {
            assert!(!d.push(k as f64 * dt, &Vector4::new(0.0, 0.9, 0.0, 0.0)));
        }
        // A 2 N step on another limb: the average crosses 1 N within 20 periods.
        let found: Vec<usize> = (0..300)
            .filter(|&k| d.push(1.0 + k as f64 * dt, &Vector4::new(0.0, 0.0, -2.0, 0.0)))
            .collect();
        assert_eq!(d.count as usize, found.len());
        // Then 0.1 s quiet each time, the average restarting at 0 and crossing again at once.
        assert!(found.len() == 3 && found[0] < 20, "{found:?}");
        assert!(found.windows(2).all(|w| w[1] - w[0] == 100), "{found:?}");
        assert_eq!(d.last, Some(1.0 + found[2] as f64 * dt));
    }
}
