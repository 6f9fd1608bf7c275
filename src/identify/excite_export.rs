//! A scenario's motion as a robot's own controller takes it (`upsps-twin excite --export`): the
//! limb lengths q (Eq. 6) and rates q_dot = J x_dot (Eq. 7) at every control period, as CSV.

use std::fmt::Write;

use thiserror::Error;

use crate::robot::kinematics::limb_lengths_and_rates;
use crate::robot::names::JOINT_NAMES;
use crate::robot::RobotModel;
use crate::run::scenario::Scenario;

/// The header of the limb CSV: time (s), lengths (m), rates (m/s).
pub const LIMB_CSV_HEADER: &str = "t,q0,q1,q2,q3,dq0,dq1,dq2,dq3";

/// A motion that a robot cannot follow as written.
#[derive(Debug, Error, PartialEq)]
pub enum ExportError {
    #[error(
        "limb {limb} ({name}) would be {q:.6} m at t = {t:.3} s, outside its stroke \
         [{lo}, {hi}] m; the motion cannot be exported"
    )]
    Stroke {
        limb: usize,
        name: &'static str,
        q: f64,
        t: f64,
        lo: f64,
        hi: f64,
    },
}

/// The CSV of the scenario's reference, one row per control period from 0 to the duration
/// (both included); every limb inside its stroke, or nothing.
pub fn limb_csv(model: &RobotModel, scenario: &Scenario) -> Result<String, ExportError> {
    let trajectory = scenario.trajectory();
    let steps = scenario.steps();
    let dt = scenario.control_period;
    let mut out = String::with_capacity(100 * (steps + 2));
    out.push_str(LIMB_CSV_HEADER);
    out.push('\n');
    for k in 0..=steps {
        let t = (k as f64 * dt).min(scenario.duration);
        let r = trajectory.eval(t);
        let (q, qd) = limb_lengths_and_rates(model, &r.x, &r.xd);
        for (i, &qi) in q.iter().enumerate() {
            let [lo, hi] = model.stroke[i];
            if !(lo..=hi).contains(&qi) {
                return Err(ExportError::Stroke {
                    limb: i,
                    name: JOINT_NAMES[i],
                    q: qi,
                    t,
                    lo,
                    hi,
                });
            }
        }
        // Fixed decimals: nanometres and nanometres per second, the same bytes every time.
        write!(out, "{t:.6}").expect("writing to a String");
        for v in q.iter().chain(qd.iter()) {
            write!(out, ",{v:.9}").expect("writing to a String");
        }
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, Variant};

    #[test]
    fn the_paper_move_exports_its_limbs_and_a_stroke_overrun_is_refused() {
        let model = RobotModel::new(&RobotParams::default(), Variant::Exact);
        let mut s = Scenario {
            duration: 0.01,
            ..Default::default()
        };
        s.trajectory.duration = 0.01;
        let csv = limb_csv(&model, &s).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], LIMB_CSV_HEADER);
        assert_eq!(rows.len(), 12);
        // At rest at the start: the central limb is z, the rates zero.
        let first: Vec<f64> = rows[1].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(first[0], 0.0);
        assert!((first[1] - 0.313).abs() < 1e-9, "{first:?}");
        assert!(first[5..].iter().all(|v| v.abs() < 1e-9), "{first:?}");
        // A move whose z leaves the central stroke.
        let mut far = s.clone();
        far.trajectory.end[0] = 0.5;
        far.duration = 10.0;
        far.trajectory.duration = 10.0;
        let e = limb_csv(&model, &far).unwrap_err().to_string();
        assert!(
            e.starts_with("limb ") && e.contains("outside its stroke [0.25, 0.4] m"),
            "{e}"
        );
    }
}
