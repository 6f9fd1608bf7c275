//! `upsps-twin inverse-dynamics`: tau for each row of a CSV of states
//! ([`upsps_twin::robot::states_csv`] reads and computes).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::robot::states_csv::forces_of_states;
use upsps_twin::robot::{RobotModel, RobotParams, Variant};

#[derive(clap::Args)]
pub struct InverseDynamicsArgs {
    /// CSV with header z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,ddz,ddphi_x,ddphi_y,ddphi_z (SI, rad).
    #[arg(long)]
    input: PathBuf,
    /// Output CSV tau0,tau1,tau2,tau3 (N); standard output if absent.
    #[arg(long)]
    output: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "exact")]
    variant: Variant,
}

pub fn run(
    robot: &RobotParams,
    robot_path: Option<&Path>,
    args: &InverseDynamicsArgs,
) -> Result<()> {
    Files::new()
        .input("--input", Some(&args.input))
        .input("--robot", robot_path)
        .output("--output", args.output.as_deref())
        .check()?;
    let file = args.input.display().to_string();
    let bytes = std::fs::read(&args.input).with_context(|| format!("{file}: cannot read"))?;
    let model = RobotModel::new(robot, args.variant);
    let out = forces_of_states(&model, &bytes, &file)?;
    match &args.output {
        Some(p) => write_atomic(p, out.as_bytes())?,
        // A closed pipe (`| head`) ends the output quietly.
        None => {
            let _ = std::io::stdout().write_all(out.as_bytes());
        }
    }
    Ok(())
}
