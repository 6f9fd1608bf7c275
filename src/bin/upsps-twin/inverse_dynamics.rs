//! `upsps-twin inverse-dynamics`: tau for each row of a CSV of states.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use nalgebra::Vector4;

use upsps_twin::config::number_text;
use upsps_twin::config::outputs::{write_atomic, Files};
use upsps_twin::robot::checks::check_pose;
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::names::AXIS_NAMES;
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};

/// Largest |rate| of an input row (m/s, rad/s): far beyond any move the robot can make.
const MAX_RATE: f64 = 100.0;
/// Largest |acceleration| of an input row (m/s^2, rad/s^2).
const MAX_ACCELERATION: f64 = 1e5;

/// The input columns: x, then its rate (`d` prefix), then its acceleration (`dd`).
fn columns() -> Vec<String> {
    ["", "d", "dd"]
        .iter()
        .flat_map(|p| AXIS_NAMES.iter().map(move |a| format!("{p}{a}")))
        .collect()
}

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
    let text =
        std::fs::read_to_string(&args.input).with_context(|| format!("{file}: cannot read"))?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    // The file's line of a record: the reader skips blank lines without counting them, and a
    // record's position is where that skipping started; count to its first character.
    let bytes = text.as_bytes();
    let line_of = |p: Option<&csv::Position>, fallback: usize| {
        p.map_or(fallback, |p| {
            let mut at = (p.byte() as usize).min(bytes.len());
            while at < bytes.len() && matches!(bytes[at], b'\n' | b'\r') {
                at += 1;
            }
            bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1
        })
    };
    let header: Vec<String> = reader
        .headers()
        .with_context(|| format!("{file}: cannot read the header"))?
        .iter()
        .map(str::to_string)
        .collect();
    let columns = columns();
    if header != columns {
        bail!(
            "{file}: line 1: header is {:?}; expected {}",
            header.join(","),
            columns.join(",")
        );
    }
    let model = RobotModel::new(robot, args.variant);
    let mut data = ModelData::new();
    let mut out = String::from("tau0,tau1,tau2,tau3\n");
    // Lines as the file counts them: the reader skips blank lines, so count from its positions.
    let mut line = 1;
    for rec in reader.records() {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                let at = line_of(e.position(), line + 1);
                bail!("{file}: line {at}: malformed CSV: {e}");
            }
        };
        line = line_of(rec.position(), line + 1);
        if rec.len() != 12 {
            bail!("{file}: line {line}: {} fields; expected 12", rec.len());
        }
        let mut v = [0.0; 12];
        for (j, field) in rec.iter().enumerate() {
            v[j] = field
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .with_context(|| {
                    format!(
                        "{file}: line {line}: column {}: `{field}` is not a finite number",
                        columns[j]
                    )
                })?;
        }
        for (j, &value) in v.iter().enumerate().skip(4) {
            let (bound, what) = if j < 8 {
                (MAX_RATE, "rate")
            } else {
                (MAX_ACCELERATION, "acceleration")
            };
            if value.abs() > bound {
                bail!(
                    "{file}: line {line}: column {}: {what} {} is out of range; allowed [-{bound}, {bound}]",
                    columns[j],
                    number_text(value)
                );
            }
        }
        let x = Vector4::new(v[0], v[1], v[2], v[3]);
        let xd = Vector4::new(v[4], v[5], v[6], v[7]);
        let xdd = Vector4::new(v[8], v[9], v[10], v[11]);
        evaluate(&model, &mut data, &x, &xd);
        check_pose(&model, &data).map_err(|e| anyhow::anyhow!("{file}: line {line}: {e}"))?;
        let tau = inverse_dynamics(&data, &xdd, &Vector4::zeros())
            .map_err(|e| anyhow::anyhow!("{file}: line {line}: {e}"))?;
        if let Some(i) = (0..4).find(|&i| !tau[i].is_finite()) {
            bail!("{file}: line {line}: tau{i} is not finite; the row's state is beyond what the model can evaluate");
        }
        out += &format!("{:e},{:e},{:e},{:e}\n", tau[0], tau[1], tau[2], tau[3]);
    }
    match &args.output {
        Some(p) => write_atomic(p, out.as_bytes())?,
        None => std::io::stdout().write_all(out.as_bytes())?,
    }
    Ok(())
}
