//! A plain CSV trace of a run: per recorded control period the time, the measured state and the
//! actuator forces held over the period that starts there. Small and easy to read anywhere
//! (spreadsheets, numpy); the validation replays its forces in MuJoCo (see `validation/`).
//!
//! Columns: `t,z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,tau0,tau1,tau2,tau3` (SI, rad).
//! Numbers are in the shortest form that reads back to the same f64. The last row is the final
//! state; its forces are zero (nothing acts after the end).
//!
//! The file is written under a temporary name and renamed into place when the run finishes
//! ([`crate::config::outputs::AtomicFile`]): a write that fails leaves no trace behind.

use std::io::Write;
use std::path::Path;

use crate::config::outputs::AtomicFile;

use crate::robot::names::AXIS_NAMES;
use crate::run::outcome::Summary;
use crate::run::recorder::{RecordError, Recorder, StepSample};

/// The header line of a trace (without the newline): `t`, the axes of
/// [`crate::robot::names::AXIS_NAMES`], their rates (`d` + axis), `tau0..tau3`.
pub fn trace_header() -> String {
    let mut h = String::from("t");
    for prefix in ["", "d"] {
        for a in AXIS_NAMES {
            h += &format!(",{prefix}{a}");
        }
    }
    for i in 0..4 {
        h += &format!(",tau{i}");
    }
    h
}

pub struct TraceRecorder {
    file: String,
    out: AtomicFile,
}

impl TraceRecorder {
    /// Starts the file (under its temporary name) and writes the header.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = path.display().to_string();
        let out = AtomicFile::create(path).map_err(|e| RecordError::Write {
            file: file.clone(),
            msg: format!("cannot create: {}", e.cause()),
        })?;
        let mut r = Self { file, out };
        writeln!(r.out, "{}", trace_header()).map_err(|e| r.err(e))?;
        Ok(r)
    }

    fn err(&self, e: impl std::fmt::Display) -> RecordError {
        RecordError::Write {
            file: self.file.clone(),
            msg: e.to_string(),
        }
    }
}

impl Recorder for TraceRecorder {
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        let (x, xd, tau) = (&s.state.x, &s.state.xd, &s.control.tau);
        writeln!(
            self.out,
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            s.t, x[0], x[1], x[2], x[3], xd[0], xd[1], xd[2], xd[3], tau[0], tau[1], tau[2], tau[3]
        )
        .map_err(|e| self.err(e))
    }

    fn finish(&mut self, _summary: &Summary) -> Result<(), RecordError> {
        self.out.commit().map_err(|e| self.err(e.cause()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::build::run_scenario;
    use crate::run::scenario::{ControllerKind, Scenario};

    #[test]
    fn trace_reads_back_one_row_per_period() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        let mut scenario = Scenario {
            duration: 0.01,
            ..Scenario::default()
        };
        scenario.controller.kind = ControllerKind::Feedforward;
        let mut rec = TraceRecorder::create(&path).unwrap();
        let result = run_scenario(&scenario, &Default::default(), &mut rec).unwrap();
        assert!(result.completed(), "{:?}", result.error());
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("t,z,phi_x,phi_y,phi_z,dz,dphi_x,dphi_y,dphi_z,tau0,tau1,tau2,tau3")
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 11);
        let x0 = scenario.initial_state().x;
        assert_eq!(rows[0][1..5], [x0[0], x0[1], x0[2], x0[3]]);
        assert!((rows[10][0] - 0.01).abs() < 1e-15);
        assert!(rows[0][9] > 1.0, "gravity needs a positive central force");
        assert_eq!(rows[10][9..], [0.0; 4]);
    }

    #[test]
    fn unwritable_path_is_a_clear_error() {
        let e = TraceRecorder::create(Path::new("/nonexistent-dir/trace.csv"))
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("/nonexistent-dir/trace.csv") && e.contains("cannot create"),
            "{e}"
        );
    }
}
