//! `upsps-twin identify` as a library call: a measured run in, the identified robot, friction,
//! base parameters with standard deviations, the distribution of the physical parameters, and
//! the predicted forces out (docs/identification.md).

use nalgebra::{DMatrix, DVector, Vector4};
use serde::Serialize;

use super::base::BaseParameters;
use super::estimate::{fit, least_squares, predict, rms_rel_residual, stack, Fit, Stacked};
use super::measured::{MeasuredError, MeasuredRun, Samples};
use super::physical::{
    clamp_friction, distribution, fill, friction_of, make_consistent, nominal_theta, to_params,
    Distribution,
};
use super::regressor::{LimbFriction, Theta, COULOMB, N_FRICTION, N_INERTIAL};
use crate::robot::{RobotModel, RobotParams, Variant};

/// What the identification needs besides the run.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// The model variant the regressor uses.
    pub variant: Variant,
    /// tanh smoothing velocity of the Coulomb term (m/s), as the plant's friction.
    pub coulomb_velocity: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            variant: Variant::Exact,
            coulomb_velocity: crate::plant::imperfections::Friction::default().coulomb_velocity,
        }
    }
}

/// Everything identified from one run.
#[derive(Debug, Clone)]
pub struct Identified {
    pub fit: Fit,
    /// The full standard parameters (nominal fill, consistent).
    pub theta: Theta,
    /// The robot file of `theta`; it passes the robot checks.
    pub params: RobotParams,
    pub friction: LimbFriction,
    /// What the consistency projection changed (empty: the raw estimate was consistent).
    pub projected: Vec<String>,
    pub distribution: Distribution,
    /// The samples used and the forces `theta` predicts along them.
    pub samples: Samples,
    pub predicted: Vec<Vector4<f64>>,
    /// RMS force residual / RMS force of `theta` (after any projection) on this run: the same
    /// measure [`validate`] takes on another run. The unconstrained fit's is `fit`'s.
    pub rms_rel_residual: f64,
    pub coulomb_velocity: f64,
}

/// Identifies the robot from `run` with the geometry and the fill of `nominal`.
pub fn identify(
    run: &MeasuredRun,
    nominal: &RobotParams,
    opts: &IdentifyOptions,
) -> Result<Identified, MeasuredError> {
    let model = RobotModel::new(nominal, opts.variant);
    let vc = opts.coulomb_velocity;
    let samples = run.samples(&model)?;
    let base = BaseParameters::structural(&model, vc)
        .map_err(|e| MeasuredError::new(&run.source, format!("nominal robot: {e}")))?;
    let stacked = stack(&model, &samples, vc, &run.source)?;
    let fit = fit(&stacked, &base, &run.source)?;
    let mut theta = fill(&base, fit.beta.as_slice(), &nominal_theta(nominal));
    let mut projected = make_consistent(&mut theta, nominal);
    if !projected.is_empty() {
        refit_friction(&stacked, &mut theta, &fit);
        projected.extend(clamp_friction(&mut theta));
    }
    let params = to_params(&theta, nominal);
    params
        .validate("identified robot")
        .map_err(|e| MeasuredError::new(&run.source, e.to_string()))?;
    let predicted = predict(&stacked, &theta);
    Ok(Identified {
        rms_rel_residual: rms_rel_residual(&samples.tau, &predicted),
        distribution: distribution(&fit, &theta),
        friction: friction_of(&theta),
        fit,
        theta,
        params,
        projected,
        samples,
        predicted,
        coulomb_velocity: vc,
    })
}

/// After a projection of the inertial parameters, the friction columns (always independent)
/// are refitted by WLS to what the projected inertial part leaves.
fn refit_friction(stacked: &Stacked, theta: &mut Theta, fit: &Fit) {
    let wi = stacked.w.columns(0, N_INERTIAL);
    let ti = DVector::from_column_slice(&theta.as_slice()[..N_INERTIAL]);
    let rest = &stacked.tau - wi * ti;
    let mut wf: DMatrix<f64> = stacked.w.columns(COULOMB, N_FRICTION).into_owned();
    let mut y = rest;
    for r in 0..y.len() {
        let s = 1.0 / fit.noise_std[r % 4];
        wf.row_mut(r).scale_mut(s);
        y[r] *= s;
    }
    if let Some(sol) = least_squares(&wf, &y) {
        for j in 0..N_FRICTION {
            theta[COULOMB + j] = sol.x[j];
        }
    }
}

/// RMS force residual / RMS force of `identified` on another run.
pub fn validate(
    identified: &Identified,
    other: &MeasuredRun,
    variant: Variant,
) -> Result<f64, MeasuredError> {
    let model = RobotModel::new(&identified.params, variant);
    let samples = other.samples(&model)?;
    let stacked = stack(&model, &samples, identified.coulomb_velocity, &other.source)?;
    Ok(rms_rel_residual(
        &samples.tau,
        &predict(&stacked, &identified.theta),
    ))
}

/// One base parameter in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaseParameterReport {
    pub name: String,
    pub value: f64,
    pub std: f64,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub input: String,
    pub samples: usize,
    pub sampling_period_s: f64,
    pub resampled: bool,
    pub cutoff_hz: Option<f64>,
    pub coulomb_velocity_m_per_s: f64,
    /// The platform and everything rigidly fixed to it (kg).
    pub platform_mass_kg: f64,
    /// Platform frame, from A0 (m).
    pub platform_com_m: [f64; 3],
    pub platform_inertia_com_kg_m2: [[f64; 3]; 3],
    pub limb_coulomb_n: [f64; 4],
    pub limb_viscous_ns_per_m: [f64; 4],
    pub limb_offset_n: [f64; 4],
    pub noise_std_n: [f64; 4],
    pub base_parameters: Vec<BaseParameterReport>,
    pub regressor_condition: f64,
    /// Of the identified (consistent) model written out, as the validation residual.
    pub rms_rel_residual: f64,
    /// Of the unconstrained base-parameter fit, before the consistency projection.
    pub fit_rms_rel_residual: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_rms_rel_residual: Option<f64>,
    pub consistency_projection: Vec<String>,
    pub robot_distribution: Distribution,
}

impl Identified {
    pub fn report(&self, input: &str, cutoff_hz: Option<f64>, validation: Option<f64>) -> Report {
        let p = &self.params.platform;
        let base_parameters = (0..self.fit.beta.len())
            .map(|a| BaseParameterReport {
                name: self.fit.base.name(a),
                value: self.fit.beta[a],
                std: self.fit.cov[(a, a)].max(0.0).sqrt(),
            })
            .collect();
        Report {
            input: input.to_string(),
            samples: self.samples.len(),
            sampling_period_s: self.samples.dt,
            resampled: self.samples.resampled,
            cutoff_hz,
            coulomb_velocity_m_per_s: self.coulomb_velocity,
            platform_mass_kg: p.mass,
            platform_com_m: p.com,
            platform_inertia_com_kg_m2: p.inertia,
            limb_coulomb_n: self.friction.coulomb,
            limb_viscous_ns_per_m: self.friction.viscous,
            limb_offset_n: self.friction.offset,
            noise_std_n: self.fit.noise_std,
            base_parameters,
            regressor_condition: self.fit.condition,
            rms_rel_residual: self.rms_rel_residual,
            fit_rms_rel_residual: self.fit.rms_rel_residual,
            validation_rms_rel_residual: validation,
            consistency_projection: self.projected.clone(),
            robot_distribution: self.distribution.clone(),
        }
    }

    /// `identified.toml`: a complete robot file.
    pub fn robot_toml(&self, input: &str) -> String {
        let mut p = self.params.clone();
        p.name = format!("{} (identified from {input})", p.name);
        format!(
            "# Identified by `upsps-twin identify` from {input} (docs/identification.md).\n{}",
            toml::to_string(&p).expect("robot parameters serialise")
        )
    }

    /// `identified_friction.toml`: the scenario's `[friction]` section, per limb.
    pub fn friction_toml(&self) -> String {
        let f = &self.friction;
        let arr = |v: &[f64; 4]| {
            let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
            format!("[{}]", s.join(", "))
        };
        format!(
            "# Identified per-limb friction (docs/identification.md); a scenario fragment.\n\
             # Force offsets, not a scenario key: {}\n\
             [friction]\nenabled = true\ncoulomb = {}\ncoulomb_velocity = {:?}\nviscous = {}\n",
            arr(&f.offset),
            arr(&f.coulomb),
            self.coulomb_velocity,
            arr(&f.viscous)
        )
    }
}
