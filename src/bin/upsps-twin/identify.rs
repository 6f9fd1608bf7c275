//! `upsps-twin identify --input RUN`: the robot's inertial and friction parameters from a
//! measured run (docs/identification.md). Writes a robot file, the friction as a scenario
//! fragment, and optionally a JSON report and a Markdown page with figures.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use upsps_twin::identify::measured::{Cutoff, MeasuredRun, ReadOptions};
use upsps_twin::identify::pipeline::{identify, validate, IdentifyOptions};
use upsps_twin::identify::prior::Prior;
use upsps_twin::identify::EstimateSet;
use upsps_twin::robot::names::JOINT_NAMES;
use upsps_twin::robot::{RobotParams, Variant};

use crate::identify_report;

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
    /// MCAP: the joint names of q0..q3, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = joints_default())]
    pub joints: Vec<String>,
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
    /// tanh smoothing velocity of the Coulomb term (m/s), as the plant's friction.
    #[arg(long, default_value_t = IdentifyOptions::default().coulomb_velocity)]
    pub coulomb_velocity: f64,
}

/// `--joints`' default as it is typed: the names joined by commas.
fn joints_default() -> &'static str {
    static JOINED: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    JOINED.get_or_init(|| JOINT_NAMES.join(","))
}

fn friction_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "identified".into());
    out.with_file_name(format!("{stem}_friction.toml"))
}

pub fn run(nominal: &RobotParams, args: &IdentifyArgs) -> Result<()> {
    let joints: [String; 4] = args.joints.clone().try_into().map_err(|j: Vec<String>| {
        anyhow::anyhow!(
            "--joints: {} names given ({}); must be four, the limbs q0..q3",
            j.len(),
            j.join(",")
        )
    })?;
    let cutoff = match args.cutoff {
        None => Cutoff::Auto,
        Some(0.0) => Cutoff::Off,
        Some(c) if c.is_finite() && c > 0.0 => Cutoff::Hz(c),
        Some(c) => bail!("--cutoff: {c} Hz; must be >= 0 (0: no filtering)"),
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
    let vc = args.coulomb_velocity;
    if !(vc.is_finite() && vc > 0.0) {
        bail!("--coulomb-velocity: {vc} m/s; must be > 0");
    }
    opts.coulomb_velocity = vc;
    let friction_out = friction_path(&args.out);
    let mut outputs: Vec<&Path> = vec![&args.out, &friction_out];
    outputs.extend(args.json.as_deref());
    for o in &outputs {
        let same = |p: &Path| p == *o || (p.exists() && o.exists() && same_file(p, o));
        if same(&args.input) || args.validate.as_deref().is_some_and(same) {
            bail!(
                "{}: an output would overwrite an input; choose another --out or --json",
                o.display()
            );
        }
    }
    let read = ReadOptions {
        topic: args.topic.clone(),
        joints,
        cutoff,
    };
    let run = MeasuredRun::read(&args.input, &read)?;
    let id = identify(&run, nominal, &opts)?;
    let validation = match &args.validate {
        Some(p) => Some(validate(&id, &MeasuredRun::read(p, &read)?, args.variant)?),
        None => None,
    };
    let input = args.input.display().to_string();
    let report = id.report(&input, validation);
    println!("{}", run.cutoff_reason);

    // Everything is computed: only now are files written.
    let write = |p: &Path, text: &str| -> Result<()> {
        std::fs::write(p, text).with_context(|| format!("{}: cannot write", p.display()))
    };
    write(&args.out, &id.robot_toml(&input))?;
    write(&friction_out, &id.friction_toml())?;
    if let Some(p) = &args.json {
        write(p, &(serde_json::to_string_pretty(&report)? + "\n"))?;
    }
    if let Some(dir) = &args.report {
        identify_report::write(dir, &id, &report)?;
    }
    println!(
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
    println!(
        "wrote {} and {}",
        args.out.display(),
        friction_out.display()
    );
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
