//! The low-pass cutoff chosen from the data (docs/identification.md, The cutoff): the spectra
//! of the limb lengths show where the motion ends and the sensor noise begins. The noise floor
//! is the median power above a quarter of the sampling rate (where no motion of a robot this
//! size is), the motion's top the highest frequency whose power stands [`SIGNAL_OVER_FLOOR`]
//! above that floor, and the cutoff [`CUTOFF_OVER_MOTION`] times that top. The same floors give
//! the noise of the limb lengths and of the forces, which the fit's weights propagate
//! ([`super::weights`]).

use nalgebra::Vector4;

/// Power ratio over the noise floor (20 dB) at which a frequency still carries motion.
pub const SIGNAL_OVER_FLOOR: f64 = 100.0;
/// The cutoff relative to the motion's top frequency: the forward-backward filter passes
/// 94 % at half its cutoff, and both sides of tau = Y theta are filtered alike.
pub const CUTOFF_OVER_MOTION: f64 = 2.0;
/// Limb-length noise below which no filter is applied (m): below any real sensor's resolution,
/// i.e. the data are exact and filtering would only bend the nonlinear terms.
pub const EXACT_LENGTH_NOISE: f64 = 1e-9;
/// Length of the spectral segments (s): resolves the motion's lowest harmonics.
const SEGMENT_SECONDS: f64 = 2.0;
/// Probe frequencies below and above a quarter of the sampling rate.
const SIGNAL_PROBES: usize = 64;
const FLOOR_PROBES: usize = 24;

/// What the spectra say about a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralFindings {
    /// The cutoff (Hz), or `None` for exact data.
    pub cutoff_hz: Option<f64>,
    /// One line: why this cutoff.
    pub reason: String,
    /// Standard deviation of the white noise on each limb length (m) and force (N), from the
    /// floors.
    pub limb_length_noise: [f64; 4],
    pub force_noise: [f64; 4],
    /// The highest frequency that carries motion (Hz), over the four limbs.
    pub motion_top_hz: f64,
}

/// Welch power spectral density (one-sided, per Hz) of `x` at `freqs`: Hann segments with half
/// overlap, each linearly detrended, by Goertzel sums (only the probed frequencies are needed).
pub fn psd(x: &[f64], fs: f64, freqs: &[f64]) -> Vec<f64> {
    let n = x.len();
    let len = ((SEGMENT_SECONDS * fs).round() as usize)
        .clamp(16, (n / 2).max(16))
        .min(n);
    let hop = (len / 2).max(1);
    let w: Vec<f64> = (0..len)
        .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / len as f64).cos())
        .collect();
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let mut out = vec![0.0; freqs.len()];
    let mut segments = 0usize;
    let mut seg = vec![0.0; len];
    let mut start = 0;
    while start + len <= n {
        let s = &x[start..start + len];
        // Least-squares line through the segment, removed.
        let mean_k = (len - 1) as f64 / 2.0;
        let mean_x = s.iter().sum::<f64>() / len as f64;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (k, v) in s.iter().enumerate() {
            let dk = k as f64 - mean_k;
            sxy += dk * (v - mean_x);
            sxx += dk * dk;
        }
        let slope = sxy / sxx;
        for (k, v) in s.iter().enumerate() {
            seg[k] = (v - mean_x - slope * (k as f64 - mean_k)) * w[k];
        }
        for (o, f) in out.iter_mut().zip(freqs) {
            let omega = std::f64::consts::TAU * f / fs;
            let coeff = 2.0 * omega.cos();
            let (mut s1, mut s2) = (0.0, 0.0);
            for v in &seg {
                let s0 = v + coeff * s1 - s2;
                s2 = s1;
                s1 = s0;
            }
            let power = s1 * s1 + s2 * s2 - coeff * s1 * s2;
            *o += 2.0 * power / (fs * w2);
        }
        segments += 1;
        start += hop;
    }
    out.iter().map(|v| v / segments.max(1) as f64).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The probe frequencies: log-spaced from the segment resolution to fs / 4, and linear across
/// the floor band (fs / 4, 0.45 fs).
fn probes(fs: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let len = ((SEGMENT_SECONDS * fs).round() as usize).clamp(16, (n / 2).max(16));
    let lo = 2.0 * fs / len as f64;
    let hi = 0.25 * fs;
    let signal = (0..SIGNAL_PROBES)
        .map(|k| lo * (hi / lo).powf(k as f64 / (SIGNAL_PROBES - 1) as f64))
        .collect();
    let floor = (0..FLOOR_PROBES)
        .map(|k| fs * (0.26 + 0.19 * k as f64 / (FLOOR_PROBES - 1) as f64))
        .collect();
    (signal, floor)
}

/// The cutoff and the noise of a run sampled uniformly at `fs` (docs/identification.md, The
/// cutoff).
pub fn analyse(q: &[Vector4<f64>], tau: &[Vector4<f64>], fs: f64) -> SpectralFindings {
    let (signal, floor_f) = probes(fs, q.len());
    let mut limb_length_noise = [0.0; 4];
    let mut force_noise = [0.0; 4];
    let mut top: f64 = 0.0;
    for i in 0..4 {
        let qi: Vec<f64> = q.iter().map(|v| v[i]).collect();
        let floor = median(psd(&qi, fs, &floor_f));
        // White noise of variance s^2 has a one-sided density 2 s^2 / fs.
        limb_length_noise[i] = (floor * fs / 2.0).sqrt();
        let p = psd(&qi, fs, &signal);
        if let Some(k) = p.iter().rposition(|v| *v > SIGNAL_OVER_FLOOR * floor) {
            top = top.max(signal[k]);
        }
        let ti: Vec<f64> = tau.iter().map(|v| v[i]).collect();
        force_noise[i] = (median(psd(&ti, fs, &floor_f)) * fs / 2.0).sqrt();
    }
    let worst = limb_length_noise.iter().cloned().fold(0.0, f64::max);
    let (cutoff_hz, reason) = if worst < EXACT_LENGTH_NOISE {
        (
            None,
            format!(
                "no filter: the limb lengths carry no measurable noise (at most {worst:.1e} m, \
                 below {EXACT_LENGTH_NOISE:e} m)"
            ),
        )
    } else {
        let fc = (CUTOFF_OVER_MOTION * top).clamp(signal[0], 0.25 * fs);
        (
            Some(fc),
            format!(
                "cutoff {fc:.3} Hz chosen from the data: the limb lengths' spectrum stands \
                 {SIGNAL_OVER_FLOOR}x above their noise floor (noise std up to {worst:.2e} m) \
                 up to {top:.3} Hz; the cutoff is {CUTOFF_OVER_MOTION}x that"
            ),
        )
    };
    SpectralFindings {
        cutoff_hz,
        reason,
        limb_length_noise,
        force_noise,
        motion_top_hz: top,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn the_floor_gives_the_noise_and_the_motion_sets_the_cutoff() {
        let fs = 1000.0;
        let n = 20_000;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut noise = || -> f64 { StandardNormal.sample(&mut rng) };
        let sigma = 1e-5;
        // Harmonics up to 3 Hz of a few mm.
        let q: Vec<Vector4<f64>> = (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                let m: f64 = (1..=6)
                    .map(|h| 0.002 * (std::f64::consts::TAU * 0.5 * h as f64 * t).sin())
                    .sum();
                Vector4::from_fn(|_, _| 0.3 + m + sigma * noise())
            })
            .collect();
        let tau: Vec<Vector4<f64>> = (0..n)
            .map(|_| Vector4::from_fn(|_, _| 0.2 * noise()))
            .collect();
        let s = analyse(&q, &tau, fs);
        for i in 0..4 {
            assert!((s.limb_length_noise[i] / sigma - 1.0).abs() < 0.1, "{s:?}");
            assert!((s.force_noise[i] / 0.2 - 1.0).abs() < 0.1, "{s:?}");
        }
        assert!(s.motion_top_hz >= 3.0 && s.motion_top_hz < 4.5, "{s:?}");
        let fc = s.cutoff_hz.unwrap();
        assert!(fc >= 6.0 && fc < 9.0, "{s:?}");
        // Exact data: no filter.
        let exact: Vec<Vector4<f64>> = (0..n)
            .map(|k| Vector4::repeat(0.3 + 0.002 * (k as f64 / fs).sin()))
            .collect();
        assert_eq!(analyse(&exact, &tau, fs).cutoff_hz, None);
    }
}
