//! `upsps-twin compare`: traditional CTC vs GA-CTC (paper Section 4) on one plant or both; with
//! `--identified`, CTC on the nominal model vs CTC on an identified one; with `--online`, vs CTC
//! on the online estimate.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::control::ctc::FrictionCompensation;
use upsps_twin::experiments::compare::{
    self, ctc_vs_ga, json, markdown, nominal_vs_identified, nominal_vs_online, run_contenders,
    text_table, write_plots, Contender, PlantChoice,
};
use upsps_twin::record::mcap::size::estimate_mcap_bytes;
use upsps_twin::record::series::SeriesSample;
use upsps_twin::record::RunInfo;
use upsps_twin::robot::names::AXIS_NAMES;
use upsps_twin::robot::RobotParams;
use upsps_twin::run::budget::{Outputs, DEFAULT_MAX_MCAP_BYTES};
use upsps_twin::run::build::check_run;
use upsps_twin::run::scenario::{PlantKind, Scenario};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Scenario file (default: the paper's Section 4 setup, embedded). Its controller gains are
    /// the CTC's, its [controller.ga] section the GA-CTC's.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Plant(s) to run on.
    #[arg(long, value_enum, default_value = "both")]
    plant: PlantChoice,
    /// Directory for the table (compare.md, compare.json), the figures and the runs' MCAP.
    #[arg(long, default_value = "out/compare")]
    out: PathBuf,
    /// Also write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Skip the figures.
    #[arg(long)]
    no_plots: bool,
    /// Largest MCAP to write per run, estimated before compression (bytes).
    #[arg(long, default_value_t = DEFAULT_MAX_MCAP_BYTES, value_parser = crate::parse_max_bytes)]
    max_mcap_bytes: f64,
    /// Compare CTC on the nominal model (the run's --robot, no friction compensation) with CTC
    /// on this robot file (e.g. an identification's estimate) instead of CTC vs GA-CTC.
    #[arg(long, value_name = "ROBOT")]
    identified: Option<PathBuf>,
    /// With --identified: compensate the limb friction of this identification report (its
    /// `limb_coulomb_n` and `limb_viscous_ns_per_m`, four values each).
    #[arg(long, value_name = "REPORT_JSON")]
    friction: Option<PathBuf>,
    /// Also run the oracle: CTC on the plant's true parameters (the mismatch applied, each plant
    /// event's payload from its time on, the plant's limb friction compensated).
    #[arg(long)]
    oracle: bool,
    /// Compare CTC on the nominal model with CTC on the online estimate (the scenario's
    /// [estimator], or the default one) instead of CTC vs GA-CTC.
    #[arg(long, conflicts_with = "identified")]
    online: bool,
}

/// The limb friction of an identification report, as a feedforward.
fn friction_of_report(path: &PathBuf) -> Result<FrictionCompensation> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    Ok(compare::friction_of_report(
        &text,
        &path.display().to_string(),
    )?)
}

/// Every file `compare` writes into its directory, by the names the library gives them.
fn output_names(plants: &[PlantKind], contenders: &[Contender], plots: bool) -> Vec<String> {
    let mut names = vec!["compare.md".to_string(), "compare.json".to_string()];
    for p in plants {
        for c in contenders {
            names.push(format!("{}-{}.mcap", p.as_str(), c.label));
        }
        if plots {
            for a in AXIS_NAMES {
                names.extend(["png", "svg"].map(|ext| format!("{}_{a}.{ext}", p.as_str())));
            }
        }
    }
    names
}

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &CompareArgs) -> Result<()> {
    let scenario = match &args.scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    let mut contenders = match &args.identified {
        Some(robot_file) => {
            // Read before anything is written: a bad file leaves no output behind.
            let friction = args.friction.as_ref().map(friction_of_report).transpose()?;
            upsps_twin::robot::RobotParams::load(robot_file)?;
            nominal_vs_identified(&scenario, robot_file, friction)
        }
        None if args.friction.is_some() => {
            anyhow::bail!("--friction compensates an identified model: give --identified ROBOT too")
        }
        None if args.online => nominal_vs_online(&scenario),
        None => ctc_vs_ga(&scenario),
    };
    if args.oracle {
        contenders.push(compare::oracle(&scenario));
    }
    Files::new()
        .input("--scenario", args.scenario.as_deref())
        .input("--robot", robot_path)
        .input("--identified", args.identified.as_deref())
        .input("--friction", args.friction.as_deref())
        .outputs_in(
            "--out",
            &args.out,
            output_names(args.plant.plants(), &contenders, !args.no_plots),
        )
        .output("--json", args.json.as_deref())
        .check()?;
    // Every run is checked before the first starts; the report keeps every run's series.
    let plants = args.plant.plants();
    let kept = (plants.len() * contenders.len() * std::mem::size_of::<SeriesSample>()) as f64;
    for &plant in plants {
        for contender in &contenders {
            let mut s = contender.scenario.clone();
            s.plant.kind = plant;
            let info = RunInfo::new(&s, robot);
            let outputs = Outputs {
                kept_bytes_per_period: kept,
                mcap_bytes: estimate_mcap_bytes(&info, &s)?,
            };
            let origin = crate::scenario_origin(&args.scenario);
            check_run(&s, robot, &origin, &outputs, args.max_mcap_bytes)?;
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the directory", args.out.display()))?;
    let report = run_contenders(&contenders, robot, args.plant.plants(), &args.out)?;
    // Written, not printed: a closed pipe (`| head`) is an error, not a panic.
    let mut out = std::io::stdout().lock();
    write!(out, "{}", text_table(&report))?;
    let write = |path: &PathBuf, text: String| write_atomic(path, text.as_bytes());
    let md = args.out.join("compare.md");
    write(&md, markdown(&report))?;
    let js = args.out.join("compare.json");
    write(&js, json(&report))?;
    let mut written = vec![md, js];
    if let Some(p) = &args.json {
        write(p, json(&report))?;
        written.push(p.clone());
    }
    written.extend(report.runs.iter().filter_map(|r| r.mcap.clone()));
    if !args.no_plots {
        written.extend(write_plots(&report, &args.out)?);
    }
    for p in written {
        writeln!(out, "wrote {}", p.display())?;
    }
    Ok(())
}
