//! Replay: the model's inverse dynamics (Eq. 27/34, J^T tau = M x_dd + C + G) along a measured
//! run, beside the forces measured, and what the difference says (docs/excitation.md, Replay).
//! Optional limb friction (a scenario's `[friction]`) is added to the prediction as the force
//! the actuator spends on it; the passive joints' viscous torques are left out.

use nalgebra::Vector4;
use serde::Serialize;

use super::coulomb::{coulomb_columns, ColumnRates};
use super::measured::Samples;
use crate::plant::imperfections::Friction;
use crate::robot::dynamics::{evaluate, inverse_dynamics};
use crate::robot::names::{AXIS_NAMES, LIMB_NAMES};
use crate::robot::{ModelData, RobotModel};

/// The series of a replay, one entry per sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplaySeries {
    pub t: Vec<f64>,
    pub x: Vec<Vector4<f64>>,
    pub xd: Vec<Vector4<f64>>,
    pub q: Vec<Vector4<f64>>,
    pub qd: Vec<Vector4<f64>>,
    pub measured: Vec<Vector4<f64>>,
    pub predicted: Vec<Vector4<f64>>,
}

impl ReplaySeries {
    /// measured - predicted at sample k (N).
    pub fn residual(&self, k: usize) -> Vector4<f64> {
        self.measured[k] - self.predicted[k]
    }
}

/// One limb's residual.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimbResidual {
    pub limb: String,
    /// RMS of measured - predicted (N).
    pub rms: f64,
    /// RMS of the measured force (N), for scale.
    pub rms_measured: f64,
    /// The largest |measured - predicted| (N), its time (s) and the platform pose there.
    pub worst: f64,
    pub worst_time: f64,
    pub worst_pose: Pose,
}

/// A platform pose as a scenario file writes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// A0 height (m).
    pub z: f64,
    /// phi_x, phi_y, phi_z (deg), named as [`AXIS_NAMES`].
    pub phi_deg: [f64; 3],
}

/// The JSON report of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    pub input: String,
    pub samples: usize,
    pub duration: f64,
    pub friction: bool,
    pub limbs: Vec<LimbResidual>,
    /// sqrt(sum |measured - predicted|^2 / sum |measured|^2) over every limb and sample.
    pub rms_relative: f64,
    /// Whether the model explains the run within the identification's own noise (with
    /// `--identified`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verdict: Option<Verdict>,
    /// The order of `phi_deg`.
    pub axes: [&'static str; 4],
}

/// How far a limb's RMS residual may exceed the identification's own residual (its noise and
/// model error, `noise_std_n`) for the model to explain a run. On the rapier proof a second,
/// different motion of the unchanged robot reaches 2.2x and 0.3 kg more payload 3.6x
/// (docs/identification.md, Replay's verdict).
pub const EXPLAINED_RATIO: f64 = 3.0;

/// Whether a replay's residuals are what the identification left (docs/identification.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub explains: bool,
    /// The limb whose RMS residual is the most times its identified noise, and that ratio.
    pub limb: String,
    pub rms: f64,
    pub ratio: f64,
    /// The one line a user acts on.
    pub line: String,
}

impl Verdict {
    /// The verdict of `limbs` against the identified noise per limb (N).
    pub fn new(limbs: &[LimbResidual], noise: &[f64; 4]) -> Self {
        let ratio = |i: usize| limbs[i].rms / noise[i].max(f64::MIN_POSITIVE);
        let worst = (0..limbs.len().min(4))
            .max_by(|&a, &b| ratio(a).total_cmp(&ratio(b)))
            .unwrap_or(0);
        let (rms, r) = (limbs[worst].rms, ratio(worst));
        let explains = r <= EXPLAINED_RATIO;
        let line = if explains {
            format!(
                "the model explains the run: every limb's rms residual within {EXPLAINED_RATIO}x \
                 the identified noise (worst {}: {r:.2}x)",
                limbs[worst].limb
            )
        } else {
            format!(
                "the robot changed: rms residual {rms:.3} N on {}, {r:.1} times the identified \
                 noise ({:.3} N); identify it again",
                limbs[worst].limb, noise[worst]
            )
        };
        Self {
            explains,
            limb: limbs[worst].limb.clone(),
            rms,
            ratio: r,
            line,
        }
    }
}

/// A replay that cannot be computed.
#[derive(Debug, thiserror::Error)]
#[error("{input}: t = {t} s: {msg}")]
pub struct ReplayError {
    pub input: String,
    pub t: f64,
    pub msg: String,
}

/// The predicted forces along `samples` (from `input`), with `friction` if given.
pub fn replay(
    model: &RobotModel,
    samples: &Samples,
    friction: Option<&Friction>,
    input: &str,
) -> Result<ReplaySeries, ReplayError> {
    let n = samples.len();
    let mut s = ReplaySeries {
        t: samples.t.clone(),
        x: samples.x.clone(),
        xd: samples.xd.clone(),
        q: Vec::with_capacity(n),
        qd: Vec::with_capacity(n),
        measured: samples.tau.clone(),
        predicted: Vec::with_capacity(n),
    };
    let mut data = ModelData::new();
    for k in 0..n {
        evaluate(model, &mut data, &samples.x[k], &samples.xd[k]);
        let tau = inverse_dynamics(&data, &samples.xdd[k], &Vector4::zeros()).map_err(|e| {
            ReplayError {
                input: input.to_string(),
                t: samples.t[k],
                msg: e.to_string(),
            }
        })?;
        s.q.push(data.q);
        s.qd.push(data.qd);
        s.predicted.push(tau);
    }
    // The actuator also overcomes the limb friction, predicted as the identification fits it
    // (its Coulomb term from the sharp rates, low-passed like the forces), so that a replay of
    // an identified robot reproduces the residual its report states.
    if let Some(f) = friction {
        let vc = f.coulomb_velocity;
        let coulomb = coulomb_columns(samples, vc, &[0.0; 4], ColumnRates::Sharp);
        for k in 0..n {
            let qd = s.qd[k];
            s.predicted[k] += Vector4::from_fn(|i, _| {
                let col = coulomb.as_ref().map_or((qd[i] / vc).tanh(), |c| c[k][i]);
                f.coulomb[i] * col + f.viscous[i] * qd[i]
            });
        }
    }
    Ok(s)
}

/// The per-limb statistics of a replay.
pub fn report(s: &ReplaySeries, input: &str, friction: bool) -> ReplayReport {
    let n = s.t.len().max(1) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    let limbs = (0..4)
        .map(|i| {
            let (mut sq, mut sqm, mut worst, mut at) = (0.0, 0.0, 0.0, 0);
            for k in 0..s.t.len() {
                let r = s.residual(k)[i];
                sq += r * r;
                sqm += s.measured[k][i] * s.measured[k][i];
                if r.abs() > worst {
                    (worst, at) = (r.abs(), k);
                }
            }
            num += sq;
            den += sqm;
            let x = s.x.get(at).copied().unwrap_or_default();
            LimbResidual {
                limb: LIMB_NAMES[i].to_string(),
                rms: (sq / n).sqrt(),
                rms_measured: (sqm / n).sqrt(),
                worst,
                worst_time: s.t.get(at).copied().unwrap_or(0.0),
                worst_pose: Pose {
                    z: x[0],
                    phi_deg: [x[1].to_degrees(), x[2].to_degrees(), x[3].to_degrees()],
                },
            }
        })
        .collect();
    ReplayReport {
        input: input.to_string(),
        samples: s.t.len(),
        duration: s.t.last().copied().unwrap_or(0.0) - s.t.first().copied().unwrap_or(0.0),
        friction,
        limbs,
        rms_relative: if den > 0.0 { (num / den).sqrt() } else { 0.0 },
        verdict: None,
        axes: AXIS_NAMES,
    }
}
