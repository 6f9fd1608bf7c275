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
use crate::config::{Checker, ConfigError};
use crate::plant::imperfections::Friction;
use crate::robot::RobotParams;
use crate::run::bounds::check_friction;

/// Keys with this prefix go into the scenario's `[friction]`; every other key into the robot.
pub const FRICTION_PREFIX: &str = "friction.";

/// Gibbs sweeps per sample: the start's influence decays as rho^2 a sweep for keys correlated
/// by rho, below 0.2 % after 30 sweeps at |rho| = 0.9 (a limb's Coulomb and viscous terms).
pub const GIBBS_SWEEPS: usize = 30;

/// Draws of one key's conditional normal tried before the key keeps its value for the sweep
/// (a conditional mean many deviations beyond a limit).
pub const MAX_TRIES: usize = 1000;

/// Draws of a fixed stream tried at load for a valid start when the mean itself is not one.
pub const PROBE_DRAWS: usize = 4000;

#[derive(Debug, Clone, PartialEq)]
pub struct RobotDistribution {
    pub keys: Vec<String>,
    pub mean: Vec<f64>,
    /// Lower Cholesky factor of the covariance.
    chol: DMatrix<f64>,
    /// The precision (inverse covariance): each key's normal given the others.
    precision: DMatrix<f64>,
    /// A valid robot to start each sample's Gibbs chain from ([`Self::prepare`]).
    start: Option<Vec<f64>>,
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
        let linv = chol
            .clone()
            .solve_lower_triangular(&DMatrix::identity(n, n))
            .ok_or_else(|| invalid("covariance", "is not positive definite".into()))?;
        let precision = linv.transpose() * linv;
        Ok(Self {
            keys,
            mean,
            chol,
            precision,
            start: None,
        })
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

    /// One draw from `rng`, in key order, of the report's normal truncated to the robots that
    /// pass the checks: [`GIBBS_SWEEPS`] sweeps of a Gibbs sampler from the valid start, each
    /// key drawn from its normal given the others and redrawn (up to [`MAX_TRIES`]) until the
    /// robot or friction it makes passes its checks. Errs only without a start (refused at
    /// load).
    pub fn draw_valid(
        &self,
        rng: &mut impl Rng,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> (Vec<f64>, Result<(), ConfigError>) {
        let Some(mut x) = self.start.clone() else {
            let e = self.check_draw(&self.mean, robot, scenario, origin);
            return (self.mean.clone(), e.and(Err(self.no_start(origin))));
        };
        let q = &self.precision;
        for _ in 0..GIBBS_SWEEPS {
            for i in 0..x.len() {
                let shift: f64 = (0..x.len())
                    .filter(|&j| j != i)
                    .map(|j| q[(i, j)] * (x[j] - self.mean[j]))
                    .sum();
                let (m, sd) = (self.mean[i] - shift / q[(i, i)], q[(i, i)].sqrt().recip());
                let old = x[i];
                let friction = self.keys[i].starts_with(FRICTION_PREFIX);
                for _ in 0..MAX_TRIES {
                    x[i] = m + sd * rng.sample::<f64, _>(StandardNormal);
                    if self
                        .check_part(&x, friction, robot, scenario, origin)
                        .is_ok()
                    {
                        break;
                    }
                    x[i] = old;
                }
            }
        }
        (x, Ok(()))
    }

    fn no_start(&self, origin: &str) -> ConfigError {
        ConfigError::Invalid {
            file: origin.to_string(),
            field: "robot_distribution".into(),
            msg: "has no valid start (call prepare)".into(),
        }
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
        self.check_part(values, false, robot, scenario, origin)?;
        self.check_part(values, true, robot, scenario, origin)
    }

    /// The check of one side: the scenario's friction (`friction`) or the robot file. The
    /// side's own checks, on its table alone (no text round trip: a Gibbs sweep checks each
    /// key's draws).
    fn check_part(
        &self,
        values: &[f64],
        friction: bool,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> Result<(), ConfigError> {
        let mine = |k: &String| k.starts_with(FRICTION_PREFIX) == friction;
        if !self.keys.iter().any(mine) {
            return Ok(());
        }
        let mut t = if friction {
            let mut t = toml::Table::new();
            if let Some(f) = scenario.get("friction") {
                t.insert("friction".into(), f.clone());
            }
            t
        } else {
            robot.clone()
        };
        for (k, v) in self.keys.iter().zip(values).filter(|(k, _)| mine(k)) {
            set_path(&mut t, k, *v).map_err(|e| ConfigError::Invalid {
                file: origin.to_string(),
                field: "robot_distribution.keys".into(),
                msg: e.to_string(),
            })?;
        }
        let what = format!("robot drawn from {origin}");
        let parse = |e: toml::de::Error| ConfigError::Parse {
            file: what.clone(),
            msg: e.to_string(),
        };
        if friction {
            let f = t
                .remove("friction")
                .unwrap_or(toml::Value::Table(toml::Table::new()));
            let f: Friction = f.try_into().map_err(parse)?;
            check_friction(&Checker::new(&what), &f)
        } else {
            let p: RobotParams = toml::Value::Table(t).try_into().map_err(parse)?;
            p.validate(&what)
        }
    }

    /// Finds the valid start of every sample's chain: the mean if it passes the checks, else
    /// the first of [`PROBE_DRAWS`] draws of a fixed stream that does. Without one the report
    /// is refused: its mean or covariance lies outside the limits, not near them; the one line
    /// names the mean's first refused key and its allowed range.
    pub fn prepare(
        &mut self,
        robot: &toml::Table,
        scenario: &toml::Table,
        origin: &str,
    ) -> Result<(), ConfigError> {
        let at_mean = self.check_draw(&self.mean, robot, scenario, origin);
        let Err(e) = at_mean else {
            self.start = Some(self.mean.clone());
            return Ok(());
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        for _ in 0..PROBE_DRAWS {
            let x = self.draw(&mut rng);
            if self.check_draw(&x, robot, scenario, origin).is_ok() {
                self.start = Some(x);
                return Ok(());
            }
        }
        Err(ConfigError::Invalid {
            file: origin.to_string(),
            field: "robot_distribution".into(),
            msg: format!(
                "gives a valid robot neither at its mean nor in {PROBE_DRAWS} draws (the mean or \
                 covariance lies outside the limits): {e}"
            ),
        })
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
    use crate::run::scenario::Scenario;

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
        let mut d = d;
        d.prepare(&robot, &scenario, "r.json").unwrap();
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
        // Truncation, not clamping: no draw sits on the bound, and the frictions have the
        // half-normal's mean, 2 sqrt(2 / pi) = 1.596 N and 3 sqrt(2 / pi) = 2.394 N s/m
        // (standard errors 0.07 and 0.10 over 300 draws).
        assert!(xs.iter().all(|x| x[0] != 0.0 && x[1] != 0.0));
        let mean = |i: usize| xs.iter().map(|x| x[i]).sum::<f64>() / xs.len() as f64;
        assert!((mean(0) - 1.596).abs() < 0.3, "{}", mean(0));
        assert!((mean(1) - 2.394).abs() < 0.45, "{}", mean(1));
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
        let mut d = RobotDistribution::parse(&text, "r.json").unwrap();
        let (robot, scenario) = tables();
        d.prepare(&robot, &scenario, "r.json").unwrap();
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
        let mut d = RobotDistribution::parse(text, "r.json").unwrap();
        let (robot, scenario) = tables();
        let e = d
            .prepare(&robot, &scenario, "r.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("r.json: field `robot_distribution` gives a valid robot neither at its")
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
