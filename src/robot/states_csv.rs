//! `upsps-twin inverse-dynamics` as a call: a CSV of states (x, its rate and acceleration per
//! row, [`state_columns`]) in, the actuator forces J^T tau = M x_dd + C + G (Eq. 27) per row
//! out, as CSV `tau0,tau1,tau2,tau3`. Rows are read by the one numeric CSV reader
//! ([`crate::config::numeric_csv`]); every refusal names the file's line.

use nalgebra::Vector4;

use super::checks::check_pose;
use super::dynamics::{evaluate, inverse_dynamics};
use super::names::AXIS_NAMES;
use super::{ModelData, ModelError, RobotModel};
use crate::config::numeric_csv::{read_numeric_csv, CsvError};

/// The input columns: x, then its rate (`d` prefix), then its acceleration (`dd`).
pub fn state_columns() -> Vec<String> {
    ["", "d", "dd"]
        .iter()
        .flat_map(|p| AXIS_NAMES.iter().map(move |a| format!("{p}{a}")))
        .collect()
}

/// The output header.
pub const FORCE_HEADER: &str = "tau0,tau1,tau2,tau3";

/// Largest |rate| of an input row (m/s, rad/s): far beyond any move the robot can make.
pub const MAX_RATE: f64 = 100.0;
/// Largest |acceleration| of an input row (m/s^2, rad/s^2).
pub const MAX_ACCELERATION: f64 = 1e5;

/// A row that has no forces.
#[derive(Debug, thiserror::Error)]
pub enum StatesError {
    #[error("{0}")]
    Csv(#[from] CsvError),
    #[error("{file}: line {line}: {source}")]
    Model {
        file: String,
        line: usize,
        source: ModelError,
    },
    #[error(
        "{file}: line {line}: tau{limb} is not finite; the row's state is beyond what the model \
         can evaluate"
    )]
    NotFinite {
        file: String,
        line: usize,
        limb: usize,
    },
}

/// The forces of every row of `bytes` (the file `file`), as the output CSV text.
pub fn forces_of_states(
    model: &RobotModel,
    bytes: &[u8],
    file: &str,
) -> Result<String, StatesError> {
    let columns = state_columns();
    let names: Vec<&str> = columns.iter().map(String::as_str).collect();
    let rows = read_numeric_csv(bytes, file, &names)?;
    let mut data = ModelData::new();
    let mut out = format!("{FORCE_HEADER}\n");
    for row in rows {
        let (line, v) = (row.line, &row.values);
        for (j, &value) in v.iter().enumerate().skip(4) {
            let (bound, what) = if j < 8 {
                (MAX_RATE, "rate")
            } else {
                (MAX_ACCELERATION, "acceleration")
            };
            if value.abs() > bound {
                return Err(CsvError::OutOfRange {
                    file: file.to_string(),
                    line,
                    column: columns[j].clone(),
                    what,
                    value,
                    allowed: format!("[-{bound}, {bound}]"),
                }
                .into());
            }
        }
        let x = Vector4::new(v[0], v[1], v[2], v[3]);
        let xd = Vector4::new(v[4], v[5], v[6], v[7]);
        let xdd = Vector4::new(v[8], v[9], v[10], v[11]);
        let model_err = |source| StatesError::Model {
            file: file.to_string(),
            line,
            source,
        };
        evaluate(model, &mut data, &x, &xd);
        check_pose(model, &data).map_err(model_err)?;
        let tau = inverse_dynamics(&data, &xdd, &Vector4::zeros()).map_err(model_err)?;
        if let Some(limb) = (0..4).find(|&i| !tau[i].is_finite()) {
            return Err(StatesError::NotFinite {
                file: file.to_string(),
                line,
                limb,
            });
        }
        out += &format!("{:e},{:e},{:e},{:e}\n", tau[0], tau[1], tau[2], tau[3]);
    }
    Ok(out)
}
