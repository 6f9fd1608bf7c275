//! Runs generated one at a time from the study and their index: no run list is ever held, so
//! a study of 10^7 runs starts at once and its memory does not grow with its size. Every draw
//! comes from a ChaCha stream seeded from (study seed, stream, sample), so a run's inputs
//! depend only on the study and its index, whatever the threads or the sharding.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::keys::set_path;
use super::spec::{scenario_from_table, DistributionKind, RobotDrawFor, Study};
use crate::config::ConfigError;
use crate::robot::RobotParams;
use crate::run::scenario::{ControllerKind, PlantKind, Scenario};

/// One run of the study.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Position in the full expansion (shards slice on it).
    pub index: u64,
    /// `{sample:05}-{plant}-{controller}`: stable for a given study.
    pub run_id: String,
    /// The factor combination (shared by every plant and controller).
    pub sample: u64,
    pub plant: PlantKind,
    pub controller: ControllerKind,
    /// Values of the factors, then of the drawn robot, in [`Study::factor_keys`] order.
    pub factor_values: Vec<f64>,
    pub seed: u64,
    /// What to run, or why these values cannot run (a draw outside the allowed range).
    pub setup: Result<RunSetup, Arc<ConfigError>>,
}

/// A runnable run.
#[derive(Debug, Clone)]
pub struct RunSetup {
    pub scenario: Scenario,
    pub plant_robot: RobotParams,
    pub controller_robot: RobotParams,
}

/// Stream ids besides the factors' indices.
const SEED_STREAM: u64 = u64::MAX;
const ROBOT_STREAM: u64 = u64::MAX - 1;

/// SplitMix64-style mixing of a seed with two indices.
fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut z =
        seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The run id of an index (without generating the run).
pub fn run_id(study: &Study, index: u64) -> String {
    let (sample, p, c) = split(study, index);
    format!(
        "{sample:05}-{}-{}",
        study.file.plants[p].as_str(),
        study.file.controllers[c].as_str()
    )
}

/// index = (sample x plants + plant) x controllers + controller.
fn split(study: &Study, index: u64) -> (u64, usize, usize) {
    let per = study.runs_per_sample();
    let nc = study.file.controllers.len() as u64;
    let r = index % per;
    (index / per, (r / nc) as usize, (r % nc) as usize)
}

impl Study {
    /// The run at `index` (< [`Study::run_count`]).
    pub fn run(&self, index: u64) -> RunSpec {
        let (sample, p, c) = split(self, index);
        let (plant, controller) = (self.file.plants[p], self.file.controllers[c]);
        let run_id = run_id(self, index);
        let mut values = self.factor_values(sample);
        let seed = mix(self.file.seed, SEED_STREAM, sample) >> 1;
        let mut robot = self.robot_table.clone();
        let mut table = self.base_table.clone();
        for (f, v) in self.file.factors.iter().zip(&values) {
            set_path(&mut table, &f.key, *v).expect("checked at load");
        }
        let mut drawn_valid = Ok(());
        if let Some(d) = &self.robot_dist {
            let mut rng = ChaCha8Rng::seed_from_u64(mix(self.file.seed, ROBOT_STREAM, sample));
            let (drawn, valid) =
                d.draw_valid(&mut rng, &self.robot_table, &self.base_table, &self.origin);
            d.apply(&drawn, &mut robot, &mut table)
                .expect("checked at load");
            values.extend(drawn);
            drawn_valid = valid.map_err(Arc::new);
        }
        table.insert("seed".into(), toml::Value::Integer(seed as i64));
        let setup = drawn_valid.and_then(|()| self.setup(&table, &robot, &run_id));
        let setup = setup.map(|mut s| {
            s.scenario.plant.kind = plant;
            s.scenario.controller.kind = controller;
            s.scenario.name = format!("{}/{run_id}", self.file.name);
            s
        });
        RunSpec {
            index,
            run_id,
            sample,
            plant,
            controller,
            factor_values: values,
            seed,
            setup,
        }
    }

    fn setup(
        &self,
        table: &toml::Table,
        robot: &toml::Table,
        run_id: &str,
    ) -> Result<RunSetup, Arc<ConfigError>> {
        let scenario = scenario_from_table(table, &self.origin, &format!("run {run_id}"))?;
        let plant_robot = match &self.robot_dist {
            None => self.robot.clone(),
            Some(_) => {
                let text = toml::to_string(robot).expect("a table serialises");
                RobotParams::from_toml_str(&text, &format!("drawn robot of run {run_id}"))?
            }
        };
        let controller_robot = match self.file.robot_draw_for {
            RobotDrawFor::Plant => self.robot.clone(),
            RobotDrawFor::PlantAndController => plant_robot.clone(),
        };
        Ok(RunSetup {
            scenario,
            plant_robot,
            controller_robot,
        })
    }

    /// The factor values of one sample: grid coordinates (the last factor varies fastest),
    /// then one draw per distribution factor from its own stream, so adding a factor leaves
    /// the other factors' draws alone.
    fn factor_values(&self, sample: u64) -> Vec<f64> {
        let factors = &self.file.factors;
        let mc = self.file.samples.unwrap_or(1) as u64;
        let mut gi = sample / mc;
        let mut values = vec![0.0; factors.len()];
        for (fi, f) in factors.iter().enumerate().rev() {
            if let Some(g) = &f.grid {
                values[fi] = g[(gi % g.len() as u64) as usize];
                gi /= g.len() as u64;
            }
        }
        for (fi, f) in factors.iter().enumerate() {
            let Some(d) = f.distribution else { continue };
            let mut rng = ChaCha8Rng::seed_from_u64(mix(self.file.seed, fi as u64, sample));
            let (lo, hi) = (f.low.unwrap_or(0.0), f.high.unwrap_or(1.0));
            values[fi] = match d {
                DistributionKind::Uniform => rng.random_range(lo..hi),
                DistributionKind::LogUniform => rng.random_range(lo.ln()..hi.ln()).exp(),
                DistributionKind::Normal => {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    f.mean.unwrap_or(0.0) + f.std.unwrap_or(1.0) * z
                }
            };
        }
        values
    }
}
