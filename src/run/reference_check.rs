//! The up-front check of a run's reference: sampled along its whole length against every
//! limb's stroke, the U-joint singularity and the cond(J) limit, so that an unreachable move is
//! refused before the run instead of failing seconds into it (docs/model.md, Checks).
//!
//! It reads the reference only through a sampling closure, so every trajectory kind is checked
//! the same way.

use crate::config::ConfigError;
use crate::robot::checks::{condition_number, U_JOINT_COS_LIMIT};
use crate::robot::kinematics::update_kinematics;
use crate::robot::names::LIMB_NAMES;
use crate::robot::{ModelData, RobotModel};
use crate::trajectory::Reference;

/// Most samples of a reference; fewer when the run has fewer control periods.
pub const MAX_REFERENCE_SAMPLES: usize = 1000;

/// The sample times over [0, duration]: `MAX_REFERENCE_SAMPLES` intervals or one per control
/// period, whichever is fewer, and both ends.
pub fn sample_times(duration: f64, period: f64) -> impl Iterator<Item = f64> {
    let periods = (duration / period).ceil();
    // f64 before the cast: the period count may be astronomically large.
    let n = if periods.is_finite() && periods >= 1.0 {
        periods.min(MAX_REFERENCE_SAMPLES as f64) as usize
    } else {
        MAX_REFERENCE_SAMPLES
    };
    (0..=n).map(move |k| {
        if k == n {
            duration
        } else {
            duration * k as f64 / n as f64
        }
    })
}

/// Checks the reference `at(t)` over [0, duration] against `model`'s strokes, U joints and
/// cond(J) limit (`model.cond_limit`, the scenario's `limits.max_jacobian_condition`). The
/// error names `origin`, the time, the limb and the word "trajectory".
pub fn check_reference(
    model: &RobotModel,
    duration: f64,
    period: f64,
    origin: &str,
    at: impl Fn(f64) -> Reference,
) -> Result<(), ConfigError> {
    let refuse = |msg: String| ConfigError::Refused {
        file: origin.to_string(),
        msg,
    };
    let mut data = ModelData::new();
    for t in sample_times(duration, period) {
        let r = at(t);
        if let Some(i) = (0..4).find(|&i| !(r.x[i].is_finite() && r.xd[i].is_finite())) {
            return Err(refuse(format!(
                "trajectory is not finite at t = {t:.2} s (axis {i})"
            )));
        }
        update_kinematics(model, &mut data, &r.x, &r.xd);
        for (i, name) in LIMB_NAMES.iter().enumerate() {
            let [min, max] = model.stroke[i];
            let q = data.q[i];
            if !(q >= min && q <= max) {
                return Err(refuse(format!(
                    "trajectory leaves the strokes at t = {t:.2} s: {name} length {} m, \
                     allowed [{min:.3}, {max:.3}] m",
                    outside_text(q, min, max)
                )));
            }
        }
        for (i, leg) in data.legs.iter().enumerate() {
            if leg.cos_u.is_nan() || leg.cos_u.abs() >= U_JOINT_COS_LIMIT {
                return Err(refuse(format!(
                    "trajectory reaches the universal-joint singularity at t = {t:.2} s: {} has \
                     |w . u1| = {:.4}, allowed < {U_JOINT_COS_LIMIT}",
                    LIMB_NAMES[i + 1],
                    leg.cos_u.abs()
                )));
            }
        }
        let cond = condition_number(&data.jac);
        if cond.is_nan() || cond > model.cond_limit {
            return Err(refuse(format!(
                "trajectory reaches a singular pose at t = {t:.2} s: the limb Jacobian's \
                 condition number is {cond:.3e}, allowed <= {:.1e} \
                 (limits.max_jacobian_condition)",
                model.cond_limit
            )));
        }
    }
    Ok(())
}

/// A length outside [min, max] with enough digits to show it is outside (3 at least).
fn outside_text(q: f64, min: f64, max: f64) -> String {
    (3..=9)
        .map(|d| (d, format!("{q:.d$}")))
        .find(|(d, text)| *text != format!("{min:.d$}") && *text != format!("{max:.d$}"))
        .map_or_else(|| format!("{q}"), |(_, text)| text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{RobotParams, Variant};
    use crate::trajectory::Septic;

    fn model() -> RobotModel {
        RobotModel::new(&RobotParams::default(), Variant::Exact)
    }

    #[test]
    fn a_length_just_outside_shows_enough_digits() {
        assert_eq!(outside_text(0.512, 0.25, 0.45), "0.512");
        assert_eq!(outside_text(0.40004, 0.25, 0.4), "0.40004");
        assert_eq!(outside_text(f64::NAN, 0.25, 0.4), "NaN");
    }

    #[test]
    fn samples_cover_both_ends_and_at_most_the_cap() {
        let t: Vec<f64> = sample_times(10.0, 1e-3).collect();
        assert_eq!(t.len(), MAX_REFERENCE_SAMPLES + 1);
        assert_eq!((t[0], *t.last().unwrap()), (0.0, 10.0));
        let t: Vec<f64> = sample_times(0.5, 0.1).collect();
        assert_eq!(t.len(), 6);
        assert_eq!(sample_times(1.0, 1e-300).count(), MAX_REFERENCE_SAMPLES + 1);
    }

    #[test]
    fn the_paper_move_passes_and_an_unreachable_end_is_refused_with_time_and_limb() {
        let m = model();
        let paper = Septic::paper();
        check_reference(&m, 10.0, 1e-3, "s.toml", |t| paper.eval(t)).unwrap();
        let high = Septic::from_degrees([0.313, 0.0, 0.0, -10.0], [0.9, 0.0, 0.0, -10.0], 10.0);
        let e = check_reference(&m, 10.0, 1e-3, "s.toml", |t| high.eval(t))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml: trajectory leaves the strokes at t = ")
                && e.contains("allowed [0.250, 0.400] m"),
            "{e}"
        );
        // The violation is found where it starts (a leg passes 0.40 m near 3 s), not at the end.
        let t: f64 = e["s.toml: trajectory leaves the strokes at t = ".len()..][..4]
            .parse()
            .unwrap();
        assert!(t > 2.0 && t < 5.0, "{e}");
        let tilt = Septic::from_degrees([0.313, 0.0, 0.0, -10.0], [0.313, 60.0, 0.0, -10.0], 5.0);
        let e = check_reference(&m, 5.0, 1e-3, "s.toml", |t| tilt.eval(t))
            .unwrap_err()
            .to_string();
        assert!(e.contains("trajectory"), "{e}");
        // A tight cond(J) limit is the scenario's, and is named.
        let mut tight = model();
        tight.cond_limit = 2.0;
        let e = check_reference(&tight, 10.0, 1e-3, "s.toml", |t| paper.eval(t))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("at t = 0.00 s") && e.contains("limits.max_jacobian_condition"),
            "{e}"
        );
    }
}
