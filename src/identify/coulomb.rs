//! The Coulomb columns tanh(q_dot / v_c) as the low-passed forces saw them (docs/identification.md,
//! Friction near rest).
//!
//! The column needs each limb's rate near rest, where the friction law's steep middle turns
//! the limb's motion into kinks (the acceleration jumps as the friction does) and slow stretches
//! of a few percent of v_c. No one bandwidth serves both: at the kinks' bandwidth the
//! limb-length noise is comparable to v_c, and tanh of a rate that noisy is smeared (less
//! Coulomb, more viscous, the same on every seed); at the motion's own bandwidth the kinks are
//! rounded off (the other way). Two estimates of the rate bracket it, and the fit runs on both:
//! [`ColumnRates::Sharp`] gives the estimate, and its difference to [`ColumnRates::Adaptive`]
//! enters the covariance as what the data cannot resolve ([`super::estimate::Fit`]).

use nalgebra::Vector4;

use super::model_samples::Samples;
use super::signal::filtfilt;
use super::weights::difference_gain;

/// The ladder's cutoffs, in units of the main cutoff, sharpest first (each at most a quarter of
/// the sampling rate): from the friction's kinks down to the main cutoff.
pub const CUTOFF_LADDER: [f64; 6] = [5.0, 3.5, 2.5, 1.75, 1.25, 1.0];

/// Half-width of each rung's confidence interval, in its rate noise's standard deviations.
pub const ICI_THRESHOLD: f64 = 1.0;

/// How the Coulomb columns' rates are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnRates {
    /// At the sharpest rung for every sample, each column tanh's expectation over the rate's
    /// noise (the estimate).
    Sharp,
    /// Each sample at the narrowest bandwidth that agrees with the sharper ones
    /// ([`adaptive_rates`]).
    Adaptive,
}

/// The Coulomb columns per sample, low-passed like the forces, when the samples were low-passed
/// (else `None`: the plain column at the samples' rates, exact data). `limb_length_noise` (m,
/// per limb) sets the rates' noise; without noise both kinds are tanh at the sharpest rung.
pub fn coulomb_columns(
    samples: &Samples,
    coulomb_velocity: f64,
    limb_length_noise: &[f64; 4],
    kind: ColumnRates,
) -> Option<Vec<Vector4<f64>>> {
    let fc = samples.cutoff_hz?;
    let fs = 1.0 / samples.dt;
    let (n, edge) = (samples.len(), samples.edge);
    let sharpest = (CUTOFF_LADDER[0] * fc).min(0.25 * fs);
    let sharp_noise = difference_gain(Some(sharpest), fs, false).sqrt();
    let mut cols = vec![Vector4::zeros(); n];
    for i in 0..4 {
        let q: Vec<f64> = samples.q_measured.iter().map(|v| v[i]).collect();
        let col: Vec<f64> = match kind {
            ColumnRates::Sharp => {
                let sigma = limb_length_noise[i] * sharp_noise;
                central_rates(&filtfilt(&q, sharpest, fs), edge, n, fs)
                    .iter()
                    .map(|&v| expected_tanh(v, sigma, coulomb_velocity))
                    .collect()
            }
            ColumnRates::Adaptive => adaptive_rates(&q, edge, n, fc, fs, limb_length_noise[i])
                .iter()
                .map(|v| (v / coulomb_velocity).tanh())
                .collect(),
        };
        for (k, v) in filtfilt(&col, fc, fs).into_iter().enumerate() {
            cols[k][i] = v;
        }
    }
    Some(cols)
}

/// The rates of `q` at samples `edge..edge + n`, each from the narrowest rung of the ladder
/// whose interval still meets every sharper one's (central differences of the zero-phase
/// low-passed `q`; each rung's rate noise from `sigma_q`, the length noise).
pub fn adaptive_rates(
    q: &[f64],
    edge: usize,
    n: usize,
    fc: f64,
    fs: f64,
    sigma_q: f64,
) -> Vec<f64> {
    let mut rate = vec![0.0; n];
    let mut bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); n];
    let mut open = vec![true; n];
    let mut last_cutoff = f64::INFINITY;
    for factor in CUTOFF_LADDER {
        let cutoff = (factor * fc).min(0.25 * fs);
        if cutoff >= last_cutoff {
            continue;
        }
        last_cutoff = cutoff;
        let y = filtfilt(q, cutoff, fs);
        let half = ICI_THRESHOLD * sigma_q * difference_gain(Some(cutoff), fs, false).sqrt();
        for k in 0..n {
            if !open[k] {
                continue;
            }
            let v = central_rate(&y, edge + k, fs);
            let (lo, hi) = (bounds[k].0.max(v - half), bounds[k].1.min(v + half));
            if lo <= hi {
                bounds[k] = (lo, hi);
                rate[k] = v;
            } else {
                open[k] = false;
            }
        }
        if sigma_q <= 0.0 {
            break;
        }
    }
    rate
}

/// The central difference of `y` at `j` (one-sided at the ends).
fn central_rate(y: &[f64], j: usize, fs: f64) -> f64 {
    let (a, b) = (j.saturating_sub(1), (j + 1).min(y.len() - 1));
    (y[b] - y[a]) * fs / (b - a).max(1) as f64
}

fn central_rates(y: &[f64], edge: usize, n: usize, fs: f64) -> Vec<f64> {
    (edge..edge + n).map(|j| central_rate(y, j, fs)).collect()
}

/// E[tanh((v + n) / vc)] for n ~ N(0, sigma^2), by 5-point Gauss-Hermite quadrature.
fn expected_tanh(v: f64, sigma: f64, vc: f64) -> f64 {
    const X: [f64; 5] = [
        -2.020182870456086,
        -0.958572464613819,
        0.0,
        0.958572464613819,
        2.020182870456086,
    ];
    const W: [f64; 5] = [
        0.019953242059046,
        0.393619323152241,
        0.945308720482942,
        0.393619323152241,
        0.019953242059046,
    ];
    if sigma <= 0.0 {
        return (v / vc).tanh();
    }
    let s = std::f64::consts::SQRT_2 * sigma;
    X.iter()
        .zip(W)
        .map(|(x, w)| w * ((v + s * x) / vc).tanh())
        .sum::<f64>()
        / std::f64::consts::PI.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reversal with a kink (the acceleration jumps at rest) and a creep near rest: the
    /// adaptive rate's column is closer to the truth than the sharpest rung's on the creep
    /// and than the smoothest rung's across the kinks.
    #[test]
    fn the_adaptive_rate_beats_each_fixed_bandwidth_where_that_one_fails() {
        let (fs, fc, vc, sigma) = (1000.0, 16.0, 1e-3, 1e-5);
        let n = 4000;
        let t = |k: usize| k as f64 / fs - 2.0;
        // Decelerating at 0.5 m/s^2 to rest at t = 0, creeping at 1e-4 m/s for 0.1 s, then
        // accelerating back at 0.3 m/s^2.
        let pos = |t: f64| {
            if t < 0.0 {
                -0.25 * t * t
            } else if t < 0.1 {
                1e-4 * t
            } else {
                1e-5 + 1e-4 * (t - 0.1) + 0.15 * (t - 0.1).powi(2)
            }
        };
        let truth = |t: f64| {
            if t < 0.0 {
                -0.5 * t
            } else if t < 0.1 {
                1e-4
            } else {
                1e-4 + 0.3 * (t - 0.1)
            }
        };
        let mut state = 7u64;
        let mut noise = || {
            // A sum of 12 uniforms: close to normal, std sigma.
            (0..12)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                })
                .sum::<f64>()
                * sigma
        };
        let q: Vec<f64> = (0..n).map(|k| pos(t(k)) + noise()).collect();
        let (edge, m) = (500, n - 1000);
        let adaptive = adaptive_rates(&q, edge, m, fc, fs, sigma);
        let sharpest = central_rates(&filtfilt(&q, CUTOFF_LADDER[0] * fc, fs), edge, m, fs);
        let smoothest = central_rates(&filtfilt(&q, fc, fs), edge, m, fs);
        let err = |v: &[f64], lo: f64, hi: f64| {
            let ks: Vec<usize> = (0..m)
                .filter(|&k| (lo..hi).contains(&t(edge + k)))
                .collect();
            ks.iter()
                .map(|&k| ((v[k] / vc).tanh() - (truth(t(edge + k)) / vc).tanh()).abs())
                .sum::<f64>()
                / ks.len() as f64
        };
        let creep = (err(&adaptive, 0.02, 0.08), err(&sharpest, 0.02, 0.08));
        // Around each kink: into the creep at 0 s, out of it at 0.1 s.
        let kink = |v: &[f64]| err(v, -0.03, 0.02) + err(v, 0.08, 0.13);
        let kinks = (kink(&adaptive), kink(&smoothest));
        println!("creep {creep:?}, kinks {kinks:?}");
        assert!(
            creep.0 < creep.1,
            "creep: adaptive {} vs sharpest {}",
            creep.0,
            creep.1
        );
        assert!(
            kinks.0 < kinks.1,
            "kinks: adaptive {} vs smoothest {}",
            kinks.0,
            kinks.1
        );
    }
}
