//! Study files: a base scenario, factors (grids or distributions) over any scenario key, the
//! controllers and plants to compare, and a seed. Expanded into runs with stable ids.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};

/// Most Monte Carlo samples per grid point a study may ask for.
pub const MAX_SAMPLES: usize = 10_000_000;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    pub name: String,
    /// Seed of the factor draws and of every run's own seed.
    pub seed: u64,
    /// Base scenario file (relative to the study file); the embedded paper setup if absent.
    #[serde(default)]
    pub base: Option<String>,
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

/// One run of the expanded study.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Position in the full expansion (shards slice on it).
    pub index: usize,
    /// `{sample:05}-{plant}-{controller}`: stable for a given study file.
    pub run_id: String,
    /// The factor combination (shared by every plant and controller).
    pub sample: usize,
    pub plant: PlantKind,
    pub controller: ControllerKind,
    /// Values of the factors, in the study's order.
    pub factor_values: Vec<f64>,
    pub scenario: Scenario,
}

/// A parsed, validated study.
#[derive(Debug, Clone)]
pub struct Study {
    pub file: StudyFile,
    /// The study text as read (hashed to detect a changed study).
    pub text: String,
    pub origin: String,
    pub base: Scenario,
    base_table: toml::Table,
}

impl Study {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = crate::config::read_config(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_str(&text, &origin, dir)
    }

    pub fn from_toml_str(text: &str, origin: &str, dir: &Path) -> Result<Self, ConfigError> {
        let c = Checker::new(origin);
        let bad = |field: String, msg: String| c.invalid(&field, msg);
        let file: StudyFile =
            toml::from_str(text).map_err(|e| ConfigError::parse(origin, text, &e))?;
        let base_text = match &file.base {
            Some(rel) => crate::config::read_config(&dir.join(rel))?,
            None => crate::run::scenario::DEFAULT_SCENARIO_TOML.to_string(),
        };
        let base0 = Scenario::from_toml_str(
            &base_text,
            file.base.as_deref().unwrap_or("<embedded scenario>"),
        )?;
        // The base as a complete table (every key present), with the study's overrides merged in.
        let mut table: toml::Table =
            toml::from_str(&base0.to_toml()).expect("a scenario round-trips");
        if let Some(over) = &file.scenario {
            merge(&mut table, over, "scenario").map_err(|m| bad(m.0, m.1))?;
        }
        let base = scenario_from_table(&table, origin, "scenario")?;
        if file.controllers.is_empty() {
            return Err(bad(
                "controllers".into(),
                "is empty; list at least one of \"ctc\", \"ga-ctc\"".into(),
            ));
        }
        if file.plants.is_empty() {
            return Err(bad(
                "plants".into(),
                "is empty; list at least one of \"analytic\", \"rapier\"".into(),
            ));
        }
        let mut any_dist = false;
        for (i, f) in file.factors.iter().enumerate() {
            let field = format!("factors[{i}] ({})", f.key);
            // The key must name a number in the scenario.
            let mut probe = table.clone();
            set_path(&mut probe, &f.key, 1.0).map_err(|m| bad(field.clone(), m))?;
            match (&f.grid, f.distribution) {
                (Some(_), Some(_)) => {
                    return Err(bad(
                        field,
                        "has both `grid` and `distribution`; give one".into(),
                    ))
                }
                (None, None) => {
                    return Err(bad(field, "has neither `grid` nor `distribution`".into()))
                }
                (Some(g), None) => {
                    if g.is_empty() {
                        return Err(bad(
                            field,
                            "has an empty grid; give at least one value".into(),
                        ));
                    }
                    for v in g {
                        check_value(&table, &f.key, *v, origin)
                            .map_err(|e| bad(field.clone(), e))?;
                    }
                }
                (None, Some(d)) => {
                    any_dist = true;
                    match d {
                        DistributionKind::Uniform | DistributionKind::LogUniform => {
                            let (Some(lo), Some(hi)) = (f.low, f.high) else {
                                return Err(bad(field, "needs `low` and `high`".into()));
                            };
                            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                                return Err(bad(
                                    field,
                                    format!("has an empty range [{lo}, {hi}]; need low < high"),
                                ));
                            }
                            if d == DistributionKind::LogUniform && lo <= 0.0 {
                                return Err(bad(
                                    field,
                                    format!("low = {lo}; a log-uniform range needs 0 < low < high"),
                                ));
                            }
                            for v in [lo, hi] {
                                check_value(&table, &f.key, v, origin)
                                    .map_err(|e| bad(field.clone(), e))?;
                            }
                        }
                        DistributionKind::Normal => {
                            let (Some(m), Some(s)) = (f.mean, f.std) else {
                                return Err(bad(field, "needs `mean` and `std`".into()));
                            };
                            c.finite(&format!("{field}.mean"), m)?;
                            c.positive(&format!("{field}.std"), s)?;
                            check_value(&table, &f.key, m, origin)
                                .map_err(|e| bad(field.clone(), e))?;
                        }
                    }
                }
            }
        }
        match (any_dist, file.samples) {
            (true, None) => {
                return Err(bad(
                    "samples".into(),
                    "is missing; distributions need a sample count".into(),
                ))
            }
            (_, Some(n)) => c.int_range("samples", n, 1, MAX_SAMPLES)?,
            _ => {}
        }
        Ok(Self {
            file,
            text: text.to_string(),
            origin: origin.to_string(),
            base,
            base_table: table,
        })
    }

    /// Factor column names.
    pub fn factor_keys(&self) -> Vec<String> {
        self.file.factors.iter().map(|f| f.key.clone()).collect()
    }

    /// Number of factor combinations (grid points x Monte Carlo samples).
    pub fn sample_count(&self) -> usize {
        let grid: usize = self
            .file
            .factors
            .iter()
            .filter_map(|f| f.grid.as_ref().map(|g| g.len()))
            .product();
        grid * self.file.samples.unwrap_or(1)
    }

    pub fn run_count(&self) -> usize {
        self.sample_count() * self.file.plants.len() * self.file.controllers.len()
    }

    /// Every run, in a fixed order. Scenarios that a factor value makes invalid are reported
    /// with the run id.
    pub fn expand(&self) -> Result<Vec<RunSpec>, ConfigError> {
        let factors = &self.file.factors;
        let grids: Vec<(usize, &Vec<f64>)> = factors
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.grid.as_ref().map(|g| (i, g)))
            .collect();
        let grid_points: usize = grids.iter().map(|(_, g)| g.len()).product();
        let mc = self.file.samples.unwrap_or(1);
        let mut runs = Vec::with_capacity(self.run_count());
        for sample in 0..grid_points * mc {
            let (mut gi, m) = (sample / mc, sample % mc);
            let mut values = vec![0.0; factors.len()];
            // Grid: the last factor varies fastest.
            for (fi, g) in grids.iter().rev() {
                values[*fi] = g[gi % g.len()];
                gi /= g.len();
            }
            for (fi, f) in factors.iter().enumerate() {
                if let Some(d) = f.distribution {
                    // One stream per (factor, grid point, sample): adding a factor leaves the others' draws alone.
                    let mut rng = ChaCha8Rng::seed_from_u64(mix(
                        self.file.seed,
                        fi as u64,
                        (sample / mc * mc + m) as u64,
                    ));
                    values[fi] = match d {
                        DistributionKind::Uniform => {
                            rng.random_range(f.low.unwrap()..f.high.unwrap())
                        }
                        DistributionKind::LogUniform => rng
                            .random_range(f.low.unwrap().ln()..f.high.unwrap().ln())
                            .exp(),
                        DistributionKind::Normal => {
                            let z: f64 = StandardNormal.sample(&mut rng);
                            f.mean.unwrap() + f.std.unwrap() * z
                        }
                    };
                }
            }
            let mut table = self.base_table.clone();
            for (f, v) in factors.iter().zip(&values) {
                set_path(&mut table, &f.key, *v).expect("checked at load");
            }
            table.insert(
                "seed".into(),
                toml::Value::Integer((mix(self.file.seed, u64::MAX, sample as u64) >> 1) as i64),
            );
            for &plant in &self.file.plants {
                for &controller in &self.file.controllers {
                    let run_id = format!("{sample:05}-{}-{}", plant.as_str(), controller.as_str());
                    let mut scenario =
                        scenario_from_table(&table, &self.origin, &format!("run {run_id}"))?;
                    scenario.plant.kind = plant;
                    scenario.controller.kind = controller;
                    scenario.name = format!("{}/{run_id}", self.file.name);
                    runs.push(RunSpec {
                        index: runs.len(),
                        run_id,
                        sample,
                        plant,
                        controller,
                        factor_values: values.clone(),
                        scenario,
                    });
                }
            }
        }
        Ok(runs)
    }
}

/// SplitMix64-style mixing of a seed with two indices.
fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut z =
        seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn scenario_from_table(
    table: &toml::Table,
    origin: &str,
    what: &str,
) -> Result<Scenario, ConfigError> {
    let text = toml::to_string(table).expect("a table serialises");
    Scenario::from_toml_str(&text, &format!("{origin} ({what})"))
}

/// A value must keep the scenario valid (e.g. a negative mass scale is refused here).
fn check_value(table: &toml::Table, key: &str, v: f64, origin: &str) -> Result<(), String> {
    let mut t = table.clone();
    set_path(&mut t, key, v)?;
    scenario_from_table(&t, origin, key)
        .map(|_| ())
        .map_err(|e| format!("value {v} is not allowed: {e}"))
}

/// Merges `over` into `base` recursively; every key of `over` must exist in `base`.
fn merge(base: &mut toml::Table, over: &toml::Table, at: &str) -> Result<(), (String, String)> {
    for (k, v) in over {
        let path = format!("{at}.{k}");
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o, &path)?,
            (Some(slot), _) => *slot = v.clone(),
            (None, _) if at == "scenario" && matches!(k.as_str(), "name") => {
                base.insert(k.clone(), v.clone());
            }
            (None, _) => return Err((path, "is not a scenario key".into())),
        }
    }
    Ok(())
}

/// Sets the number at a dotted path with optional `[i]` indices; errors name what is wrong.
pub fn set_path(table: &mut toml::Table, key: &str, v: f64) -> Result<(), String> {
    let mut parts: Vec<(String, Vec<usize>)> = Vec::new();
    for seg in key.split('.') {
        let (name, rest) = seg
            .split_once('[')
            .map(|(n, r)| (n, format!("[{r}")))
            .unwrap_or((seg, String::new()));
        let mut idx = Vec::new();
        for p in rest.split('[').filter(|p| !p.is_empty()) {
            let n = p
                .strip_suffix(']')
                .and_then(|n| n.parse::<usize>().ok())
                .ok_or(format!("`{key}`: malformed index `[{p}`"))?;
            idx.push(n);
        }
        if name.is_empty() {
            return Err(format!("`{key}`: empty key segment"));
        }
        parts.push((name.to_string(), idx));
    }
    let unknown = || {
        format!("unknown factor `{key}`: not a numeric scenario key (e.g. mismatch.platform_mass_scale, friction.coulomb, disturbance.force_amplitude, controller.kp[0])")
    };
    let mut cur: &mut toml::Value = table.get_mut(&parts[0].0).ok_or_else(unknown)?;
    for (k, (name, idx)) in parts.iter().enumerate() {
        if k > 0 {
            cur = cur
                .as_table_mut()
                .and_then(|t| t.get_mut(name))
                .ok_or_else(unknown)?;
        }
        for i in idx {
            let arr = cur.as_array_mut().ok_or_else(unknown)?;
            let len = arr.len();
            cur = arr
                .get_mut(*i)
                .ok_or(format!("`{key}`: index {i} out of range [0, {})", len))?;
        }
    }
    match cur {
        toml::Value::Float(f) => *f = v,
        toml::Value::Integer(i) => {
            if v.fract() != 0.0 {
                return Err(format!("`{key}` takes whole numbers; {v} is not"));
            }
            *i = v as i64;
        }
        _ => return Err(unknown()),
    }
    Ok(())
}
