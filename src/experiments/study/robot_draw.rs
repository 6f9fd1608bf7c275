//! The robot drawn from an identification report: `"robot_distribution": {"keys", "mean",
//! "covariance"}`, a multivariate normal over robot-file fields (`platform.com[2]`) and the
//! scenario's friction (`friction.viscous`). One draw per sample: x = mean + L z, with L the
//! Cholesky factor of the covariance and z standard normal from the sample's seeded stream,
//! truncated to the robots the robot file's and the scenario's own checks accept (by rejection
//! from the same stream: docs/studies.md, A robot from an identification report).

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::Deserialize;

use super::keys::{first_overlap, set_path, KeyError};
use crate::config::ConfigError;
use crate::robot::RobotParams;
use crate::run::scenario::Scenario;

/// Keys with this prefix go into the scenario's `[friction]`; every other key into the robot.
pub const FRICTION_PREFIX: &str = "friction.";

/// Draws a sample may try before its robot is given up (a row with `failure = invalid`). With
/// at least [`MIN_ACCEPTANCE`] of the draws valid, all of them fail with probability below
/// (1 - 1e-3)^100000 < 1e-43.
pub const MAX_TRIES: usize = 100_000;

/// The share of draws that must pass the checks, estimated at load from [`PROBE_DRAWS`] draws
/// of a fixed stream: below it the report's mean or covariance lies outside the limits rather
/// than near them. Eight frictions estimated at 0 keep 2^-8 = 0.4 % of the draws, above it.
pub const MIN_ACCEPTANCE: f64 = 1e-3;

/// Draws the load-time estimate of the acceptance takes.
pub const PROBE_DRAWS: usize = 4000;

#[derive(Debug, Clone, PartialEq)]
pub struct RobotDistribution {
    pub keys: Vec<String>,
    pub mean: Vec<f64>,
    /// Lower Cholesky factor of the covariance.
    chol: DMatrix<f64>,
}

#[derive(Deserialize)]
struct Report {
    robot_distribution: Raw,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    keys: Vec<String>,
    mean: Vec<f64>,
    covariance: Vec<Vec<f64>>,
}

impl RobotDistribution {
    /// Parses and checks the report; errors name `origin` and the field.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let invalid = |field: &str, msg: String| ConfigError::Invalid {
            file: origin.to_string(),
            field: format!("robot_distribution.{field}"),
            msg,
        };
        // A byte-order mark is read past, as the CSV reader does.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let r: Report = serde_json::from_str(text).map_err(|e| ConfigError::Parse {
            file: origin.to_string(),
            msg: format!("not an identification report: {e}"),
        })?;
        let Raw {
            keys,
            mean,
            covariance,
        } = r.robot_distribution;
        let n = keys.len();
        if n == 0 {
            return Err(invalid("keys", "is empty; name at least one field".into()));
        }
        if let Some((i, j)) = first_overlap(&keys) {
            return Err(invalid(
                &format!("keys[{j}]"),
                format!(
                    "`{}` addresses the same value as keys[{i}] `{}`; keep one",
                    keys[j], keys[i]
                ),
            ));
        }
        if mean.len() != n {
            return Err(invalid(
                "mean",
                format!("has {} entries; need one per key ({n})", mean.len()),
            ));
        }
        if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
            return Err(invalid(&format!("mean[{i}]"), "is not finite".into()));
        }
        if covariance.len() != n || covariance.iter().any(|r| r.len() != n) {
            return Err(invalid("covariance", format!("must be {n} x {n}")));
        }
        let cov = DMatrix::from_fn(n, n, |r, c| covariance[r][c]);
        for r in 0..n {
            for c in 0..n {
                let (a, b) = (cov[(r, c)], cov[(c, r)]);
                if !a.is_finite() || (a - b).abs() > 1e-12 * (a.abs() + b.abs()).max(1e-300) {
                    return Err(invalid(
                        &format!("covariance[{r}][{c}]"),
                        "must be finite and symmetric".into(),
                    ));
                }
            }
        }
        let chol = cov
            .cholesky()
            .ok_or_else(|| invalid("covariance", "is not positive definite".into()))?
            .l();
        Ok(Self { keys, mean, chol })
    }

    /// Every key must name a number in the robot file or the scenario's friction.
    pub fn check_keys(
        &self,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> Result<(), ConfigError> {
        for (i, k) in self.keys.iter().enumerate() {
            let mut r = robot.clone();
            let mut s = scenario.clone();
            let res = if k.starts_with(FRICTION_PREFIX) {
                set_path(&mut s, k, 1.0)
            } else {
                set_path(&mut r, k, 1.0)
            };
            res.map_err(|m| ConfigError::Invalid {
                file: origin.to_string(),
                field: format!("robot_distribution.keys[{i}]"),
                msg: format!("{m} (robot.toml fields, or friction.* of the scenario)"),
            })?;
        }
        Ok(())
    }

    /// One draw from `rng`, in key order, that passes the checks ([`Self::check_draw`]): draws
    /// that fail are rejected and drawn again from the same stream, at most [`MAX_TRIES`]
    /// times; then the last failure is returned.
    pub fn draw_valid(
        &self,
        rng: &mut impl Rng,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> (Vec<f64>, Result<(), ConfigError>) {
        let mut last = None;
        for _ in 0..MAX_TRIES {
            let x = self.draw(rng);
            match self.check_draw(&x, robot, scenario, origin) {
                Ok(()) => return (x, Ok(())),
                Err(e) => last = Some((x, e)),
            }
        }
        let (x, e) = last.expect("MAX_TRIES > 0");
        (x, Err(e))
    }

    /// Whether the robot and friction a draw makes (on the base robot and scenario tables) pass
    /// the robot file's and the scenario's own checks: the limits of every key are stated once,
    /// there.
    pub fn check_draw(
        &self,
        values: &[f64],
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> Result<(), ConfigError> {
        let (mut r, mut s) = (robot.clone(), scenario.clone());
        let what = format!("robot drawn from {origin}");
        self.apply(values, &mut r, &mut s)
            .map_err(|e| ConfigError::Invalid {
                file: origin.to_string(),
                field: "robot_distribution.keys".into(),
                msg: e.to_string(),
            })?;
        if self.keys.iter().any(|k| !k.starts_with(FRICTION_PREFIX)) {
            let text = toml::to_string(&r).expect("a table serialises");
            RobotParams::from_toml_str(&text, &what)?;
        }
        if self.keys.iter().any(|k| k.starts_with(FRICTION_PREFIX)) {
            let text = toml::to_string(&s).expect("a table serialises");
            Scenario::from_toml_str(&text, &what)?;
        }
        Ok(())
    }

    /// Refuses a distribution whose draws mostly break the limits: fewer than
    /// [`MIN_ACCEPTANCE`] of [`PROBE_DRAWS`] draws of a fixed stream valid. The one line names
    /// the share and the first refusal (its key and allowed range).
    pub fn check_acceptance(
        &self,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> Result<(), ConfigError> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut valid = 0;
        let mut first = None;
        for _ in 0..PROBE_DRAWS {
            match self.check_draw(&self.draw(&mut rng), robot, scenario, origin) {
                Ok(()) => valid += 1,
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        match first {
            Some(e) if (valid as f64) < MIN_ACCEPTANCE * PROBE_DRAWS as f64 => {
                Err(ConfigError::Invalid {
                    file: origin.to_string(),
                    field: "robot_distribution".into(),
                    msg: format!(
                        "gives a valid robot in {valid} of {PROBE_DRAWS} draws; at least {} must (the \
                         mean or covariance lies outside the limits): {e}",
                        (MIN_ACCEPTANCE * PROBE_DRAWS as f64).ceil()
                    ),
                })
            }
            _ => Ok(()),
        }
    }

    /// One draw from `rng`, in key order, untruncated.
    pub fn draw(&self, rng: &mut impl Rng) -> Vec<f64> {
        let n = self.keys.len();
        let z = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        let x = &self.chol * z;
        self.mean.iter().zip(x.iter()).map(|(m, d)| m + d).collect()
    }

    /// Applies a draw: robot fields into `robot`, friction keys into `scenario`.
    pub fn apply(
        &self,
        values: &[f64],
        robot: &mut toml::Table,
        scenario: &mut toml::Table,
    ) -> Result<(), KeyError> {
        for (k, v) in self.keys.iter().zip(values) {
            if k.starts_with(FRICTION_PREFIX) {
                set_path(scenario, k, *v)?;
            } else {
                set_path(robot, k, *v)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_have_the_report_mean_and_covariance() {
        let text = r#"{"robot_distribution": {"keys": ["a", "b"], "mean": [1.0, -2.0],
            "covariance": [[4.0, 1.2], [1.2, 0.9]]}}"#;
        let d = RobotDistribution::parse(text, "r.json").unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 40_000;
        let xs: Vec<Vec<f64>> = (0..n).map(|_| d.draw(&mut rng)).collect();
        let mean = |i: usize| xs.iter().map(|x| x[i]).sum::<f64>() / n as f64;
        let (m0, m1) = (mean(0), mean(1));
        let cov = |i: usize, j: usize, mi: f64, mj: f64| {
            xs.iter().map(|x| (x[i] - mi) * (x[j] - mj)).sum::<f64>() / (n - 1) as f64
        };
        // Standard errors at n = 40 000: mean ~0.01, covariance ~0.03.
        assert!(
            (m0 - 1.0).abs() < 0.05 && (m1 + 2.0).abs() < 0.05,
            "{m0} {m1}"
        );
        assert!((cov(0, 0, m0, m0) - 4.0).abs() < 0.15);
        assert!((cov(0, 1, m0, m1) - 1.2).abs() < 0.06);
        assert!((cov(1, 1, m1, m1) - 0.9).abs() < 0.04);
    }

    fn tables() -> (toml::Table, toml::Table) {
        let robot = toml::from_str(crate::robot::params::DEFAULT_ROBOT_TOML).unwrap();
        let scenario = toml::from_str(&Scenario::default().to_toml()).unwrap();
        (robot, scenario)
    }

    /// A friction estimated at 0 with a wide spread, and a light mass: the untruncated normal
    /// puts about half the frictions and a tenth of the masses below 0.
    const AT_ZERO: &str = r#"{"robot_distribution": {"keys": ["friction.coulomb[1]",
        "friction.viscous[2]", "platform.mass"], "mean": [0.0, 0.0, 0.5],
        "covariance": [[4.0, 0.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 0.1]]}}"#;

    #[test]
    fn draws_at_a_bound_are_all_valid_and_the_same_from_the_seed() {
        let d = RobotDistribution::parse(AT_ZERO, "r.json").unwrap();
        let (robot, scenario) = tables();
        d.check_acceptance(&robot, &scenario, "r.json").unwrap();
        let draws = |seed: u64| -> Vec<Vec<f64>> {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            (0..300)
                .map(|_| {
                    let (x, ok) = d.draw_valid(&mut rng, &robot, &scenario, "r.json");
                    ok.unwrap();
                    x
                })
                .collect()
        };
        let xs = draws(11);
        assert!(
            xs.iter().all(|x| x[0] >= 0.0 && x[1] >= 0.0 && x[2] > 0.0),
            "a draw outside the limits"
        );
        // Truncation, not clamping: no draw sits on the bound.
        assert!(xs.iter().all(|x| x[0] != 0.0 && x[1] != 0.0));
        assert_eq!(xs, draws(11), "not deterministic from the seed");
        assert_ne!(xs, draws(12));
        // The untruncated draws do break the limits: the test could fail.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        assert!((0..300).any(|_| d.draw(&mut rng)[0] < 0.0));
    }

    #[test]
    fn eight_frictions_at_zero_are_drawn_as_a_frictionless_identification_gives_them() {
        let keys: Vec<String> = ["coulomb", "viscous"]
            .iter()
            .flat_map(|n| (0..4).map(move |i| format!("\"friction.{n}[{i}]\"")))
            .collect();
        let cov: Vec<String> = (0..8)
            .map(|r| {
                let row: Vec<&str> = (0..8).map(|c| if r == c { "1.0" } else { "0.0" }).collect();
                format!("[{}]", row.join(", "))
            })
            .collect();
        let text = format!(
            r#"{{"robot_distribution": {{"keys": [{}], "mean": [{}], "covariance": [{}]}}}}"#,
            keys.join(", "),
            ["0.0"; 8].join(", "),
            cov.join(", ")
        );
        let d = RobotDistribution::parse(&text, "r.json").unwrap();
        let (robot, scenario) = tables();
        d.check_acceptance(&robot, &scenario, "r.json").unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let (x, ok) = d.draw_valid(&mut rng, &robot, &scenario, "r.json");
            ok.unwrap();
            assert!(x.iter().all(|v| *v >= 0.0), "{x:?}");
        }
    }

    #[test]
    fn a_distribution_mostly_outside_its_limits_is_refused_naming_the_key() {
        let text = r#"{"robot_distribution": {"keys": ["platform.mass"], "mean": [-5.0],
            "covariance": [[1.0]]}}"#;
        let d = RobotDistribution::parse(text, "r.json").unwrap();
        let (robot, scenario) = tables();
        let e = d
            .check_acceptance(&robot, &scenario, "r.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("r.json: field `robot_distribution` gives a valid robot in 0 of 4000")
                && e.contains("platform.mass"),
            "{e}"
        );
    }

    #[test]
    fn a_covariance_that_is_not_positive_definite_is_refused() {
        let text = r#"{"robot_distribution": {"keys": ["a", "b"], "mean": [1.0, 2.0],
            "covariance": [[1.0, 2.0], [2.0, 1.0]]}}"#;
        let e = RobotDistribution::parse(text, "r.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.json") && e.contains("positive definite"),
            "{e}"
        );
    }
}
