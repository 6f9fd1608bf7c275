//! The closed-loop error equation (44), e_dd + Kd e_dot + Kp e = N, as the GA evaluates it
//! (paper Section 3.2, Fig. 5 step 2 "error equation solution" and step 3 "fitness value
//! evaluation", Eq. 46).
//!
//! - **Error equation under zero-order hold.** The controller acts every dt with held forces, so
//!   the feedback acceleration u = Kp e_k + Kd e_dot_k is constant over a period and e_dd is
//!   constant too: the prediction steps (44) exactly under that hold ([`error_step`]), which is
//!   cheap and shows what the continuous equation (45) hides. By Jury's test the sampled loop is
//!   stable iff 0 < Kp dt^2 / 2 < Kd dt < 2 ([`sampled_spectral_radius`] below
//!   [`STABILITY_LIMIT`](super::settings::STABILITY_LIMIT)); at 1 ms the
//!   paper's CTC (Table III, Kd = 2000) sits on that limit, with one error mode at z = -1.
//! - **Fitness** ([`fitness`]) = mean |e| (or RMS e) over `horizon_steps` periods (Eq. 46 over
//!   the horizon), plus a gain-size penalty (at steady state |e| ~ N / Kp, so without it Kp would
//!   always sit on its bound) and a gain-change penalty (the landscape is flat near the optimum;
//!   without it the gains jitter): [`penalty`].
//! - **Constraints** ([`violation`]; Deb's rule: any feasible individual beats any infeasible
//!   one, infeasible ones rank by violation): damping ratio >= `min_damping` (the prediction
//!   holds N constant and cannot see a lightly damped loop ring when N changes), spectral radius
//!   of the sampled error dynamics <= `max_spectral_radius`, and predicted |e_dd| within
//!   `max_error_acceleration` (a large error is not met with a stiff kick).

use super::settings::{ErrorNorm, GaSettings};

/// Spectral radius of the sampled error dynamics of one axis (Eq. 45 under zero-order hold):
/// e_dd = N - Kp e_k - Kd e_dot_k held over a period dt gives
/// [e, e_dot]_{k+1} = A [e, e_dot]_k + b N with
/// A = [[1 - Kp dt^2/2, dt - Kd dt^2/2], [-Kp dt, 1 - Kd dt]].
pub fn sampled_spectral_radius(kp: f64, kd: f64, dt: f64) -> f64 {
    let tr = 2.0 - 0.5 * kp * dt * dt - kd * dt;
    let det = 1.0 - kd * dt + 0.5 * kp * dt * dt;
    let disc = tr * tr - 4.0 * det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        (0.5 * (tr + s)).abs().max((0.5 * (tr - s)).abs())
    } else {
        det.max(0.0).sqrt()
    }
}

/// The error equation (44) under zero-order hold, advanced one control period: the feedback
/// acceleration Kp e + Kd e_dot is held, so e_dd is constant and the step is exact.
#[inline]
pub fn error_step(e: f64, ed: f64, kp: f64, kd: f64, n: f64, dt: f64) -> (f64, f64) {
    let a = n - (kp * e + kd * ed);
    (e + (dt * ed + 0.5 * dt * dt * a), ed + dt * a)
}

/// The situation a tuning event predicts from, for one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Measured error and its rate (Eqs. 35-36).
    pub e: f64,
    pub ed: f64,
    /// Estimated N of Eq. 44 (held constant over the horizon).
    pub n: f64,
    pub dt: f64,
    /// Gains in force (0 before the first event: then every candidate pays the same).
    pub kp_now: f64,
    pub kd_now: f64,
}

/// Fitness of every infeasible candidate, plus its violation: any feasible one ranks first
/// (Deb's feasibility rule; feasible fitness values are errors in m or rad, far below 1).
pub const INFEASIBLE: f64 = 1.0e6;

/// How far gains (kp, kd), whose predicted peak error acceleration over the horizon is
/// `peak_a`, violate the constraints of `s` (0 = feasible): damping under `min_damping`,
/// spectral radius over `max_spectral_radius`, acceleration over `max_error_acceleration`.
pub fn violation(s: &GaSettings, kp: f64, kd: f64, dt: f64, peak_a: f64) -> f64 {
    let zeta = kd / (2.0 * kp.sqrt());
    let v_damp = if s.min_damping > 0.0 {
        (1.0 - zeta / s.min_damping).max(0.0)
    } else {
        0.0
    };
    let v_rho = (sampled_spectral_radius(kp, kd, dt) - s.max_spectral_radius).max(0.0);
    let v_acc = (peak_a / s.max_error_acceleration - 1.0).max(0.0);
    v_damp + v_rho + v_acc
}

/// The penalties of the fitness: gain size, and change from the gains in force measured
/// as (g - g_now) / (g + g_now) (0.33 for a factor of 2).
pub fn penalty(s: &GaSettings, kp: f64, kd: f64, p: &Prediction) -> f64 {
    let (rp, rd) = (kp / s.kp_bounds[1], kd / s.kd_bounds[1]);
    let (cp, cd) = (
        (kp - p.kp_now) / (kp + p.kp_now),
        (kd - p.kd_now) / (kd + p.kd_now),
    );
    s.gain_penalty * (rp * rp + rd * rd) + s.change_penalty * (cp * cp + cd * cd)
}

/// The error equation (44) solved over the horizon for gains (kp, kd): the predicted tracking
/// error (in the units of `error_norm`) and the peak error acceleration |e_dd| =
/// |N - (Kp e + Kd e_dot)|.
pub fn predict(s: &GaSettings, p: &Prediction, kp: f64, kd: f64) -> (f64, f64) {
    let (mut e, mut ed) = (p.e, p.ed);
    let (mut acc, mut peak_a) = (0.0, 0.0f64);
    for _ in 0..s.horizon_steps {
        let a = p.n - (kp * e + kd * ed);
        if a.abs() > peak_a {
            peak_a = a.abs();
        }
        (e, ed) = error_step(e, ed, kp, kd, p.n, p.dt);
        acc += match s.error_norm {
            ErrorNorm::MeanAbs => e.abs(),
            ErrorNorm::Rms => e * e,
        };
    }
    (finish_norm(s, acc), peak_a)
}

/// The tracking error from the sum over the horizon of |e| (mean-abs) or e^2 (rms).
#[inline]
pub(super) fn finish_norm(s: &GaSettings, acc: f64) -> f64 {
    let mean = acc / s.horizon_steps as f64;
    match s.error_norm {
        ErrorNorm::MeanAbs => mean,
        ErrorNorm::Rms => mean.sqrt(),
    }
}

/// Fitness (Eq. 46, lower is better): the predicted tracking error over the horizon plus the
/// penalties when the gains are feasible, else [`INFEASIBLE`] plus the violation; +inf when the
/// prediction is not finite.
pub fn fitness(s: &GaSettings, p: &Prediction, kp: f64, kd: f64) -> f64 {
    let (track, peak_a) = predict(s, p, kp, kd);
    finish_fitness(s, p, kp, kd, track, peak_a)
}

/// [`fitness`] from the prediction's tracking error and peak error acceleration.
#[inline]
pub(super) fn finish_fitness(
    s: &GaSettings,
    p: &Prediction,
    kp: f64,
    kd: f64,
    track: f64,
    peak_a: f64,
) -> f64 {
    let v = violation(s, kp, kd, p.dt, peak_a);
    let z = if v > 0.0 {
        INFEASIBLE + v
    } else {
        track + penalty(s, kp, kd, p)
    };
    if z.is_finite() {
        z
    } else {
        f64::INFINITY
    }
}
