//! The identification row: `identify` with its default options (the cutoff chosen from the
//! spectra, the filters, the fit and its covariance) on 20 s at 1 kHz of the proof's excitation
//! (`models/scenarios/identify_excite.toml`) run on the analytic plant with the scenario's
//! sensor noise. MuJoCo has no counterpart.

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::config::{run_err, BenchConfig, BenchError};
use super::harness::{Batch, Harness, Timing};
use crate::identify::measured::{Cutoff, MeasuredRun};
use crate::identify::pipeline::{identify, IdentifyOptions};
use crate::record::series::SeriesRecorder;
use crate::robot::kinematics::inverse_kinematics;
use crate::robot::{RobotModel, RobotParams};
use crate::run::build::run_scenario;
use crate::run::scenario::{PlantKind, Scenario};

const EXCITATION: &str = include_str!("../../../models/scenarios/identify_excite.toml");

/// What a robot's logger holds of the excitation: times, noisy limb lengths, the commands
/// (which the run's actuators followed with the scenario's force noise, so they are force
/// measurements with that error, as in a record).
type Logged = (Vec<f64>, Vec<Vector4<f64>>, Vec<Vector4<f64>>);

fn logged(robot: &RobotParams) -> Result<Logged, BenchError> {
    let mut s = Scenario::from_toml_str(EXCITATION, "<identify bench>")
        .map_err(|e| run_err("identify scenario", e))?;
    s.plant.kind = PlantKind::Analytic;
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let r = run_scenario(&s, robot, &mut rec).map_err(|e| run_err("identify run", e))?;
    if let Some(e) = r.error() {
        return Err(run_err("identify run", e));
    }
    let model = RobotModel::new(robot, s.controller.variant);
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let length = Normal::new(0.0, s.sensor.limb_length_noise_std)
        .map_err(|e| run_err("identify noise", e))?;
    let mut out: Logged = (Vec::new(), Vec::new(), Vec::new());
    // The series holds the true state: the encoders' noise is drawn here, as the run's sensor
    // draws it for a record. Sample k's command is held over its period; the last sample's
    // state is not acted on.
    let acted = rec.samples.len().saturating_sub(1);
    for sample in &rec.samples[..acted] {
        let q = inverse_kinematics(&model, &Vector4::from(sample.x));
        out.0.push(sample.t);
        out.1
            .push(q + Vector4::from_fn(|_, _| length.sample(&mut rng)));
        out.2.push(Vector4::from(sample.tau));
    }
    Ok(out)
}

/// One identification of the logged run, from the series to the estimate with its covariance.
pub fn time_identify(robot: &RobotParams, cfg: &BenchConfig) -> Result<Timing, BenchError> {
    let (t, q, tau) = logged(robot)?;
    let opts = IdentifyOptions::default();
    let mut h = Harness::from_config(cfg);
    // A call takes a few hundred ms: one per batch, fewer batches than the short rows.
    h.samples = cfg.samples.min(5);
    h.time(
        || Ok(()),
        |_, _| {
            let run = MeasuredRun::from_series(
                "bench",
                t.clone(),
                q.clone(),
                tau.clone(),
                true,
                Cutoff::Auto,
            )
            .map_err(|e| run_err("identify", e))?;
            let id = identify(&run, robot, &opts).map_err(|e| run_err("identify", e))?;
            std::hint::black_box(id);
            Ok(())
        },
        Batch::Fixed(1),
    )
}
