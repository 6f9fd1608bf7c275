//! The prior of the identification (docs/identification.md, The prior): the robot file's values
//! with a standard deviation per group, so that the fit is maximum a posteriori. What the data
//! cannot see stays at the CAD value instead of absorbing noise, and `--estimate all` is well
//! posed on any motion.

use std::path::Path;

use serde::Deserialize;

use crate::config::{read_config, Checker, ConfigError};
use crate::robot::parameter_groups::{Group, DEFAULT_COULOMB_STD, DEFAULT_VISCOUS_STD};
use crate::robot::regressor::{theta_from_params, LimbFriction, Theta, N_PARAMS, VISCOUS};
use crate::robot::RobotParams;

/// Standard deviations of the prior, one per group (the `[prior]` section of `--prior FILE`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Prior {
    /// Of the platform's mass with its payload (kg); `None`: the robot file's platform mass,
    /// i.e. a payload as heavy as the platform is one standard deviation.
    pub payload_mass_std: Option<f64>,
    /// The payload's size (m): the first moment's deviation is mass std x size, the inertia's
    /// mass std x size^2; `None`: the platform's radius.
    pub payload_size: Option<f64>,
    /// Of every leg-body parameter, relative to the robot file's value (the CAD's accuracy).
    pub legs_relative_std: f64,
    /// Of each limb's Coulomb force (N); the prior mean is 0.
    pub coulomb_std: f64,
    /// Of each limb's viscous coefficient (N s/m); the prior mean is 0.
    pub viscous_std: f64,
    /// Of each limb's force offset (N); the prior mean is 0.
    pub offset_std: f64,
}

impl Default for Prior {
    fn default() -> Self {
        Self {
            payload_mass_std: None,
            payload_size: None,
            legs_relative_std: 0.1,
            coulomb_std: DEFAULT_COULOMB_STD,
            viscous_std: DEFAULT_VISCOUS_STD,
            offset_std: 20.0,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PriorFile {
    prior: Prior,
}

/// Largest standard deviation a prior may state in its unit: beyond it the prior says nothing.
pub const MAX_PRIOR_STD: f64 = 1e6;

/// Smallest standard deviation a prior may state in its unit (and relative, for the legs):
/// below it the prior's precision 1/std^2 swamps the data's by so much that the fit and its
/// covariance lose their digits, and at 1e-154 it overflows. A group known that well is fixed:
/// leave it out of `--estimate`.
pub const MIN_PRIOR_STD: f64 = 1e-3;

/// Smallest payload size (m): the inertia's deviation is mass std x size^2.
pub const MIN_PAYLOAD_SIZE: f64 = 0.01;

impl Prior {
    /// Reads the `[prior]` section of a TOML file; every key is range-checked.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = read_config(path)?;
        let p: PriorFile =
            toml::from_str(&text).map_err(|e| ConfigError::parse(&file, &text, &e))?;
        p.prior.check(&file)?;
        Ok(p.prior)
    }

    pub fn check(&self, file: &str) -> Result<(), ConfigError> {
        let c = Checker::section(file, "prior");
        if let Some(v) = self.payload_mass_std {
            c.range_closed("payload_mass_std", v, MIN_PRIOR_STD, MAX_PRIOR_STD)?;
        }
        if let Some(v) = self.payload_size {
            c.range_closed("payload_size", v, MIN_PAYLOAD_SIZE, 10.0)?;
        }
        let legs = self.legs_relative_std;
        c.range_closed("legs_relative_std", legs, MIN_PRIOR_STD, 100.0)?;
        let (lo, hi) = (MIN_PRIOR_STD, MAX_PRIOR_STD);
        c.range_closed("coulomb_std", self.coulomb_std, lo, hi)?;
        c.range_closed("viscous_std", self.viscous_std, lo, hi)?;
        c.range_closed("offset_std", self.offset_std, lo, hi)
    }

    /// The prior mean: the robot file's standard parameters, no friction, no offsets.
    pub fn mean(nominal: &RobotParams) -> Theta {
        theta_from_params(nominal, &LimbFriction::default())
    }

    /// The standard deviation of every column of the regressor.
    pub fn std(&self, nominal: &RobotParams) -> Theta {
        let mean = Self::mean(nominal);
        let m = self.payload_mass_std.unwrap_or(nominal.platform.mass);
        let size = self.payload_size.unwrap_or(nominal.platform.radius);
        let mut s = Theta::zeros();
        for j in 0..N_PARAMS {
            s[j] = match Group::of_column(j) {
                Group::Payload => match j {
                    0 => m,
                    1..=3 => m * size,
                    _ => m * size * size,
                },
                // Relative to the value; a zero value (the cylinder's unused mass column) gets
                // the group's largest deviation so that it stays a proper prior.
                Group::Legs => self.legs_relative_std * mean[j].abs(),
                Group::Friction if j < VISCOUS => self.coulomb_std,
                Group::Friction => self.viscous_std,
                Group::Offsets => self.offset_std,
            };
        }
        let legs = Group::Legs.columns();
        let top = legs.clone().map(|j| s[j]).fold(0.0, f64::max);
        for j in legs {
            if s[j] <= 1e-6 * top {
                s[j] = top;
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_prior_is_proper_and_files_are_checked() {
        let p = RobotParams::default();
        let s = Prior::default().std(&p);
        assert!(s.iter().all(|v| *v > 0.0 && v.is_finite()), "{s:?}");
        assert_eq!(s[0], p.platform.mass);
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.toml");
        std::fs::write(&f, "[prior]\ncoulomb_std = 5.0\n").unwrap();
        assert_eq!(Prior::load(&f).unwrap().coulomb_std, 5.0);
        std::fs::write(&f, "[prior]\ncoulomb_std = -5.0\n").unwrap();
        let e = Prior::load(&f).unwrap_err().to_string();
        assert!(
            e.contains("prior.coulomb_std") && e.contains("[0.001, 1e6]"),
            "{e}"
        );
        std::fs::write(&f, "[prior]\ncolomb_std = 5.0\n").unwrap();
        assert!(Prior::load(&f).is_err());
    }
}
