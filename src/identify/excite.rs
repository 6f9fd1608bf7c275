//! Excitation trajectories for identification (docs/excitation.md): the coefficients of a
//! Fourier trajectory ([`Fourier`]) chosen to minimise the condition number of the base
//! regressor along the sampled path ([`super::base_regressor_condition`]), inside the strokes
//! with a margin, away from the yaw singularity (cond(J) bounded), and within the speed and
//! acceleration a real actuator has ([`DesignLimits`]). The optimiser is
//! [`super::excite_search`].

use nalgebra::Vector4;

use super::base::BaseParameters;
use crate::robot::parameter_groups::EstimateSet;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::excite_search::{minimise, no_worse, Score};
use crate::plant::imperfections::Friction;
use crate::robot::checks::condition_number;
use crate::robot::kinematics::{limb_accelerations, update_kinematics};
use crate::robot::{ModelData, RobotModel};
use crate::trajectory::{Fourier, Reference, MAX_HARMONICS};

/// What an electric linear actuator of this size does, and the margins the design keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignLimits {
    /// Kept from either end of every stroke (m).
    pub stroke_margin: f64,
    /// |q_dot| of every limb (m/s).
    pub max_limb_speed: f64,
    /// |q_dd| of every limb (m/s^2).
    pub max_limb_acceleration: f64,
    /// cond(J) along the path: at phi_z = 0 J is singular (the yaw singularity); cond(J) grows
    /// as 1 / |phi_z|. Limb-length noise reaches the forces through the limb-space mass matrix
    /// J^-T M J^-1, i.e. as cond(J)^2 in the yaw: this bound is what the identification can
    /// afford (docs/excitation.md, Limits), |phi_z| above about 18 deg.
    pub max_jacobian_condition: f64,
    /// |w . u1| of every leg (the U joints' singularity is at 1).
    pub max_u_joint_cos: f64,
}

/// The design's limits (docs/excitation.md, Limits).
pub const DESIGN_LIMITS: DesignLimits = DesignLimits {
    stroke_margin: 0.01,
    max_limb_speed: 0.1,
    max_limb_acceleration: 1.0,
    max_jacobian_condition: 120.0,
    max_u_joint_cos: 0.9,
};

/// Centre pose of a design that gives none, [z (m), phi (deg)]: mid-stroke limbs, yaw well
/// away from 0 (cond(J) about 90).
pub const DEFAULT_CENTRE: [f64; 4] = [0.32, 0.0, 0.0, -25.0];
/// Samples of the path per second for the design (the written scenario records at 1 kHz).
pub const DESIGN_SAMPLE_RATE: f64 = 50.0;

/// The design's inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct ExciteSettings {
    /// Length of the trajectory (s).
    pub duration: f64,
    pub harmonics: usize,
    /// Base frequency f (Hz).
    pub base_frequency: f64,
    /// Each window ramp (s).
    pub ramp: f64,
    /// x_0 in SI units (m, rad).
    pub centre: Vector4<f64>,
    pub seed: u64,
    /// Cost evaluations the optimiser may spend.
    pub evaluations: usize,
    pub limits: DesignLimits,
    /// What the identification will estimate: the design separates these.
    pub set: EstimateSet,
}

impl Default for ExciteSettings {
    fn default() -> Self {
        let c = DEFAULT_CENTRE;
        Self {
            duration: 20.0,
            harmonics: 8,
            base_frequency: 0.5,
            ramp: 1.0,
            centre: Vector4::new(
                c[0],
                c[1].to_radians(),
                c[2].to_radians(),
                c[3].to_radians(),
            ),
            seed: 1,
            evaluations: 2000,
            limits: DESIGN_LIMITS,
            set: EstimateSet::DEFAULT,
        }
    }
}

/// The worst values along a sampled path.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathExtremes {
    /// Smallest distance of a limb to either end of its stroke (m; negative outside).
    pub stroke_clearance: f64,
    pub max_limb_speed: f64,
    pub max_limb_acceleration: f64,
    pub max_jacobian_condition: f64,
    pub max_u_joint_cos: f64,
}

impl PathExtremes {
    /// The first limit the path breaks, named with its value and the limit.
    pub fn broken(&self, limits: &DesignLimits) -> Option<String> {
        use crate::config::number_text as n;
        if self.stroke_clearance < limits.stroke_margin {
            return Some(format!(
                "stroke clearance {} m, below the margin {} m",
                n(self.stroke_clearance),
                n(limits.stroke_margin)
            ));
        }
        [
            (
                "limb speed",
                self.max_limb_speed,
                limits.max_limb_speed,
                "m/s",
            ),
            (
                "limb acceleration",
                self.max_limb_acceleration,
                limits.max_limb_acceleration,
                "m/s^2",
            ),
            (
                "cond(J)",
                self.max_jacobian_condition,
                limits.max_jacobian_condition,
                "",
            ),
            (
                "U-joint |cos|",
                self.max_u_joint_cos,
                limits.max_u_joint_cos,
                "",
            ),
        ]
        .into_iter()
        .find(|(_, v, lim, _)| v.is_nan() || v > lim)
        .map(|(what, v, lim, unit)| format!("{what} {} {unit}, above the limit {}", n(v), n(lim)))
    }

    /// Sum of the relative exceedances of `limits` (0 when every limit holds).
    pub fn violation(&self, limits: &DesignLimits) -> f64 {
        let over = |v: f64, lim: f64| ((v - lim) / lim).max(0.0);
        let v = ((limits.stroke_margin - self.stroke_clearance) / limits.stroke_margin).max(0.0)
            + over(self.max_limb_speed, limits.max_limb_speed)
            + over(self.max_limb_acceleration, limits.max_limb_acceleration)
            + over(
                self.max_jacobian_condition.min(1e12),
                limits.max_jacobian_condition,
            )
            + over(self.max_u_joint_cos, limits.max_u_joint_cos);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    }
}

/// A designed trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub fourier: Fourier,
    /// cond of the base regressor along the path at the design samples ([`design_times`]).
    pub condition: f64,
    /// The worst values along the path sampled at 1 kHz.
    pub extremes: PathExtremes,
    pub evaluations: usize,
}

/// A design that cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ExciteError {
    #[error("{0}")]
    Settings(String),
    #[error("the base parameters of the robot cannot be found: {0}")]
    Base(String),
    #[error("no admissible start: even at rest at the centre the path breaks a limit: {0}")]
    NoStart(String),
}

/// Most samples of a design path: the cost is a QR of 4 rows per sample, so this bounds an
/// evaluation's time whatever the duration (20 s at [`DESIGN_SAMPLE_RATE`]).
pub const MAX_DESIGN_SAMPLES: usize = 1000;

/// Longest design (s). The default's top harmonic (4 Hz) is sampled 12 times a period over
/// 20 s, so a peak between samples is missed by under 4 %; longer designs sample it more
/// coarsely, and the written path is checked again at the control rate.
pub const MAX_DESIGN_DURATION: f64 = 60.0;

/// The sample times of the design: [`DESIGN_SAMPLE_RATE`] over [0, duration] (fewer past
/// [`MAX_DESIGN_SAMPLES`]), both ends.
pub fn design_times(duration: f64) -> Vec<f64> {
    let n = (duration * DESIGN_SAMPLE_RATE)
        .ceil()
        .clamp(1.0, MAX_DESIGN_SAMPLES as f64) as usize;
    (0..=n).map(|k| duration * k as f64 / n as f64).collect()
}

/// The references at `times` into `samples` (x, x_dot, x_dd) and the path's extremes.
pub fn sample_path(
    model: &RobotModel,
    data: &mut ModelData,
    at: impl Fn(f64) -> Reference,
    times: &[f64],
    samples: &mut Vec<(Vector4<f64>, Vector4<f64>, Vector4<f64>)>,
) -> PathExtremes {
    samples.clear();
    let mut e = PathExtremes {
        stroke_clearance: f64::INFINITY,
        ..Default::default()
    };
    for &t in times {
        let r = at(t);
        samples.push((r.x, r.xd, r.xdd));
        update_kinematics(model, data, &r.x, &r.xd);
        let qdd = limb_accelerations(data, &r.xdd);
        for i in 0..4 {
            let [lo, hi] = model.stroke[i];
            let q = data.q[i];
            e.stroke_clearance = e.stroke_clearance.min((q - lo).min(hi - q));
            e.max_limb_speed = e.max_limb_speed.max(data.qd[i].abs());
            e.max_limb_acceleration = e.max_limb_acceleration.max(qdd[i].abs());
        }
        for leg in &data.legs {
            e.max_u_joint_cos = e.max_u_joint_cos.max(leg.cos_u.abs());
        }
        let c = condition_number(&data.jac);
        e.max_jacobian_condition =
            e.max_jacobian_condition
                .max(if c.is_nan() { f64::INFINITY } else { c });
    }
    e
}

/// Scale of the normalised coefficients per axis (m/s, rad/s): the optimiser works on
/// a_il / scale_i, so a unit step moves every axis comparably.
fn axis_scale(i: usize) -> f64 {
    if i == 0 {
        0.01
    } else {
        5f64.to_radians()
    }
}

/// Writes the normalised parameters `p` (per axis: H a's, then H b's) into `f`.
fn set_coefficients(f: &mut Fourier, p: &[f64]) {
    let h = f.harmonics;
    for i in 0..4 {
        for l in 0..h {
            f.a[i][l] = axis_scale(i) * p[i * 2 * h + l];
            f.b[i][l] = axis_scale(i) * p[i * 2 * h + h + l];
        }
    }
}

impl ExciteSettings {
    /// Checks the settings; a message names the flag and its allowed range.
    pub fn validate(&self) -> Result<(), ExciteError> {
        let bad = |m: String| Err(ExciteError::Settings(m));
        if !(self.duration >= 4.0 * self.ramp && self.duration <= MAX_DESIGN_DURATION) {
            return bad(format!(
                "--duration is {}; allowed range [{}, {MAX_DESIGN_DURATION}] s (four window ramps \
                 of {} s at least; at most as long as the design samples resolve the motion)",
                self.duration,
                4.0 * self.ramp,
                self.ramp
            ));
        }
        if !(1..=MAX_HARMONICS).contains(&self.harmonics) {
            return bad(format!(
                "--harmonics is {}; allowed range [1, {MAX_HARMONICS}]",
                self.harmonics
            ));
        }
        if !(1..=1_000_000).contains(&self.evaluations) {
            return bad(format!(
                "--evaluations is {}; allowed range [1, 1000000]",
                self.evaluations
            ));
        }
        Ok(())
    }

    /// The series with every coefficient zero.
    fn at_rest(&self) -> Fourier {
        Fourier::at_rest(
            self.centre,
            self.base_frequency,
            self.harmonics,
            self.duration,
            self.ramp,
        )
    }
}

/// The cost the design minimises, behind one function: cond of the column-scaled base
/// regressor along the samples.
fn excitation_cost(
    base: &BaseParameters,
    model: &RobotModel,
    samples: &[(Vector4<f64>, Vector4<f64>, Vector4<f64>)],
) -> f64 {
    base.condition(model, samples, Friction::default().coulomb_velocity)
}

/// Independent searches a design splits its evaluations over.
pub const RESTARTS: usize = 4;

/// A random direction of normalised coefficients, halved until every limit holds (the zero
/// series always does: the robot rests at the centre); `None` if 60 halvings do not suffice.
fn admissible_start(
    n: usize,
    rng: &mut ChaCha8Rng,
    score: &mut impl FnMut(&[f64]) -> Score,
) -> Option<Vec<f64>> {
    let mut p: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
    for _ in 0..60 {
        if score(&p).0 == 0.0 {
            return Some(p);
        }
        p.iter_mut().for_each(|v| *v *= 0.5);
    }
    None
}

/// Designs the excitation trajectory: deterministic for the settings (the seed included).
pub fn design(model: &RobotModel, s: &ExciteSettings) -> Result<Design, ExciteError> {
    s.validate()?;
    let base = BaseParameters::structural_of(model, Friction::default().coulomb_velocity, s.set)
        .map_err(|e| ExciteError::Base(e.to_string()))?;
    let times = design_times(s.duration);
    let mut data = ModelData::new();
    let mut samples = Vec::with_capacity(times.len());
    let mut f = s.at_rest();
    let mut score = |p: &[f64]| -> Score {
        set_coefficients(&mut f, p);
        let ext = sample_path(model, &mut data, |t| f.eval(t), &times, &mut samples);
        let v = ext.violation(&s.limits);
        if v > 0.0 {
            (v, f64::INFINITY)
        } else {
            (0.0, excitation_cost(&base, model, &samples))
        }
    };
    // The (1+1) strategy stalls where a limit binds (the speed bound does): independent
    // restarts from other random starts, the best kept, use the budget better than one long run.
    let per_run = (s.evaluations / RESTARTS).max(1);
    let mut best: Option<(Vec<f64>, Score)> = None;
    for k in 0..RESTARTS.min(s.evaluations) as u64 {
        let mut rng =
            ChaCha8Rng::seed_from_u64(s.seed.wrapping_mul(RESTARTS as u64).wrapping_add(k));
        let Some(start) = admissible_start(8 * s.harmonics, &mut rng, &mut score) else {
            continue;
        };
        let rms = (start.iter().map(|v| v * v).sum::<f64>() / start.len() as f64).sqrt();
        let r = minimise(start, 0.3 * rms, per_run, rng.next_u64(), &mut score);
        if best
            .as_ref()
            .is_none_or(|b| no_worse(r.score, b.1) && r.score != b.1)
        {
            best = Some((r.best, r.score));
        }
    }
    let Some((best, _)) = best else {
        // Halved 60 times a start is the robot at rest at the centre: that breaks the limit.
        let rest = s.at_rest();
        let at_rest = sample_path(model, &mut data, |t| rest.eval(t), &times, &mut samples);
        return Err(ExciteError::NoStart(
            at_rest.broken(&s.limits).unwrap_or_else(|| {
                "every random start, halved 60 times, still breaks a limit".into()
            }),
        ));
    };
    let mut fourier = s.at_rest();
    set_coefficients(&mut fourier, &best);
    sample_path(model, &mut data, |t| fourier.eval(t), &times, &mut samples);
    let condition = excitation_cost(&base, model, &samples);
    // The worst values reported are those at the control rate, not only at the design samples.
    let fine: Vec<f64> = (0..=(s.duration * 1e3).round() as usize)
        .map(|k| (k as f64 * 1e-3).min(s.duration))
        .collect();
    let extremes = sample_path(model, &mut data, |t| fourier.eval(t), &fine, &mut samples);
    Ok(Design {
        fourier,
        condition,
        extremes,
        evaluations: per_run * RESTARTS.min(s.evaluations),
    })
}
