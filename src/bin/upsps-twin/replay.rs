//! `upsps-twin replay`: the model's inverse dynamics along a recorded run, beside the measured
//! forces; an MCAP for Foxglove and Rerun and a JSON of per-limb residuals (docs/excitation.md).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use upsps_twin::config::outputs::{commit_all, AtomicFile, Files};
use upsps_twin::identify::replay::{replay, report, Verdict};
use upsps_twin::identify::replay_mcap::write_replay_mcap;
use upsps_twin::identify::report_file::ReportFile;
use upsps_twin::identify::{MeasuredRun, ReadOptions};
use upsps_twin::robot::{RobotModel, RobotParams, Variant};
use upsps_twin::run::scenario::Scenario;

use crate::identify::warn_on_other_geometry;

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The recorded run: a project MCAP, any MCAP with a JointState channel, or a CSV
    /// t,q0,q1,q2,q3,tau0,tau1,tau2,tau3.
    #[arg(long)]
    input: PathBuf,
    /// A scenario file (or fragment) whose [friction] is added to the predicted forces.
    #[arg(long)]
    friction: Option<PathBuf>,
    /// The MCAP to write.
    #[arg(long, default_value = "residuals.mcap")]
    out: PathBuf,
    /// Also write the per-limb residuals as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// The identification report (`identify --json`) of this robot: a one-line verdict on
    /// whether its noise (`noise_std_n`) explains the residuals or the robot changed.
    #[arg(long, value_name = "REPORT_JSON")]
    identified: Option<PathBuf>,
}

pub fn run(robot: &RobotParams, robot_path: Option<&Path>, args: &ReplayArgs) -> Result<()> {
    Files::new()
        .input("--input", Some(&args.input))
        .input("--robot", robot_path)
        .input("--friction", args.friction.as_deref())
        .input("--identified", args.identified.as_deref())
        .output("--out", Some(&args.out))
        .output("--json", args.json.as_deref())
        .check()?;
    let friction = match &args.friction {
        // As the plant would apply it: nothing when the file says `enabled = false`. A file
        // without a [friction] table would add nothing without saying so: refused.
        Some(p) => {
            let scenario = Scenario::load(p)?;
            // Loaded whole above: the text parses; its friction may come from a base file.
            let table: toml::Table =
                toml::from_str(&upsps_twin::config::read_config(p)?).unwrap_or_default();
            if !table.contains_key("friction") && !table.contains_key("base") {
                bail!(
                    "{}: has no [friction] table; --friction adds the [friction] of a scenario \
                     file (coulomb, viscous, ...)",
                    p.display()
                );
            }
            Some(scenario.friction).filter(|f| f.enabled)
        }
        None => None,
    };
    // Read before the work, so that a bad report costs nothing.
    let noise = match &args.identified {
        Some(p) => {
            let origin = format!("--identified {}", p.display());
            let text = std::fs::read_to_string(p)
                .map_err(|e| anyhow::anyhow!("{origin}: cannot read: {e}"))?;
            Some(ReportFile::parse(&text, &origin)?.four("noise_std_n")?)
        }
        None => None,
    };
    let model = RobotModel::new(robot, Variant::Exact);
    let input = args.input.display().to_string();
    let run = MeasuredRun::read(&args.input, &ReadOptions::default())?;
    let robot_origin = robot_path.map_or("the embedded robot".to_string(), |p| {
        format!("--robot {}", p.display())
    });
    warn_on_other_geometry(&run, robot, &robot_origin);
    if let Some(why) = &run.truncated {
        eprintln!("warning: {input}: {why}");
    }
    let samples = run.samples(&model)?;
    let series = replay(&model, &samples, friction.as_ref(), &input)?;
    let mut rep = report(&series, &input, friction.is_some());
    rep.verdict = noise.map(|n| Verdict::new(&rep.limbs, &n));
    // All or nothing: the MCAP and the JSON to temporaries, renamed when both are written.
    let mut files = vec![AtomicFile::create(&args.out)?];
    write_replay_mcap(
        files[0].file()?,
        &args.out,
        run.start_ns,
        robot,
        &model,
        &series,
        &rep,
    )?;
    if let Some(j) = &args.json {
        let mut f = AtomicFile::create(j)?;
        f.write_all((serde_json::to_string_pretty(&rep)? + "\n").as_bytes())
            .map_err(|e| f.error(e))?;
        files.push(f);
    }
    commit_all(&mut files)?;
    say!(
        "replay of {input}: {} samples, {:.3} s{}",
        rep.samples,
        rep.duration,
        if rep.friction { ", friction added" } else { "" }
    );
    say!("limb                rms (N)   worst (N)   at t (s)   rms measured (N)");
    for l in &rep.limbs {
        say!(
            "{:<18} {:>8.4} {:>11.4} {:>10.3} {:>18.3}",
            l.limb,
            l.rms,
            l.worst,
            l.worst_time,
            l.rms_measured
        );
    }
    say!("rms relative residual: {:.4e}", rep.rms_relative);
    if let Some(v) = &rep.verdict {
        say!("{}", v.line);
    }
    say!("wrote {}", args.out.display());
    Ok(())
}
