//! `upsps-twin identify --input RUN`: the robot's inertial and friction parameters from a
//! measured run (docs/identification.md). Writes a robot file, the friction as a scenario
//! fragment, and optionally a JSON report and a Markdown page with figures.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use upsps_twin::config::number_text;
use upsps_twin::config::outputs::{commit_all, same_file, AtomicFile, Files};
use upsps_twin::experiments::identify_page::{render, PAGE_FILES};
use upsps_twin::identify::measured::{is_mcap_file, Cutoff, MeasuredRun, ReadOptions};
use upsps_twin::identify::pipeline::{identify, validate, IdentifyOptions};
use upsps_twin::identify::prior::Prior;
use upsps_twin::robot::names::JOINT_NAMES;
use upsps_twin::robot::parameter_groups::EstimateSet;
use upsps_twin::robot::{RobotParams, Variant};
use upsps_twin::run::bounds::MAX_COULOMB_VELOCITY;
use upsps_twin::run::scenario::Scenario;

#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// The measured run: MCAP with a sensor_msgs/msg/JointState channel, or CSV
    /// `t,q0,q1,q2,q3,tau0,tau1,tau2,tau3` (s, m, N).
    #[arg(long)]
    pub input: PathBuf,
    /// The identified robot file (the friction goes beside it, as <stem>_friction.toml).
    #[arg(long, default_value = "identified.toml")]
    pub out: PathBuf,
    /// The report as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// A directory for a Markdown page with figures.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Another run of the same robot: the identified model's force residual on it.
    #[arg(long)]
    pub validate: Option<PathBuf>,
    /// MCAP: the JointState topic (default /joint_states, or the only JointState channel).
    #[arg(long)]
    pub topic: Option<String>,
    /// MCAP: the joint names of q0..q3, comma-separated; the twin's own by default
    /// [default: central,leg1,leg2,leg3]
    #[arg(long, value_delimiter = ',', value_name = "Q0,Q1,Q2,Q3")]
    pub joints: Option<Vec<String>>,
    /// Low-pass cutoff of positions and forces (Hz); 0 turns filtering off (noise-free data).
    /// Default: chosen from the spectra of the run, and printed with its reason.
    #[arg(long)]
    pub cutoff: Option<f64>,
    /// What to estimate, comma-separated: payload, friction, offsets, legs, or all; the rest
    /// is taken from --robot.
    #[arg(long, default_value_t = EstimateSet::DEFAULT)]
    pub estimate: EstimateSet,
    /// A TOML file with a [prior] section: the standard deviations of the prior
    /// (docs/identification.md, The prior). Default: the documented defaults.
    #[arg(long)]
    pub prior: Option<PathBuf>,
    /// The model variant of the regressor.
    #[arg(long, value_enum, default_value_t = Variant::Exact)]
    pub variant: Variant,
    /// tanh smoothing velocity of the Coulomb term (m/s), as the plant's friction, in
    /// (0, 10]; the scenario's default [default: 0.001]
    #[arg(long)]
    pub coulomb_velocity: Option<f64>,
}

/// `<stem>_friction.toml` beside the robot file.
pub fn friction_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "identified".into());
    out.with_file_name(format!("{stem}_friction.toml"))
}

/// The flag of the derived friction file, in messages.
const FRICTION_FLAG: &str = "--out (its _friction.toml)";

/// Every flag checked against what it ends up in, before any work.
fn options(args: &IdentifyArgs) -> Result<(ReadOptions, IdentifyOptions)> {
    let joints: [String; 4] = match &args.joints {
        None => JOINT_NAMES.map(String::from),
        Some(j) => j.clone().try_into().map_err(|j: Vec<String>| {
            anyhow::anyhow!(
                "--joints: {} names given ({}); must be four, the limbs q0..q3",
                j.len(),
                upsps_twin::config::echo(&j.join(","))
            )
        })?,
    };
    if let Some(i) = (1..4).find(|&i| joints[..i].contains(&joints[i])) {
        bail!(
            "--joints: `{}` is named twice; each limb q0..q3 needs its own joint",
            upsps_twin::config::echo(&joints[i])
        );
    }
    let cutoff = match args.cutoff {
        None => Cutoff::Auto,
        Some(0.0) => Cutoff::Off,
        Some(c) if c.is_finite() && c > 0.0 => Cutoff::Hz(c),
        Some(c) => bail!(
            "--cutoff: {} Hz; must be >= 0 (0: no filtering)",
            number_text(c)
        ),
    };
    let prior = match &args.prior {
        Some(p) => Prior::load(p)?,
        None => Prior::default(),
    };
    let mut opts = IdentifyOptions {
        variant: args.variant,
        set: args.estimate,
        prior,
        ..Default::default()
    };
    if let Some(vc) = args.coulomb_velocity {
        // The friction file carries it: the scenario's range.
        if !(vc.is_finite() && vc > 0.0 && vc <= MAX_COULOMB_VELOCITY) {
            bail!(
                "--coulomb-velocity: {} m/s; allowed range (0, {}] m/s (friction.coulomb_velocity)",
                number_text(vc),
                number_text(MAX_COULOMB_VELOCITY)
            );
        }
        opts.coulomb_velocity = vc;
    }
    // The flags that pick a channel mean nothing to a CSV file: say so rather than ignore them.
    for input in std::iter::once(&args.input).chain(args.validate.as_ref()) {
        if input.is_file() && !is_mcap_file(input) {
            for (flag, given) in [
                ("--topic", args.topic.is_some()),
                ("--joints", args.joints.is_some()),
            ] {
                if given {
                    bail!(
                        "{flag} picks an MCAP channel, but {} is CSV (its columns are fixed: {}); \
                         drop {flag}",
                        input.display(),
                        upsps_twin::identify::measured::CSV_HEADER
                    );
                }
            }
        }
    }
    let read = ReadOptions {
        topic: args.topic.clone(),
        joints,
        cutoff,
    };
    Ok((read, opts))
}

/// A warning when a recording names a robot of another geometry than the one it is read with.
pub fn warn_on_other_geometry(run: &MeasuredRun, robot: &RobotParams, robot_origin: &str) {
    let Some((name, text)) = &run.robot else {
        return;
    };
    let Ok(recorded) = RobotParams::from_toml_str(text, name) else {
        return;
    };
    if let Some(field) = upsps_twin::robot::params::geometry_difference(&recorded, robot) {
        eprintln!(
            "warning: {} was recorded with robot '{}', whose geometry differs from {robot_origin} \
             ('{}') at {field}; the kinematics assume the latter",
            run.source,
            upsps_twin::config::echo(name),
            upsps_twin::config::echo(&robot.name)
        );
    }
}

pub fn run(nominal: &RobotParams, robot_path: Option<&Path>, args: &IdentifyArgs) -> Result<()> {
    let friction_out = friction_path(&args.out);
    let mut files = Files::new()
        .input("--input", Some(&args.input))
        .input("--validate", args.validate.as_deref())
        .input("--robot", robot_path)
        .input("--prior", args.prior.as_deref())
        .output("--out", Some(&args.out))
        .output(FRICTION_FLAG, Some(&friction_out))
        .output("--json", args.json.as_deref());
    if let Some(dir) = &args.report {
        files = files.outputs_in("--report", dir, PAGE_FILES);
    }
    files.check()?;
    if let Some(v) = &args.validate {
        // The fit's own run would pass for a validation: its in-sample residual.
        if same_file(v, &args.input) {
            bail!(
                "--validate {} is the same file as --input {}: a validation needs another run \
                 of the same robot",
                v.display(),
                args.input.display()
            );
        }
    }
    let (read, opts) = options(args)?;
    let robot_origin = robot_path.map_or("the embedded robot".to_string(), |p| {
        format!("--robot {}", p.display())
    });
    let run = MeasuredRun::read(&args.input, &read)?;
    warn_on_other_geometry(&run, nominal, &robot_origin);
    let id = identify(&run, nominal, &opts)?;
    let validation = match &args.validate {
        Some(p) => {
            let other = MeasuredRun::read(p, &read)?;
            warn_on_other_geometry(&other, nominal, &robot_origin);
            Some(validate(&id, &other, args.variant)?)
        }
        None => None,
    };
    let input = args.input.display().to_string();
    let report = id.report(&input, validation);
    say!("{}", run.cutoff_reason);

    // Everything is computed; every file is made in memory and must read back as what it is.
    let robot_text = id.robot_toml(&input);
    // An estimate a file cannot hold is refused here, not written for the next command to refuse.
    RobotParams::from_toml_str(&robot_text, &args.out.display().to_string()).with_context(
        || format!("{input}: the identified robot is not a valid robot file; nothing written"),
    )?;
    let friction_text = id.friction_toml();
    Scenario::from_toml_str(&friction_text, &friction_out.display().to_string()).with_context(
        || format!("{input}: the identified friction is not a valid scenario fragment; nothing written"),
    )?;
    let mut texts: Vec<(PathBuf, String)> = vec![
        (args.out.clone(), robot_text),
        (friction_out.clone(), friction_text),
    ];
    if let Some(p) = &args.json {
        texts.push((p.clone(), serde_json::to_string_pretty(&report)? + "\n"));
    }
    if let Some(dir) = &args.report {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--report {}: cannot create", dir.display()))?;
        for (name, text) in render(&id, &report)? {
            texts.push((dir.join(name), text));
        }
    }
    // All or nothing: every file to its temporary, then renamed only when all are written.
    let mut out = Vec::with_capacity(texts.len());
    for (path, text) in &texts {
        let mut f = AtomicFile::create(path)?;
        f.write_all(text.as_bytes()).map_err(|e| f.error(e))?;
        out.push(f);
    }
    commit_all(&mut out)?;
    say!(
        "identified {} samples of {input}: platform {:.4} kg, COM [{:.5}, {:.5}, {:.5}] m, \
         cond {:.3e}, residual {:.2} %{}",
        report.samples,
        report.platform_mass_kg,
        report.platform_com_m[0],
        report.platform_com_m[1],
        report.platform_com_m[2],
        report.regressor_condition,
        100.0 * report.rms_rel_residual,
        validation.map_or(String::new(), |v| format!(
            ", validation residual {:.2} %",
            100.0 * v
        ))
    );
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    say!(
        "wrote {} and {}",
        args.out.display(),
        friction_out.display()
    );
    Ok(())
}
