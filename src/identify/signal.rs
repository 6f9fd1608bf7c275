//! Signal processing of measured runs (docs/identification.md, From measurements to samples):
//! uniform resampling, zero-phase low-pass filtering and central differences.
//!
//! The filter is the plant's 2nd-order Butterworth run forward and backward (zero phase, 4th
//! order in magnitude: |H|^2 = 1 / (1 + (f/fc)^4)); the signal is detrended (the line through
//! its end points removed) and extended by odd reflection before filtering, so that neither end
//! starts from a jump.

use nalgebra::Vector4;

use crate::config::number_text;
use crate::plant::imperfections::butterworth2_lowpass;

/// Samples that cannot be put on a uniform grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignalError {
    #[error(
        "gap of {} s after t = {} s; at most {MAX_GAP_PERIODS} sampling periods ({} s) allowed",
        number_text(*gap),
        number_text(*after),
        number_text(*allowed)
    )]
    Gap { gap: f64, after: f64, allowed: f64 },
    #[error("has {0} samples; a sampling period needs two at least")]
    TooFew(usize),
}

/// Relative slack of the gap bound: a gap of exactly [`MAX_GAP_PERIODS`] periods, computed
/// from rounded times, is allowed.
const GAP_SLACK: f64 = 1e-9;

/// Largest allowed gap between samples, in median sampling periods; longer gaps are refused,
/// since interpolating across them would invent motion.
pub const MAX_GAP_PERIODS: f64 = 10.0;

/// Relative jitter of the sampling period below which the samples count as uniform.
pub const UNIFORM_JITTER: f64 = 1e-3;

/// The median of the sampling periods of strictly increasing `t`.
pub fn median_period(t: &[f64]) -> f64 {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    dt[dt.len() / 2]
}

/// What resampling found: the uniform period, and whether interpolation was needed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub dt: f64,
    pub resampled: bool,
}

/// Puts `(t, values)` onto a uniform grid t0 + k dt (dt = the median period) by linear
/// interpolation when the period jitters by more than [`UNIFORM_JITTER`]. Errs with the time of
/// the first gap longer than [`MAX_GAP_PERIODS`] periods. `t` must increase strictly.
#[allow(clippy::type_complexity)]
pub fn uniform(
    t: &[f64],
    values: &[&[Vector4<f64>]],
) -> Result<(Grid, Vec<f64>, Vec<Vec<Vector4<f64>>>), SignalError> {
    if t.len() < 2 {
        return Err(SignalError::TooFew(t.len()));
    }
    let dt = median_period(t);
    let mut jitter: f64 = 0.0;
    for w in t.windows(2) {
        let d = w[1] - w[0];
        if d > MAX_GAP_PERIODS * dt * (1.0 + GAP_SLACK) {
            return Err(SignalError::Gap {
                gap: d,
                after: w[0],
                allowed: MAX_GAP_PERIODS * dt,
            });
        }
        jitter = jitter.max((d - dt).abs() / dt);
    }
    if jitter <= UNIFORM_JITTER {
        let out = values.iter().map(|v| v.to_vec()).collect();
        return Ok((
            Grid {
                dt,
                resampled: false,
            },
            t.to_vec(),
            out,
        ));
    }
    let n = ((t[t.len() - 1] - t[0]) / dt).floor() as usize + 1;
    let grid: Vec<f64> = (0..n).map(|k| t[0] + k as f64 * dt).collect();
    let mut out: Vec<Vec<Vector4<f64>>> = values.iter().map(|_| Vec::with_capacity(n)).collect();
    let mut j = 0;
    for &tk in &grid {
        while j + 2 < t.len() && t[j + 1] < tk {
            j += 1;
        }
        let f = ((tk - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0);
        for (o, v) in out.iter_mut().zip(values) {
            o.push(v[j] * (1.0 - f) + v[j + 1] * f);
        }
    }
    Ok((
        Grid {
            dt,
            resampled: true,
        },
        grid,
        out,
    ))
}

/// Zero-phase low-pass of one channel at cutoff `fc` (Hz), sampling rate `fs` (Hz).
pub fn filtfilt(x: &[f64], fc: f64, fs: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return x.to_vec();
    }
    let (a, b) = (x[0], x[n - 1]);
    let line = |k: usize| a + (b - a) * k as f64 / (n - 1) as f64;
    let d: Vec<f64> = (0..n).map(|k| x[k] - line(k)).collect();
    // Odd reflection about both ends (the detrended ends are 0): continuous value and slope.
    let pad = ((3.0 * fs / fc).ceil() as usize).min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|k| -d[k]));
    ext.extend_from_slice(&d);
    ext.extend((1..=pad).map(|k| -d[n - 1 - k]));
    let mut y = butterworth2_lowpass(&ext, fc, fs);
    y.reverse();
    let mut y = butterworth2_lowpass(&y, fc, fs);
    y.reverse();
    (0..n).map(|k| y[k + pad] + line(k)).collect()
}

/// [`filtfilt`] of every component of a vector series.
pub fn filtfilt4(v: &[Vector4<f64>], fc: f64, fs: f64) -> Vec<Vector4<f64>> {
    let mut out = vec![Vector4::zeros(); v.len()];
    for i in 0..4 {
        let ch: Vec<f64> = v.iter().map(|s| s[i]).collect();
        for (o, y) in out.iter_mut().zip(filtfilt(&ch, fc, fs)) {
            o[i] = y;
        }
    }
    out
}

/// Central differences at the interior samples 1..n-1: (x_dot, x_dd) with
/// x_dot_k = (x_k+1 - x_k-1) / (2 dt), x_dd_k = (x_k+1 - 2 x_k + x_k-1) / dt^2 (error O(dt^2)).
pub fn central_differences(x: &[Vector4<f64>], dt: f64) -> (Vec<Vector4<f64>>, Vec<Vector4<f64>>) {
    let n = x.len();
    let mut xd = vec![Vector4::zeros(); n];
    let mut xdd = vec![Vector4::zeros(); n];
    for k in 1..n.saturating_sub(1) {
        xd[k] = (x[k + 1] - x[k - 1]) / (2.0 * dt);
        xdd[k] = (x[k + 1] - x[k] * 2.0 + x[k - 1]) / (dt * dt);
    }
    (xd, xdd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filtfilt_has_no_phase_and_removes_high_frequencies() {
        let fs = 1000.0;
        let n = 4000;
        let t = |k: usize| k as f64 / fs;
        let slow: Vec<f64> = (0..n)
            .map(|k| 0.3 + 0.01 * (std::f64::consts::TAU * 1.0 * t(k)).sin() + 0.002 * t(k))
            .collect();
        let noisy: Vec<f64> = (0..n)
            .map(|k| slow[k] + 1e-3 * (std::f64::consts::TAU * 200.0 * t(k)).sin())
            .collect();
        let y = filtfilt(&noisy, 20.0, fs);
        // Away from the ends: the 1 Hz part passes (|H|^2 = 1/(1 + 20^-4) ~ 1 - 6e-6) in phase,
        // the 200 Hz part is attenuated by 1/(1 + 10^4).
        let err = (200..n - 200)
            .map(|k| (y[k] - slow[k]).abs())
            .fold(0.0, f64::max);
        assert!(err < 2e-6, "{err}");
        // The ends carry no start-up transient of the filter (from rest it would be ~0.3): odd
        // reflection pins them to the measured end values, noise included (hence the trimming).
        for k in [0, n - 1] {
            assert!((y[k] - slow[k]).abs() <= 1.01e-3, "{k}: {}", y[k] - slow[k]);
        }
        assert!((y[100] - slow[100]).abs() < 2e-5, "{}", y[100] - slow[100]);
    }

    #[test]
    fn central_differences_of_a_cubic_are_exact_to_rounding() {
        let dt = 1e-3;
        let x: Vec<Vector4<f64>> = (0..50)
            .map(|k| {
                let t = k as f64 * dt;
                Vector4::new(t * t, t * t * t, 1.0 - t, 2.0 * t * t)
            })
            .collect();
        let (xd, xdd) = central_differences(&x, dt);
        let t = 20.0 * dt;
        // Central differences are exact for quadratics; the cubic's x_dot gets dt^2 (=1e-6).
        assert!((xd[20][0] - 2.0 * t).abs() < 1e-9);
        assert!((xd[20][1] - 3.0 * t * t - dt * dt).abs() < 1e-9);
        assert!((xdd[20][0] - 2.0).abs() < 1e-6);
        assert!((xdd[20][1] - 6.0 * t).abs() < 1e-6);
        assert!((xdd[20][3] - 4.0).abs() < 1e-6);
    }

    #[test]
    fn uniform_resamples_jittered_time_and_refuses_gaps() {
        let t: Vec<f64> = (0..100)
            .map(|k| k as f64 * 0.01 + if k % 2 == 1 { 0.002 } else { 0.0 })
            .collect();
        let v: Vec<Vector4<f64>> = t.iter().map(|&s| Vector4::repeat(3.0 * s)).collect();
        let (grid, tg, out) = uniform(&t, &[&v]).unwrap();
        assert!(grid.resampled);
        for (tk, vk) in tg.iter().zip(&out[0]) {
            assert!((vk[0] - 3.0 * tk).abs() < 1e-12); // linear data: interpolation exact
        }
        let mut t2: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        for s in t2.iter_mut().skip(50) {
            *s += 0.5;
        }
        let e = uniform(&t2, &[&v]).unwrap_err().to_string();
        assert!(e.contains("gap") && e.contains("0.51"), "{e}");
        let (g, _, _) = uniform(&t2[..50], &[&v[..50]]).unwrap();
        assert!(!g.resampled);
    }

    #[test]
    fn a_gap_of_exactly_the_allowed_length_is_allowed_whatever_the_rounding() {
        // Times as a 100 Hz CSV holds them (k * 0.01, rounded), nine samples missing after
        // the 194th: a gap of ten periods that rounding makes 2e-15 longer than ten medians.
        let mut t: Vec<f64> = (0..300).map(|k| k as f64 * 0.01).collect();
        t.drain(194..203);
        let gap = t[194] - t[193];
        assert!(
            gap > 10.0 * median_period(&t),
            "the case needs rounding noise: {gap}"
        );
        let v = vec![Vector4::zeros(); t.len()];
        uniform(&t, &[&v]).unwrap();
        // One sample more missing: eleven periods, refused.
        t.remove(194);
        let e = uniform(&t, &[&v[..t.len()]]).unwrap_err();
        assert!(matches!(e, SignalError::Gap { .. }), "{e}");
    }
}
