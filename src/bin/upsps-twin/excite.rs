//! `upsps-twin excite`: designs an excitation trajectory and writes it as a scenario file that
//! `simulate` runs as it is (docs/excitation.md).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use std::io::Write;

use upsps_twin::config::outputs::{commit_all, AtomicFile, Files};

use upsps_twin::identify::excite::{design, ExciteSettings, DEFAULT_CENTRE};
use upsps_twin::identify::excite_export::limb_csv;
use upsps_twin::robot::parameter_groups::EstimateSet;
use upsps_twin::robot::{RobotModel, RobotParams, Variant};
use upsps_twin::run::scenario::{FourierConfig, Scenario, TrajectoryKind};

#[derive(clap::Args)]
pub struct ExciteArgs {
    /// Length of the trajectory and of the run (s).
    #[arg(long, default_value_t = ExciteSettings::default().duration)]
    duration: f64,
    /// Seed of the optimiser (the design is the same for the same seed).
    #[arg(long, default_value_t = i128::from(ExciteSettings::default().seed), allow_negative_numbers = true)]
    seed: i128,
    /// Harmonics H of the Fourier series of every axis.
    #[arg(long, default_value_t = ExciteSettings::default().harmonics)]
    harmonics: usize,
    /// Cost evaluations the optimiser may spend.
    #[arg(long, default_value_t = ExciteSettings::default().evaluations)]
    evaluations: usize,
    /// What the identification will estimate (as `identify --estimate`): the design
    /// separates these parameters.
    #[arg(long, default_value_t = EstimateSet::DEFAULT)]
    estimate: EstimateSet,
    /// The scenario file to write.
    #[arg(long, default_value = "excite.toml")]
    out: PathBuf,
    /// Also write the motion for the robot's own controller: a CSV of t (s), the limb lengths
    /// q0..q3 (m) and their rates dq0..dq3 (m/s) at every control period.
    #[arg(long)]
    export: Option<PathBuf>,
}

/// The largest seed a scenario file holds (TOML integers are signed 64-bit).
const MAX_SEED: u64 = i64::MAX as u64;

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &ExciteArgs) -> Result<()> {
    Files::new()
        .input("--robot", robot_path)
        .output("--out", Some(&args.out))
        .output("--export", args.export.as_deref())
        .check()?;
    // The seed is written into the scenario: checked against what the file holds, before the
    // optimisation, not after it.
    if !(0..=i128::from(MAX_SEED)).contains(&args.seed) {
        bail!(
            "--seed {}: allowed range [0, {MAX_SEED}] (the scenario's `seed`)",
            args.seed
        );
    }
    let seed = args.seed as u64;
    let settings = ExciteSettings {
        duration: args.duration,
        harmonics: args.harmonics,
        seed,
        evaluations: args.evaluations,
        set: args.estimate,
        ..Default::default()
    };
    let model = RobotModel::new(robot, Variant::Exact);
    let d = design(&model, &settings)?;
    let mut s = Scenario {
        name: format!("excite-seed-{seed}"),
        seed,
        duration: args.duration,
        ..Default::default()
    };
    s.trajectory.kind = TrajectoryKind::Fourier;
    s.trajectory.duration = args.duration;
    let mut table = FourierConfig::from_fourier(&d.fourier);
    // The centre as written in degrees, not read back from radians (same value, no rounding).
    table.centre = DEFAULT_CENTRE;
    s.trajectory.fourier = Some(table);
    // Every control period recorded: the identification wants 1 kHz samples.
    s.record.decimation = 1;
    // The run is of the robot alone: the paper's disturbance wrench (Eq. 34) tests a
    // controller, and is a force that no model of the robot holds (it would bias the fit).
    s.disturbance.enabled = false;
    let file = args.out.display().to_string();
    // The written file must read back as the scenario designed (and pass every check); the
    // export is of what was written, which is what `simulate` follows.
    let written = Scenario::from_toml_str(&s.to_toml(), &file).context("the designed scenario")?;
    let limbs = match &args.export {
        Some(_) => Some(limb_csv(&model, &written)?),
        None => None,
    };
    let e = &d.extremes;
    let text = format!(
        "# Excitation trajectory by `upsps-twin excite --duration {} --seed {} --harmonics {} \
         --evaluations {}`.\n# cond(base regressor) = {:.6e} along the path sampled at 50 Hz \
         (1000 samples at most); worst at 1 kHz: stroke clearance {:.4} m, |q_dot| {:.4} m/s, |q_dd| {:.4} m/s^2, cond(J) {:.1}.\n{}",
        args.duration,
        args.seed,
        args.harmonics,
        args.evaluations,
        d.condition,
        e.stroke_clearance,
        e.max_limb_speed,
        e.max_limb_acceleration,
        e.max_jacobian_condition,
        s.to_toml()
    );
    // The scenario and its export are one result: both land, or neither does.
    let mut contents = vec![(&args.out, text)];
    if let (Some(path), Some(csv)) = (&args.export, limbs) {
        contents.push((path, csv));
    }
    let mut files = Vec::with_capacity(contents.len());
    for (path, bytes) in &contents {
        let mut f = AtomicFile::create(path)?;
        f.write_all(bytes.as_bytes()).map_err(|e| f.error(e))?;
        files.push(f);
    }
    commit_all(&mut files)?;
    say!(
        "excite: cond(base regressor) = {:.4e} after {} evaluations (seed {}); worst along the \
         path: stroke clearance {:.1} mm, |q_dot| {:.3} m/s, |q_dd| {:.3} m/s^2, cond(J) {:.0}",
        d.condition,
        d.evaluations,
        args.seed,
        e.stroke_clearance * 1e3,
        e.max_limb_speed,
        e.max_limb_acceleration,
        e.max_jacobian_condition
    );
    say!("wrote {file}");
    if let Some(path) = &args.export {
        say!(
            "wrote {} ({} rows at {} s)",
            path.display(),
            written.steps() + 1,
            written.control_period
        );
    }
    Ok(())
}
