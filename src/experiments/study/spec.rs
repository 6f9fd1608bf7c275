//! Study files: a base scenario, factors (grids or distributions) over any scenario key, an
//! optional robot distribution from an identification report, the controllers and plants to
//! compare, and a seed. Runs are generated one at a time from their index ([`super::expand`]).

use serde::{Deserialize, Serialize};

use super::keys::{overlap, set_path, KeyError, FIXED_COLUMNS};
use super::resolved::Resolved;
use super::robot_draw::RobotDistribution;
use crate::config::{Checker, ConfigError};
use crate::robot::RobotParams;
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};

/// Most Monte Carlo samples per grid point a study may ask for.
pub const MAX_SAMPLES: usize = 10_000_000;
/// Most runs a study may expand to (grid points x samples x plants x controllers): run ids
/// and indices stay well inside 64 bits, and the output estimate stays meaningful.
pub const MAX_RUNS: u64 = 1_000_000_000;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    pub name: String,
    /// Seed of the factor draws and of every run's own seed.
    pub seed: u64,
    /// Base scenario file (relative to the study file); the embedded paper setup if absent.
    #[serde(default)]
    pub base: Option<String>,
    /// Identification report (JSON, relative to the study file) whose `robot_distribution`
    /// each sample draws the plant's robot from.
    #[serde(default)]
    pub robot_from: Option<String>,
    /// Who gets the drawn robot: the plant only (default) or the controller's model too.
    #[serde(default)]
    pub robot_draw_for: RobotDrawFor,
    /// Overrides of the base scenario, with the keys of a scenario file.
    #[serde(default)]
    pub scenario: Option<toml::Table>,
    #[serde(default = "default_controllers")]
    pub controllers: Vec<ControllerKind>,
    #[serde(default = "default_plants")]
    pub plants: Vec<PlantKind>,
    /// Monte Carlo samples per grid point when any factor is a distribution.
    #[serde(default)]
    pub samples: Option<usize>,
    #[serde(default)]
    pub factors: Vec<Factor>,
}

/// Who gets the robot drawn from `robot_from`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobotDrawFor {
    /// The plant is the drawn robot; the controller keeps the nominal model (robustness of a
    /// controller designed on the nominal parameters against what identification allows).
    #[default]
    Plant,
    /// Plant and controller both use the drawn robot (a perfectly identified robot).
    PlantAndController,
}

fn default_controllers() -> Vec<ControllerKind> {
    vec![ControllerKind::Ctc]
}
fn default_plants() -> Vec<PlantKind> {
    vec![PlantKind::Analytic]
}

/// One factor: a scenario key (dotted path, `[i]` for array entries, e.g.
/// `mismatch.platform_mass_scale`, `mismatch.base_point_offset[0][2]`, `controller.kp[0]`)
/// and either a grid of values or a distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Factor {
    pub key: String,
    #[serde(default)]
    pub grid: Option<Vec<f64>>,
    #[serde(default)]
    pub distribution: Option<DistributionKind>,
    /// uniform / log-uniform bounds.
    #[serde(default)]
    pub low: Option<f64>,
    #[serde(default)]
    pub high: Option<f64>,
    /// normal parameters.
    #[serde(default)]
    pub mean: Option<f64>,
    #[serde(default)]
    pub std: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DistributionKind {
    Uniform,
    Normal,
    LogUniform,
}

/// A parsed, validated study, built from its resolved inputs only.
#[derive(Debug, Clone)]
pub struct Study {
    pub file: StudyFile,
    /// The study text and every file it depends on, as read.
    pub resolved: Resolved,
    pub origin: String,
    pub base: Scenario,
    /// The nominal robot (the controller's model, and the plant's unless drawn).
    pub robot: RobotParams,
    pub(super) base_table: toml::Table,
    pub(super) robot_table: toml::Table,
    pub(super) robot_dist: Option<RobotDistribution>,
    /// Grid points x samples: checked, at most [`MAX_RUNS`].
    sample_count: u64,
}

impl Study {
    /// Reads a study file and the files it names; `robot` is the robot file (None: embedded).
    pub fn load(
        path: &std::path::Path,
        robot: Option<&std::path::Path>,
    ) -> Result<Self, ConfigError> {
        let resolved = Resolved::read_inputs(path, robot)?;
        Self::from_resolved(resolved, &path.display().to_string())
    }

    /// Loads the study stored in a study directory (`resolved/`), for merge and report.
    pub fn load_dir(dir: &std::path::Path) -> Result<Self, super::StudyError> {
        let resolved = Resolved::read(dir)?;
        let origin = dir.join("resolved/study.toml").display().to_string();
        Ok(Self::from_resolved(resolved, &origin)?)
    }

    /// Builds the study from its resolved inputs; `origin` names the study file in errors.
    pub fn from_resolved(resolved: Resolved, origin: &str) -> Result<Self, ConfigError> {
        let c = Checker::new(origin);
        let bad = |field: &str, msg: String| c.invalid(field, msg);
        let file: StudyFile = toml::from_str(&resolved.study)
            .map_err(|e| ConfigError::parse(origin, &resolved.study, &e))?;
        let base_origin = file.base.as_deref().unwrap_or("<embedded scenario>");
        let base_text = resolved
            .base
            .as_deref()
            .unwrap_or(crate::run::scenario::DEFAULT_SCENARIO_TOML);
        let base0 = Scenario::from_toml_str(base_text, base_origin)?;
        // The base as a complete table (every key present), with the study's overrides merged in.
        let mut table: toml::Table =
            toml::from_str(&base0.to_toml()).expect("a scenario round-trips");
        if let Some(over) = &file.scenario {
            merge(&mut table, over, "scenario").map_err(|m| bad(&m.0, m.1))?;
        }
        let base = scenario_from_table(&table, origin, "scenario")?;
        // Complete again: an event the overrides add gets its default keys (payload_position).
        let table: toml::Table = toml::from_str(&base.to_toml()).expect("a scenario round-trips");
        let robot = RobotParams::from_toml_str(&resolved.robot, "robot file")?;
        let robot_table: toml::Table =
            toml::from_str(&toml::to_string(&robot).expect("robot serialises"))
                .expect("a robot round-trips");
        check_lists(&file, &c)?;
        check_factors(&file, &table, &c, origin)?;
        let robot_dist = robot_distribution(&file, &resolved, &robot_table, &table, &c)?;
        let sample_count = count_samples(&file, origin)?;
        Ok(Self {
            file,
            resolved,
            origin: origin.to_string(),
            base,
            robot,
            base_table: table,
            robot_table,
            robot_dist,
            sample_count,
        })
    }

    /// Value columns: the factors' keys, then the drawn robot's keys.
    pub fn factor_keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = self.file.factors.iter().map(|f| f.key.clone()).collect();
        if let Some(d) = &self.robot_dist {
            keys.extend(d.keys.iter().cloned());
        }
        keys
    }

    /// Number of factor combinations (grid points x Monte Carlo samples).
    pub fn sample_count(&self) -> u64 {
        self.sample_count
    }

    /// Runs per sample: one per plant and controller.
    pub fn runs_per_sample(&self) -> u64 {
        (self.file.plants.len() * self.file.controllers.len()) as u64
    }

    /// Every run of the study; at most [`MAX_RUNS`] (checked at load).
    pub fn run_count(&self) -> u64 {
        self.sample_count * self.runs_per_sample()
    }
}

/// `controllers` and `plants` each name at least one.
fn check_lists(file: &StudyFile, c: &Checker) -> Result<(), ConfigError> {
    let bad = |field: &str, msg: String| c.invalid(field, msg);
    if file.controllers.is_empty() {
        return Err(bad(
            "controllers",
            "is empty; list at least one of \"ctc\", \"ga-ctc\"".into(),
        ));
    }
    if file.plants.is_empty() {
        return Err(bad(
            "plants",
            "is empty; list at least one of \"analytic\", \"rapier\"".into(),
        ));
    }
    Ok(())
}

/// Every factor: not a reserved name, not overlapping an earlier one, a number of the scenario
/// (`table`), a valid grid or distribution; `samples` given exactly when a factor is a
/// distribution.
fn check_factors(
    file: &StudyFile,
    table: &toml::Table,
    c: &Checker,
    origin: &str,
) -> Result<(), ConfigError> {
    let bad = |field: &str, msg: String| c.invalid(field, msg);
    let mut any_dist = false;
    for (i, f) in file.factors.iter().enumerate() {
        let field = format!("factors[{i}] ({})", f.key);
        if FIXED_COLUMNS.contains(&f.key.as_str()) {
            return Err(bad(
                &field,
                format!(
                    "uses a reserved name (a column of every table); reserved: {}",
                    FIXED_COLUMNS.join(", ")
                ),
            ));
        }
        if let Some(g) = file.factors[..i].iter().find(|g| overlap(&g.key, &f.key)) {
            return Err(bad(
                &field,
                format!(
                    "addresses the same value as an earlier factor's key `{}`; keep one",
                    g.key
                ),
            ));
        }
        // The key must name a number in the scenario.
        let mut probe = table.clone();
        set_path(&mut probe, &f.key, 1.0).map_err(|e| bad(&field, e.to_string()))?;
        if let (Some(DistributionKind::Normal), Some(m), Some(s)) = (f.distribution, f.mean, f.std)
        {
            c.finite(&format!("{field}.mean"), m)?;
            c.positive(&format!("{field}.std"), s)?;
        }
        any_dist |= check_factor(f, table, origin).map_err(|e| bad(&field, e.to_string()))?;
    }
    match (any_dist, file.samples) {
        (true, None) => {
            return Err(bad(
                "samples",
                "is missing; distributions need a sample count".into(),
            ))
        }
        (_, Some(n)) => c.int_range("samples", n, 1, MAX_SAMPLES)?,
        _ => {}
    }
    Ok(())
}

/// The robot distribution of `robot_from`, its keys checked against the robot and the
/// scenario and against the factors.
fn robot_distribution(
    file: &StudyFile,
    resolved: &Resolved,
    robot_table: &toml::Table,
    table: &toml::Table,
    c: &Checker,
) -> Result<Option<RobotDistribution>, ConfigError> {
    let bad = |field: &str, msg: String| c.invalid(field, msg);
    Ok(match (&file.robot_from, &resolved.robot_from) {
        (Some(name), Some(text)) => {
            let mut d = RobotDistribution::parse(text, name)?;
            d.check_keys(robot_table, table, name)?;
            d.prepare(robot_table, table, name)?;
            let both = d.keys.iter().find_map(|k| {
                file.factors
                    .iter()
                    .find(|f| overlap(&f.key, k))
                    .map(|f| (k, &f.key))
            });
            if let Some((k, f)) = both {
                return Err(bad(
                    "robot_from",
                    format!(
                        "`{k}` of {name} and the factor `{f}` address the same value; keep one"
                    ),
                ));
            }
            Some(d)
        }
        (Some(name), None) => {
            return Err(bad(
                "robot_from",
                format!("names {name}, which was not read with the study"),
            ))
        }
        (None, _) => None,
    })
}

/// Grid points x samples x plants x controllers with checked arithmetic, bounded by
/// [`MAX_RUNS`]; returns the sample count.
fn count_samples(file: &StudyFile, origin: &str) -> Result<u64, ConfigError> {
    let c = Checker::new(origin);
    let too_many = || {
        c.invalid(
            "factors",
            format!(
                "expand to more than {MAX_RUNS} runs (grid points x samples x plants x controllers); allowed range [1, {MAX_RUNS}]"
            ),
        )
    };
    let mut n: u64 = file.samples.unwrap_or(1) as u64;
    for g in file.factors.iter().filter_map(|f| f.grid.as_ref()) {
        n = n.checked_mul(g.len() as u64).ok_or_else(too_many)?;
    }
    let runs = n
        .checked_mul((file.plants.len() * file.controllers.len()) as u64)
        .ok_or_else(too_many)?;
    if runs > MAX_RUNS {
        return Err(c.invalid(
            "factors",
            format!(
                "expand to {runs} runs (grid points x samples x plants x controllers); allowed range [1, {MAX_RUNS}]"
            ),
        ));
    }
    Ok(n)
}

/// A factor whose grid or distribution cannot be run; the message follows the factor's name.
#[derive(Debug, thiserror::Error)]
pub enum FactorError {
    #[error("has both `grid` and `distribution`; give one")]
    GridAndDistribution,
    #[error("has neither `grid` nor `distribution`")]
    NoValues,
    #[error("has an empty grid; give at least one value")]
    EmptyGrid,
    #[error("has {value} in its grid; allowed: finite numbers")]
    NonFiniteGrid { value: f64 },
    #[error("needs `low` and `high`")]
    NoRange,
    #[error("has an empty range [{low}, {high}]; need low < high")]
    EmptyRange { low: f64, high: f64 },
    #[error("low = {low}; a log-uniform range needs 0 < low < high")]
    LogLow { low: f64 },
    #[error("needs `mean` and `std`")]
    NoMeanStd,
    #[error(transparent)]
    Key(#[from] KeyError),
    /// The value makes the scenario invalid (the scenario's own error).
    #[error("value {value} is not allowed: {source}")]
    Value { value: f64, source: ConfigError },
}

/// Checks one factor's grid or distribution; true for a distribution.
fn check_factor(f: &Factor, table: &toml::Table, origin: &str) -> Result<bool, FactorError> {
    let check = |v: f64| check_value(table, &f.key, v, origin);
    match (&f.grid, f.distribution) {
        (Some(_), Some(_)) => Err(FactorError::GridAndDistribution),
        (None, None) => Err(FactorError::NoValues),
        (Some(g), None) => {
            if g.is_empty() {
                return Err(FactorError::EmptyGrid);
            }
            if let Some(v) = g.iter().find(|v| !v.is_finite()) {
                return Err(FactorError::NonFiniteGrid { value: *v });
            }
            g.iter().try_for_each(|v| check(*v))?;
            Ok(false)
        }
        (None, Some(d)) => {
            match d {
                DistributionKind::Uniform | DistributionKind::LogUniform => {
                    let (Some(lo), Some(hi)) = (f.low, f.high) else {
                        return Err(FactorError::NoRange);
                    };
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(FactorError::EmptyRange { low: lo, high: hi });
                    }
                    if d == DistributionKind::LogUniform && lo <= 0.0 {
                        return Err(FactorError::LogLow { low: lo });
                    }
                    check(lo)?;
                    check(hi)?;
                }
                DistributionKind::Normal => {
                    // mean and std themselves are checked by the caller, under their own names.
                    let (Some(m), Some(_)) = (f.mean, f.std) else {
                        return Err(FactorError::NoMeanStd);
                    };
                    // The tails may still leave the allowed range: such a draw is a failed row.
                    check(m)?;
                }
            }
            Ok(true)
        }
    }
}

pub(super) fn scenario_from_table(
    table: &toml::Table,
    origin: &str,
    what: &str,
) -> Result<Scenario, ConfigError> {
    let text = toml::to_string(table).expect("a table serialises");
    Scenario::from_toml_str(&text, &format!("{origin} ({what})"))
}

/// A value must keep the scenario valid (e.g. a negative mass scale is refused here).
fn check_value(table: &toml::Table, key: &str, v: f64, origin: &str) -> Result<(), FactorError> {
    let mut t = table.clone();
    set_path(&mut t, key, v)?;
    scenario_from_table(&t, origin, key)
        .map(|_| ())
        .map_err(|source| FactorError::Value { value: v, source })
}

/// Merges `over` into `base` recursively; every key of `over` must exist in `base`.
fn merge(base: &mut toml::Table, over: &toml::Table, at: &str) -> Result<(), (String, String)> {
    for (k, v) in over {
        let path = format!("{at}.{k}");
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o, &path)?,
            (Some(slot), _) => *slot = v.clone(),
            // Keys a complete scenario may leave out: its name, and plant events when it has none.
            (None, _) if at == "scenario" && matches!(k.as_str(), "name" | "event") => {
                base.insert(k.clone(), v.clone());
            }
            (None, _) => return Err((path, "is not a scenario key".into())),
        }
    }
    Ok(())
}
