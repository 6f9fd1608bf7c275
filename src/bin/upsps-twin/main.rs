//! `upsps-twin`: the command line. Parses, calls the library, prints.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::record::mcap::size::estimate_mcap_bytes;
use upsps_twin::record::trace::TraceRecorder;
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::robot::{RobotParams, Variant};
use upsps_twin::run::budget::{Outputs, DEFAULT_MAX_MCAP_BYTES};
use upsps_twin::run::build::{check_run, run_scenario};
use upsps_twin::run::outcome::format_table;
use upsps_twin::run::recorder::Tee;
use upsps_twin::run::scenario::{ControllerKind, PlantKind, Scenario};

/// `println!` that ends quietly on a closed standard output (`| head -1`) instead of
/// panicking: the work is done and its files written whether or not anyone reads the rest.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod bench;
mod compare;
mod excite;
mod identify;
mod inspect;
mod inverse_dynamics;
mod python_env;
mod replay;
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
    /// Regenerate the URDF and MJCF from the robot parameters, and the recording's channel list
    /// (channels.json).
    Models {
        /// Output directory.
        #[arg(long, default_value = "models")]
        out_dir: PathBuf,
    },
    /// Re-prove a robot file: regenerate its URDF/MJCF and run the embedded MuJoCo, yourdfpy and
    /// Pinocchio checks on them (needs a Python venv: see --print-requirements).
    Validate(validate::ValidateArgs),
    /// Design an excitation trajectory for identification; writes a scenario file.
    Excite(excite::ExciteArgs),
    /// The model's forces along a recorded run beside the measured ones: residuals per limb.
    Replay(replay::ReplayArgs),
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
    /// Largest MCAP to write, estimated before compression (bytes).
    #[arg(long, default_value_t = DEFAULT_MAX_MCAP_BYTES, value_parser = parse_max_bytes)]
    max_mcap_bytes: f64,
}

/// A byte bound: a positive number (`2e10` reads as 20 GB).
fn parse_max_bytes(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("`{s}` is not a positive number of bytes")),
    }
}

/// The scenario's name in messages: its file, or the embedded default's.
fn scenario_origin(path: &Option<PathBuf>) -> String {
    path.as_ref().map_or_else(
        || "<embedded models/scenarios/paper.toml>".into(),
        |p| p.display().to_string(),
    )
}

fn load_robot(path: &Option<PathBuf>) -> Result<RobotParams> {
    Ok(match path {
        Some(p) => RobotParams::load(p)?,
        None => RobotParams::default(),
    })
}

fn simulate(robot: &RobotParams, robot_path: &Option<PathBuf>, args: &SimulateArgs) -> Result<()> {
    Files::new()
        .input("--scenario", args.scenario.as_deref())
        .input("--robot", robot_path.as_deref())
        .output("--out", Some(&args.out))
        .output("--summary", args.summary.as_deref())
        .output("--trace", args.trace.as_deref())
        .check()?;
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
    let outputs = Outputs {
        kept_bytes_per_period: 0.0,
        mcap_bytes: estimate_mcap_bytes(&info, &scenario)?,
    };
    check_run(
        &scenario,
        robot,
        &scenario_origin(&args.scenario),
        &outputs,
        args.max_mcap_bytes,
    )?;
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
    say!(
        "scenario {} | plant {} | controller {} ({} model) | {} steps, {:.3} s simulated",
        s.scenario,
        s.plant,
        s.controller,
        s.variant,
        s.steps,
        s.simulated_time
    );
    say!("{}", format_table(s).trim_end_matches('\n'));
    let written = match &args.summary {
        Some(path) => write_atomic(path, (serde_json::to_string_pretty(s)? + "\n").as_bytes()),
        None => Ok(()),
    };
    // The run's own failure (a full disk under the MCAP, say) is the news; a summary that could
    // not be written either is said after it.
    match (result.error(), written) {
        (Some(e), Ok(())) => bail!("run stopped early: {e}"),
        (Some(e), Err(w)) => bail!("run stopped early: {e}; the summary was not written: {w}"),
        (None, written) => Ok(written?),
    }
}

/// A usage error said in one line, as every other refusal (clap's own adds a usage block and
/// a tip on lines of their own); help and version are printed as clap prints them.
fn usage_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit()
    }
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines
        .next()
        .unwrap_or("error: the arguments cannot be read");
    let tips: Vec<&str> = lines.filter(|l| l.starts_with("tip:")).collect();
    let tips = tips.iter().map(|t| format!("; {t}")).collect::<String>();
    eprintln!("{first}{tips} (see --help)");
    std::process::exit(2)
}

fn main() {
    let cli = Cli::try_parse().unwrap_or_else(|e| usage_error(e));
    let outcome = (|| -> Result<()> {
        let robot = load_robot(&cli.robot)?;
        match &cli.command {
            Command::Simulate(a) => simulate(&robot, &cli.robot, a),
            Command::Compare(a) => compare::run(&robot, cli.robot.as_deref(), a),
            Command::InverseDynamics(a) => inverse_dynamics::run(&robot, cli.robot.as_deref(), a),
            Command::Study(a) => study::run(cli.robot.as_deref(), a),
            Command::Inspect(a) => inspect::run(a),
            Command::Identify(a) => identify::run(&robot, cli.robot.as_deref(), a),
            Command::Validate(a) => validate::run(&robot, cli.robot.as_deref(), a),
            Command::Bench(a) => bench::run(&robot, cli.robot.as_deref(), a),
            Command::Excite(a) => excite::run(&robot, cli.robot.as_deref(), a),
            Command::Replay(a) => replay::run(&robot, cli.robot.as_deref(), a),
            Command::Models { out_dir } => {
                use upsps_twin::export::{MJCF_FILE, URDF_FILE};
                use upsps_twin::record::mcap::{channels_json, CHANNELS_FILE};
                Files::new()
                    .input("--robot", cli.robot.as_deref())
                    .outputs_in("--out-dir", out_dir, [URDF_FILE, MJCF_FILE, CHANNELS_FILE])
                    .check()?;
                let mut written = upsps_twin::export::write_all(&robot, out_dir)
                    .with_context(|| format!("writing into {}", out_dir.display()))?;
                let channels = out_dir.join(CHANNELS_FILE);
                upsps_twin::config::outputs::write_atomic(&channels, channels_json().as_bytes())?;
                written.push(channels);
                for p in written {
                    say!("wrote {}", p.display());
                }
                Ok(())
            }
        }
    })();
    if let Err(e) = outcome {
        eprintln!("error: {}", one_line(&e));
        std::process::exit(1);
    }
}

/// The cause chain on one line, each cause once: a `thiserror` message that embeds its source
/// (`{source}`) already says what the next link of the chain would repeat.
fn one_line(e: &anyhow::Error) -> String {
    let links: Vec<String> = e.chain().map(|c| c.to_string()).collect();
    let mut parts: Vec<String> = Vec::new();
    for (i, link) in links.iter().enumerate() {
        let mut text = link.as_str();
        if let Some(next) = links.get(i + 1) {
            if let Some(head) = text.strip_suffix(next.as_str()) {
                text = head.trim_end().trim_end_matches(':').trim_end();
            }
        }
        if !text.is_empty() && parts.last().map(String::as_str) != Some(text) {
            parts.push(text.to_string());
        }
    }
    parts.join(": ").replace('\n', "; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_that_the_message_already_holds_prints_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = anyhow::Error::new(upsps_twin::config::ConfigError::Io {
            file: "s.toml".into(),
            source: io,
        });
        assert_eq!(one_line(&e), "s.toml: cannot read: gone");
        let e = anyhow::anyhow!("inner\nsecond").context("outer");
        assert_eq!(one_line(&e), "outer: inner; second");
    }
}
