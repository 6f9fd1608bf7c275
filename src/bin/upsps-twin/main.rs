//! `upsps-twin`: the command line. Parses, calls the library, prints.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

use upsps_twin::record::trace::TraceRecorder;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::{RobotParams, Variant};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::outcome::format_table;
use upsps_twin::run::recorder::Tee;
use upsps_twin::run::scenario::{ControllerKind, PlantKind, Scenario};

mod bench;
mod compare;
mod identify;
mod identify_report;
mod inspect;
mod inverse_dynamics;
mod python_env;
mod study;
mod validate;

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
    Compare(compare::CompareArgs),
    /// Actuator forces for a CSV of states (no friction, no disturbance).
    InverseDynamics(inverse_dynamics::InverseDynamicsArgs),
    /// Robustness studies: sweeps and Monte Carlo (also `study merge`, `study report`).
    Study(study::StudyArgs),
    /// Print a run's MCAP: channels, message counts, duration, metadata, summary metrics.
    Inspect(inspect::InspectArgs),
    /// Identify the robot's inertial and friction parameters from a measured run.
    Identify(identify::IdentifyArgs),
    /// Regenerate the URDF and MJCF from the robot parameters.
    Models {
        /// Output directory.
        #[arg(long, default_value = "models")]
        out_dir: PathBuf,
    },
    /// Re-prove a robot file: regenerate its URDF/MJCF and run the embedded MuJoCo, yourdfpy and
    /// Pinocchio checks on them (needs a Python venv: see --print-requirements).
    Validate(validate::ValidateArgs),
    /// Time the twin beside MuJoCo (model, plant periods, controllers, whole runs) with accuracy.
    Bench(bench::BenchArgs),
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
    /// Also write a CSV trace (t, x, x_dot, tau per control period).
    #[arg(long)]
    trace: Option<PathBuf>,
}

fn load_robot(path: &Option<PathBuf>) -> Result<RobotParams> {
    Ok(match path {
        Some(p) => RobotParams::load(p)?,
        None => RobotParams::default(),
    })
}

fn simulate(robot: &RobotParams, robot_path: &Option<PathBuf>, args: &SimulateArgs) -> Result<()> {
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
    let mut info = RunInfo::new(&scenario, robot);
    if let Some(p) = &args.scenario {
        let text = std::fs::read_to_string(p).with_context(|| format!("{}", p.display()))?;
        info = info.with_scenario_file(&p.display().to_string(), text);
    }
    if let Some(p) = robot_path {
        let text = std::fs::read_to_string(p).with_context(|| format!("{}", p.display()))?;
        info = info.with_robot_file(&p.display().to_string(), text);
    }
    let mut recorder = McapRecorder::create(&args.out, info)?;
    let outcome = match &args.trace {
        Some(path) => {
            let mut trace = TraceRecorder::create(path)?;
            run_scenario(&scenario, robot, &mut Tee(&mut recorder, &mut trace))
        }
        None => run_scenario(&scenario, robot, &mut recorder),
    };
    let result = match outcome {
        Ok(r) => r,
        Err(e) => {
            // The file still says why the run never started.
            recorder.abort(&e.to_string())?;
            return Err(e.into());
        }
    };
    let s = &result;
    println!(
        "scenario {} | plant {} | controller {} ({} model) | {} steps, {:.3} s simulated",
        s.scenario, s.plant, s.controller, s.variant, s.steps, s.simulated_time
    );
    print!("{}", format_table(s));
    if let Some(path) = &args.summary {
        std::fs::write(path, serde_json::to_string_pretty(s)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(e) = result.error() {
        bail!("run stopped early: {e}");
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let outcome = (|| -> Result<()> {
        let robot = load_robot(&cli.robot)?;
        match &cli.command {
            Command::Simulate(a) => simulate(&robot, &cli.robot, a),
            Command::Compare(a) => compare::run(&robot, a),
            Command::InverseDynamics(a) => inverse_dynamics::run(&robot, a),
            Command::Study(a) => study::run(cli.robot.as_deref(), a),
            Command::Inspect(a) => inspect::run(a),
            Command::Identify(a) => identify::run(&robot, a),
            Command::Validate(a) => validate::run(&robot, cli.robot.as_deref(), a),
            Command::Bench(a) => bench::run(&robot, a),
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
