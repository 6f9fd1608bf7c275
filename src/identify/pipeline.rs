//! `upsps-twin identify` as a library call: a measured run in, the identified robot, friction,
//! base parameters with standard deviations, the distribution of the physical parameters, and
//! the predicted forces out (docs/identification.md).

use nalgebra::{DMatrix, Vector4};
use serde::Serialize;

use super::base::BaseParameters;
use super::coulomb::ColumnRates;
use super::distribution::{distribution, Distribution};
use super::estimate::{self, fit, predict, rms_rel_residual, Fit, FitInput};
use super::measured::{MeasuredError, MeasuredRun, Samples};
use super::physical::{friction_of, to_params};
use super::prior::Prior;
use crate::robot::parameter_groups::{EstimateSet, Group};
use crate::robot::regressor::{LimbFriction, Theta, OFFSET};
use crate::robot::{RobotModel, RobotParams, Variant};

/// What the identification needs besides the run.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// The model variant the regressor uses.
    pub variant: Variant,
    /// tanh smoothing velocity of the Coulomb term (m/s), as the plant's friction.
    pub coulomb_velocity: f64,
    /// What is estimated; the rest is taken from the robot file.
    pub set: EstimateSet,
    pub prior: Prior,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            variant: Variant::Exact,
            coulomb_velocity: crate::plant::imperfections::Friction::default().coulomb_velocity,
            set: EstimateSet::DEFAULT,
            prior: Prior::default(),
        }
    }
}

/// Everything identified from one run.
#[derive(Debug, Clone)]
pub struct Identified {
    pub fit: Fit,
    /// The full standard parameters (the estimated ones fitted, physically consistent).
    pub theta: Theta,
    /// The robot file of `theta`; it passes the robot checks.
    pub params: RobotParams,
    pub friction: LimbFriction,
    pub distribution: Distribution,
    /// The base parameters of the estimated set, with their share from the data.
    pub base_parameters: Vec<BaseParameterReport>,
    /// Why the estimate may not be trusted (empty: no reason found), one line each.
    pub warnings: Vec<String>,
    /// The samples used and the forces the written files predict along them.
    pub samples: Samples,
    pub predicted: Vec<Vector4<f64>>,
    /// RMS force residual / RMS force on this run of what the written files hold (the offsets,
    /// which no file holds, left out): what `replay` and [`validate`] measure.
    pub rms_rel_residual: f64,
    /// The same with every estimated parameter, offsets included.
    pub fit_rms_rel_residual: f64,
    pub coulomb_velocity: f64,
    pub cutoff_reason: String,
}

/// Residual above which an identification is flagged (relative RMS force).
pub const WARN_RESIDUAL: f64 = 0.10;
/// Data share of the platform mass below which it is flagged: the prior, not the run, set it.
pub const WARN_DATA_SHARE: f64 = 0.9;

/// Identifies the robot from `run`, the fixed parameters and the prior from `nominal`.
pub fn identify(
    run: &MeasuredRun,
    nominal: &RobotParams,
    opts: &IdentifyOptions,
) -> Result<Identified, MeasuredError> {
    let model = RobotModel::new(nominal, opts.variant);
    let vc = opts.coulomb_velocity;
    let samples = run.samples(&model)?;
    let spectrum = run.spectrum()?;
    let input = FitInput {
        model: &model,
        nominal,
        set: opts.set,
        prior_mean: Prior::mean(nominal),
        prior_std: opts.prior.std(nominal),
        coulomb_velocity: vc,
        limb_length_noise: spectrum.limb_length_noise,
        force_noise: spectrum.force_noise,
        column_rates: ColumnRates::Sharp,
    };
    let mut fit = fit(&input, &samples, &run.source)?;
    if samples.cutoff_hz.is_some() {
        let adaptive = FitInput {
            column_rates: ColumnRates::Adaptive,
            ..input
        };
        fit.add_systematic(&estimate::fit(&adaptive, &samples, &run.source)?);
    }
    let theta = fit.theta;
    let params = to_params(&theta, nominal);
    params
        .validate("identified robot")
        .map_err(|e| MeasuredError::new(&run.source, e.to_string()))?;
    let files = files_theta(&theta);
    let predicted = predict(&model, &samples, &files, vc)?;
    let full = predict(&model, &samples, &theta, vc)?;
    let base = BaseParameters::structural_of(&model, vc, opts.set)
        .map_err(|e| MeasuredError::new(&run.source, format!("nominal robot: {e}")))?;
    let base_parameters = base_report(&base, &fit);
    let rms = rms_rel_residual(&samples.tau, &predicted);
    let distribution = distribution(&fit);
    // A study draws from it: nothing undefined is handed on.
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&distribution.mean) || !distribution.covariance.iter().all(|r| finite(r)) {
        return Err(MeasuredError::new(
            &run.source,
            "the estimate's covariance is not finite (the run and the prior leave a parameter \
             undetermined); estimate fewer groups (--estimate) or record a richer run",
        ));
    }
    let mut warnings = warnings(&fit, &base_parameters, rms);
    if let Some(why) = &run.truncated {
        warnings.insert(0, format!("{}: {why}", run.source));
    }
    Ok(Identified {
        rms_rel_residual: rms,
        fit_rms_rel_residual: rms_rel_residual(&samples.tau, &full),
        distribution,
        friction: friction_of(&theta),
        base_parameters,
        warnings,
        fit,
        theta,
        params,
        samples,
        predicted,
        coulomb_velocity: vc,
        cutoff_reason: run.cutoff_reason.clone(),
    })
}

/// theta as the written files carry it: no force offsets.
fn files_theta(theta: &Theta) -> Theta {
    let mut t = *theta;
    for j in OFFSET..OFFSET + 4 {
        t[j] = 0.0;
    }
    t
}

/// Each base parameter of the estimated set: its value, its deviation, and how much of its
/// information came from the data (1 - posterior variance / prior variance, white residuals).
fn base_report(base: &BaseParameters, fit: &Fit) -> Vec<BaseParameterReport> {
    let p = fit.columns.len();
    (0..base.independent.len())
        .map(|a| {
            let mut k = DMatrix::<f64>::zeros(1, p);
            let mut put = |j: usize, v: f64| {
                if let Some(c) = fit.columns.iter().position(|&i| i == j) {
                    k[(0, c)] += v;
                }
            };
            put(base.independent[a], 1.0);
            for (b, &d) in base.dependent.iter().enumerate() {
                put(d, base.k[(a, b)]);
            }
            let value: f64 = (0..p).map(|c| k[(0, c)] * fit.theta[fit.columns[c]]).sum();
            let prior: f64 = (0..p)
                .map(|c| (k[(0, c)] * fit.prior_std[fit.columns[c]]).powi(2))
                .sum();
            let info = (&k * &fit.information_cov * k.transpose())[(0, 0)];
            let var = (&k * &fit.cov * k.transpose())[(0, 0)];
            BaseParameterReport {
                name: base.name(a),
                value,
                std: var.max(0.0).sqrt(),
                data_share: (1.0 - info / prior.max(1e-300)).clamp(0.0, 1.0),
            }
        })
        .collect()
}

/// Why an identification should not be trusted, one line each.
fn warnings(fit: &Fit, base: &[BaseParameterReport], rms: f64) -> Vec<String> {
    let mut w = Vec::new();
    if rms > WARN_RESIDUAL {
        w.push(format!(
            "the model leaves {:.1} % of the force unexplained (above {:.0} %): unmodelled forces \
             or a robot other than --robot",
            100.0 * rms,
            100.0 * WARN_RESIDUAL
        ));
    }
    if fit.constrained {
        w.push(
            "the best fit is not a physical robot; the estimate is the nearest physical one, on \
             the boundary of what a body can be"
                .into(),
        );
    }
    if fit.set.contains(Group::Payload) {
        if let Some(b) = base.iter().find(|b| b.name.starts_with("platform.mass")) {
            if b.data_share < WARN_DATA_SHARE {
                w.push(format!(
                    "the run sets only {:.0} % of the platform mass's information (the rest is \
                     the prior): record a richer motion (upsps-twin excite)",
                    100.0 * b.data_share
                ));
            }
        }
        let m_std = fit.cov[(0, 0)].max(0.0).sqrt();
        if m_std > 0.05 * fit.theta[0] {
            w.push(format!(
                "the platform mass is uncertain by {:.1} % (one standard deviation)",
                100.0 * m_std / fit.theta[0]
            ));
        }
    }
    w
}

/// RMS force residual / RMS force of `identified`'s written files on another run.
pub fn validate(
    identified: &Identified,
    other: &MeasuredRun,
    variant: Variant,
) -> Result<f64, MeasuredError> {
    let model = RobotModel::new(&identified.params, variant);
    let samples = other.samples(&model)?;
    let predicted = predict(
        &model,
        &samples,
        &files_theta(&identified.theta),
        identified.coulomb_velocity,
    )?;
    Ok(rms_rel_residual(&samples.tau, &predicted))
}

/// One base parameter in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaseParameterReport {
    pub name: String,
    pub value: f64,
    pub std: f64,
    /// Share of the information from the data (the rest from the prior), in [0, 1].
    pub data_share: f64,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub input: String,
    pub samples: usize,
    pub sampling_period_s: f64,
    pub resampled: bool,
    pub cutoff_hz: Option<f64>,
    /// Why this cutoff (chosen from the spectra, or given).
    pub cutoff_reason: String,
    /// What was estimated (`--estimate`); the rest is the robot file's.
    pub estimate: String,
    pub coulomb_velocity_m_per_s: f64,
    /// The platform and everything rigidly fixed to it (kg).
    pub platform_mass_kg: f64,
    /// Platform frame, from A0 (m).
    pub platform_com_m: [f64; 3],
    pub platform_inertia_com_kg_m2: [[f64; 3]; 3],
    pub limb_coulomb_n: [f64; 4],
    pub limb_viscous_ns_per_m: [f64; 4],
    /// Only when the offsets were estimated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limb_offset_n: Option<[f64; 4]>,
    /// Force noise and model error per actuator (N): the fit's residual.
    pub noise_std_n: [f64; 4],
    /// Samples after decimation, the decimation stride and the covariance's block length.
    pub fit_samples: usize,
    pub decimation: usize,
    pub covariance_block: usize,
    pub base_parameters: Vec<BaseParameterReport>,
    pub regressor_condition: f64,
    /// Of the identified (consistent) model written out, as the validation residual.
    pub rms_rel_residual: f64,
    /// With every estimated parameter, the force offsets included.
    pub fit_rms_rel_residual: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_rms_rel_residual: Option<f64>,
    /// The unconstrained estimate was not physical; the one given is the best physical one.
    pub constrained: bool,
    /// Why the estimate may not be trusted; empty when nothing was found.
    pub warnings: Vec<String>,
    pub robot_distribution: Distribution,
}

impl Identified {
    pub fn report(&self, input: &str, validation: Option<f64>) -> Report {
        let p = &self.params.platform;
        Report {
            input: input.to_string(),
            samples: self.samples.len(),
            sampling_period_s: self.samples.dt,
            resampled: self.samples.resampled,
            cutoff_hz: self.samples.cutoff_hz,
            cutoff_reason: self.cutoff_reason.clone(),
            estimate: self.fit.set.to_string(),
            coulomb_velocity_m_per_s: self.coulomb_velocity,
            platform_mass_kg: p.mass,
            platform_com_m: p.com,
            platform_inertia_com_kg_m2: p.inertia,
            limb_coulomb_n: self.friction.coulomb,
            limb_viscous_ns_per_m: self.friction.viscous,
            limb_offset_n: self
                .fit
                .set
                .contains(Group::Offsets)
                .then_some(self.friction.offset),
            noise_std_n: self.fit.noise_std,
            fit_samples: self.fit.samples,
            decimation: self.fit.stride,
            covariance_block: self.fit.block,
            base_parameters: self.base_parameters.clone(),
            regressor_condition: self.fit.condition,
            rms_rel_residual: self.rms_rel_residual,
            fit_rms_rel_residual: self.fit_rms_rel_residual,
            validation_rms_rel_residual: validation,
            constrained: self.fit.constrained,
            warnings: self.warnings.clone(),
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
        let offsets = if self.fit.set.contains(Group::Offsets) {
            format!(
                "# Force offsets, not a scenario key (left out of the stated residual): {}\n",
                arr(&f.offset)
            )
        } else {
            String::new()
        };
        format!(
            "# Identified per-limb friction (docs/identification.md); a scenario fragment.\n\
             {offsets}[friction]\nenabled = true\ncoulomb = {}\ncoulomb_velocity = {:?}\nviscous = {}\n",
            arr(&f.coulomb),
            self.coulomb_velocity,
            arr(&f.viscous)
        )
    }
}
