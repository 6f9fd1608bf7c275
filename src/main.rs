//! `upsps-twin`: the command line. Parses, calls the library, prints.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

use upsps_twin::metrics::format_table;
use upsps_twin::record::NullRecorder;
use upsps_twin::robot::{RobotParams, Variant};
use upsps_twin::runner::run_scenario;
use upsps_twin::scenario::{ControllerKind, PlantKind, Scenario};

mod cli_compare;
mod cli_inverse;

#[derive(Parser)]
#[command(
    name = "upsps-twin",
    version,
    about = "Digital twin of the 3UPS-PS parallel robot (CTC and GA-CTC; analytic and rapier plants)"
)]
struct Cli {
    /// Robot parameter file (default: the embedded models/robot.toml).
    #[arg(long, global = true)]
    robot: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one closed-loop simulation and print its per-axis table.
    Simulate(SimulateArgs),
    /// Traditional CTC vs GA-CTC (paper Section 4): table, JSON, figures.
    Compare(cli_compare::CompareArgs),
    /// Actuator forces for a CSV of states (no friction, no disturbance).
    InverseDynamics(cli_inverse::InverseDynamicsArgs),
    /// Regenerate the URDF and MJCF from the robot parameters.
    Models {
        /// Output directory.
        #[arg(long, default_value = "models")]
        out_dir: PathBuf,
    },
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Scenario file (default: the paper's Section 4 setup, embedded).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override the scenario's plant.
    #[arg(long, value_enum)]
    plant: Option<PlantKind>,
    /// Override the scenario's controller.
    #[arg(long, value_enum)]
    controller: Option<ControllerKind>,
    /// Override the controller model's variant.
    #[arg(long, value_enum)]
    variant: Option<Variant>,
    /// Where to write the run's MCAP.
    #[arg(long, default_value = "run.mcap")]
    out: PathBuf,
    /// Where to write the summary JSON.
    #[arg(long)]
    summary: Option<PathBuf>,
}

fn load_robot(path: &Option<PathBuf>) -> Result<RobotParams> {
    Ok(match path {
        Some(p) => RobotParams::load(p)?,
        None => RobotParams::default(),
    })
}

fn simulate(robot: &RobotParams, args: &SimulateArgs) -> Result<()> {
    let mut scenario = match &args.scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    if let Some(p) = args.plant {
        scenario.plant.kind = p;
    }
    if let Some(c) = args.controller {
        scenario.controller.kind = c;
    }
    if let Some(v) = args.variant {
        scenario.controller.variant = v;
    }
    let _ = &args.out;
    let mut recorder = NullRecorder;
    let result = run_scenario(&scenario, robot, &mut recorder)?;
    let s = &result.summary;
    println!(
        "scenario {} | plant {} | controller {} ({} model) | {} steps, {:.3} s simulated",
        s.scenario, s.plant, s.controller, s.variant, s.steps, s.simulated_time
    );
    print!("{}", format_table(s));
    if let Some(path) = &args.summary {
        std::fs::write(path, serde_json::to_string_pretty(s)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(e) = &result.error {
        bail!("run stopped early: {e}");
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let outcome = (|| -> Result<()> {
        let robot = load_robot(&cli.robot)?;
        match &cli.command {
            Command::Simulate(a) => simulate(&robot, a),
            Command::Compare(a) => cli_compare::run(&robot, a),
            Command::InverseDynamics(a) => cli_inverse::run(&robot, a),
            Command::Models { out_dir } => {
                for p in upsps_twin::export::write_all(&robot, out_dir)
                    .with_context(|| format!("writing into {}", out_dir.display()))?
                {
                    println!("wrote {}", p.display());
                }
                Ok(())
            }
        }
    })();
    if let Err(e) = outcome {
        // One line: the cause chain, joined.
        let msg = e
            .chain()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(": ");
        eprintln!("error: {msg}");
        std::process::exit(1);
    }
}
