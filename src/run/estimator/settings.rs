//! The `[estimator]` section of a scenario: which parameters the online estimator follows, its
//! filter, its noise model and the guard on what it hands the controller (docs/online.md).

use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};
use crate::control::ctc::{FrictionCompensation, RateSource};
use crate::robot::parameter_groups::{
    EstimateSet, Group, DEFAULT_COULOMB_STD, DEFAULT_VISCOUS_STD,
};

/// The recursion on the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// A Kalman filter on a random-walk parameter model: a process noise keeps it adaptive,
    /// the prior's variance caps its covariance (the default, docs/online.md says why).
    #[default]
    Kalman,
    /// Recursive least squares with exponential forgetting, each variance capped at the
    /// prior's (no wind-up).
    Rls,
}

/// The source of the controller's model (M, C, G and its friction compensation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelSource {
    /// Fixed: the run's robot file or `controller.robot`.
    #[default]
    Robot,
    /// The `[estimator]`'s current estimate, through its guard (docs/online.md).
    Online,
}

impl ModelSource {
    pub fn is_robot(&self) -> bool {
        *self == ModelSource::Robot
    }
}

/// The groups an online estimate may follow: those of the platform and its payload, and the
/// friction; the legs are the CAD's and the offsets a calibration's.
pub const ONLINE_GROUPS: [Group; 2] = [Group::Payload, Group::Friction];

/// `[estimator]`; every key optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    pub kind: EstimatorKind,
    /// Parameter groups estimated, as `identify --estimate` names them (payload, friction).
    pub estimate: Vec<String>,
    /// Cutoff of the causal second-order Butterworth low-pass on limb lengths and forces (Hz).
    pub cutoff: f64,
    /// The limb rates of the friction columns: the measured ones (differentiated, noisy) or
    /// the reference's (noise-free, but not the robot's while it is off its reference).
    pub friction_rates: RateSource,
    /// White-noise standard deviation of each actuator force about the model (N): sensor noise
    /// plus what the model leaves out. The regression's noise per sample.
    pub force_noise_std: f64,
    /// Kalman: random walk of every estimated parameter, in prior standard deviations per
    /// square root of a second.
    pub drift: f64,
    /// RLS: forgetting factor per control period.
    pub forgetting: f64,
    /// Smallest standard deviation a parameter keeps, as a fraction of its prior's.
    pub covariance_floor: f64,
    /// Prior standard deviation of the platform's mass (kg); default: the robot file's mass.
    pub payload_mass_std: Option<f64>,
    /// The payload's size (m): first moment std = mass std x size, inertia's x size^2;
    /// default: the platform's radius.
    pub payload_size: Option<f64>,
    /// Prior standard deviations of each limb's Coulomb force (N) and viscous coefficient
    /// (N s/m), about the controller's friction compensation (none: zero); default: that
    /// compensation's largest value, a friction known to within its own size, or 20 N and
    /// 50 N s/m where it has none ([`Self::friction_std`]).
    pub coulomb_std: Option<f64>,
    pub viscous_std: Option<f64>,
    /// The guard: the controller takes a parameter once its standard deviation is below this
    /// fraction of its prior's (the rest stay at the prior), starting with the mass ...
    pub start_fraction: f64,
    /// ... keeps the sampled loop stable on a model heavier than the robot by
    /// `inertia_tolerance` (a fraction) plus this many standard deviations of the mass: the
    /// paper's gains (Kd dt = 2) leave no margin for one, so a larger Kd is scaled down
    /// (docs/online.md, The stability margin) ...
    pub inertia_margin: f64,
    pub inertia_tolerance: f64,
    /// ... and each parameter it is handed moves at most this many prior standard deviations
    /// per second.
    pub max_rate: f64,
    /// A payload change: the innovation's exponential average over `change_time` (s) beyond
    /// `change_threshold` (N) on some limb reopens the payload's covariance (docs/online.md,
    /// Changes; 0 N s: never).
    pub change_time: f64,
    pub change_threshold: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::Kalman,
            estimate: vec!["payload".into(), "friction".into()],
            cutoff: 10.0,
            friction_rates: RateSource::Measured,
            force_noise_std: 1.0,
            drift: 0.001,
            forgetting: 0.9995,
            covariance_floor: 1e-3,
            payload_mass_std: None,
            payload_size: None,
            coulomb_std: None,
            viscous_std: None,
            start_fraction: 0.02,
            inertia_margin: 3.0,
            inertia_tolerance: 0.03,
            max_rate: 0.5,
            change_time: 0.02,
            change_threshold: 1.0,
        }
    }
}

/// The smallest prior standard deviation of a friction parameter (N, N s/m).
const MIN_FRICTION_STD: f64 = 1e-3;

impl EstimatorConfig {
    /// The prior standard deviations of the Coulomb and viscous parameters about `compensation`
    /// (the controller's): the keys where given, else the compensation's largest value (a
    /// friction someone identified is known to within its size: docs/online.md, Following a
    /// payload), else the defaults for a friction nobody measured.
    pub fn friction_std(&self, compensation: Option<&FrictionCompensation>) -> (f64, f64) {
        let size = |values: Option<[f64; 4]>, default: f64| {
            let largest = values.map_or(0.0, |v| v.iter().fold(0.0, |m: f64, x| m.max(x.abs())));
            if largest > 0.0 {
                largest.max(MIN_FRICTION_STD)
            } else {
                default
            }
        };
        (
            self.coulomb_std
                .unwrap_or_else(|| size(compensation.map(|f| f.coulomb), DEFAULT_COULOMB_STD)),
            self.viscous_std
                .unwrap_or_else(|| size(compensation.map(|f| f.viscous), DEFAULT_VISCOUS_STD)),
        )
    }

    /// The estimated groups ([`Self::check`] has refused any other word).
    pub fn set(&self) -> EstimateSet {
        EstimateSet::parse(self.estimate.iter().map(String::as_str)).unwrap_or_default()
    }

    /// Every key against its range; `control_period` bounds the cutoff (below a tenth of the
    /// sampling rate, where the bilinear Butterworth is still the analog one).
    pub fn check(&self, file: &str, control_period: f64) -> Result<(), ConfigError> {
        let c = Checker::section(file, "estimator");
        let set = EstimateSet::parse(self.estimate.iter().map(String::as_str))
            .map_err(|e| c.invalid("estimate", format!("{e}")))?;
        if let Some(g) = set.groups().find(|g| !ONLINE_GROUPS.contains(g)) {
            return Err(c.invalid(
                "estimate",
                format!("names `{}`; online, allowed: payload, friction", g.name()),
            ));
        }
        c.range_open_closed("cutoff", self.cutoff, 0.0, 0.1 / control_period)
            .map_err(|e| e.noted("Hz, at most a tenth of the control rate"))?;
        c.range_closed("force_noise_std", self.force_noise_std, 1e-3, 1e4)?;
        c.range_closed("drift", self.drift, 0.0, 10.0)?;
        c.range_closed("forgetting", self.forgetting, 0.9, 1.0)?;
        c.range_closed("covariance_floor", self.covariance_floor, 1e-9, 1.0)?;
        if let Some(v) = self.payload_mass_std {
            c.range_closed("payload_mass_std", v, 1e-3, 1e4)?;
        }
        if let Some(v) = self.payload_size {
            c.range_closed("payload_size", v, 0.01, 10.0)?;
        }
        if let Some(v) = self.coulomb_std {
            c.range_closed("coulomb_std", v, MIN_FRICTION_STD, 1e6)?;
        }
        if let Some(v) = self.viscous_std {
            c.range_closed("viscous_std", v, MIN_FRICTION_STD, 1e6)?;
        }
        c.range_open_closed("start_fraction", self.start_fraction, 0.0, 1.0)?;
        c.range_closed("inertia_margin", self.inertia_margin, 0.0, 10.0)?;
        c.range_closed("inertia_tolerance", self.inertia_tolerance, 0.0, 1.0)?;
        c.range_open_closed("max_rate", self.max_rate, 0.0, 1e3)?;
        c.range_closed("change_time", self.change_time, control_period, 100.0)
            .map_err(|e| e.noted("s, at least one control period"))?;
        c.range_open_closed("change_threshold", self.change_threshold, 0.0, 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(edit: impl Fn(&mut EstimatorConfig)) -> String {
        let mut c = EstimatorConfig::default();
        edit(&mut c);
        c.check("s.toml", 1e-3).unwrap_err().to_string()
    }

    #[test]
    fn every_key_is_checked_with_its_range() {
        assert!(EstimatorConfig::default().check("s.toml", 1e-3).is_ok());
        assert_eq!(EstimatorConfig::default().set(), EstimateSet::DEFAULT);
        let e = refusal(|c| c.estimate = vec!["payload".into(), "legs".into()]);
        assert!(
            e.contains("`estimator.estimate`") && e.contains("allowed: payload, friction"),
            "{e}"
        );
        let e = refusal(|c| c.estimate = vec!["paylod".into()]);
        assert!(e.contains("`paylod`"), "{e}");
        let e = refusal(|c| c.cutoff = 200.0);
        assert!(
            e.contains("`estimator.cutoff` is 200; allowed range (0, 100]"),
            "{e}"
        );
        let e = refusal(|c| c.forgetting = 1.5);
        assert!(
            e.contains("`estimator.forgetting`") && e.contains("[0.9, 1]"),
            "{e}"
        );
        let e = refusal(|c| c.max_rate = f64::NAN);
        assert!(e.contains("`estimator.max_rate` is NaN"), "{e}");
        let e = refusal(|c| c.coulomb_std = Some(0.0));
        assert!(e.contains("`estimator.coulomb_std` is 0"), "{e}");
    }

    #[test]
    fn the_friction_prior_is_the_compensations_size_unless_given() {
        let c = EstimatorConfig::default();
        let none = (DEFAULT_COULOMB_STD, DEFAULT_VISCOUS_STD);
        assert_eq!(c.friction_std(None), none);
        let identified = FrictionCompensation {
            coulomb: [0.9, 1.2, -1.1, 1.0],
            viscous: [4.8, 5.1, 5.2, 5.0],
            ..FrictionCompensation::default()
        };
        assert_eq!(c.friction_std(Some(&identified)), (1.2, 5.2));
        // A compensation of zeros says nothing about the friction.
        let zeros = FrictionCompensation::default();
        assert_eq!(c.friction_std(Some(&zeros)), none);
        let given = EstimatorConfig {
            coulomb_std: Some(0.3),
            ..c
        };
        assert_eq!(given.friction_std(Some(&identified)), (0.3, 5.2));
    }
}
