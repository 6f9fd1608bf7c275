//! The least-squares fit of the base parameters (docs/identification.md, Estimation): the base
//! regressor stacked over the samples, ordinary least squares, the per-actuator noise from its
//! residual, weighted least squares with those weights, and the covariance of the estimate.
//!
//! Every solve is a Householder QR of the column-scaled (unit-norm columns) matrix, never the
//! normal equations, so the conditioning is that of the data and not its square.

use nalgebra::{DMatrix, DVector, Vector4};

use super::base::BaseParameters;
use super::measured::{MeasuredError, Samples};
use super::regressor::{regressor, RegressorBlock, Theta, COULOMB};
use super::signal::filtfilt;
use crate::robot::kinematics::limb_lengths_and_rates;
use crate::robot::{ModelData, RobotModel};

/// The base regressor of a run is refused above this condition number (of the unit-column
/// matrix): beyond it the run does not tell the base parameters apart.
pub const MAX_CONDITION: f64 = 1e8;

/// Noise bandwidth of the zero-phase filter relative to its cutoff: the integral of
/// 1 / (1 + u^4)^2 over u >= 0, 3 pi / (8 sqrt 2).
pub const NOISE_BANDWIDTH: f64 = 0.833;

/// The stacked system: rows 4 k + i are limb i at sample k.
pub struct Stacked {
    /// The full regressor (all [`super::regressor::PARAM_NAMES`] columns).
    pub w: DMatrix<f64>,
    pub tau: DVector<f64>,
    /// The covariance factor of low-passed residuals: fs / (2 B) with B = 0.833 fc the noise
    /// bandwidth of the forward-backward filter (1 without filtering): a residual low-passed
    /// at fc has about 2 B independent values per second, not fs.
    pub cov_scale: f64,
}

/// Stacks Y over the samples; a singular pose is refused with its time.
///
/// When the samples were low-passed, the Coulomb columns are built from the sharper rates
/// (`Samples::xd_sharp`) and low-passed like the forces: the forces were filtered after the
/// friction's near-step at each reversal, so the column must be too, and the step must sit at
/// the true reversal (the smoothed rate's zero moves where the acceleration jumps). The other
/// columns are smooth in the filtered states, or linear in them: there filtering commutes.
pub fn stack(
    model: &RobotModel,
    samples: &Samples,
    coulomb_velocity: f64,
    source: &str,
) -> Result<Stacked, MeasuredError> {
    let n = samples.len();
    let mut w = DMatrix::zeros(4 * n, super::regressor::N_PARAMS);
    let mut tau = DVector::zeros(4 * n);
    let mut data = ModelData::new();
    let mut y = RegressorBlock::zeros();
    for k in 0..n {
        regressor(
            model,
            &mut data,
            &samples.x[k],
            &samples.xd[k],
            &samples.xdd[k],
            coulomb_velocity,
            &mut y,
        )
        .map_err(|e| MeasuredError::new(source, format!("t = {} s: {e}", samples.t[k])))?;
        w.view_mut((4 * k, 0), (4, y.ncols())).copy_from(&y);
        tau.rows_mut(4 * k, 4).copy_from(&samples.tau[k]);
    }
    if let Some(fc) = samples.cutoff_hz {
        let sharp: Vec<Vector4<f64>> = (0..n)
            .map(|k| limb_lengths_and_rates(model, &samples.x[k], &samples.xd_sharp[k]).1)
            .collect();
        for i in 0..4 {
            let col: Vec<f64> = sharp
                .iter()
                .map(|qd| (qd[i] / coulomb_velocity).tanh())
                .collect();
            for (k, v) in filtfilt(&col, fc, 1.0 / samples.dt).into_iter().enumerate() {
                w[(4 * k + i, COULOMB + i)] = v;
            }
        }
    }
    let cov_scale = samples.cutoff_hz.map_or(1.0, |fc| {
        (0.5 / (NOISE_BANDWIDTH * fc * samples.dt)).max(1.0)
    });
    Ok(Stacked { w, tau, cov_scale })
}

/// The base columns of a full stacked regressor.
pub fn base_columns(w: &DMatrix<f64>, base: &BaseParameters) -> DMatrix<f64> {
    w.select_columns(base.independent.iter())
}

/// A weighted least-squares solution and its covariance.
#[derive(Debug, Clone)]
pub struct LsSolution {
    pub x: DVector<f64>,
    /// (A^T A)^-1 s^2 with s^2 = |r|^2 / (rows - cols): the covariance under the weights given.
    pub cov: DMatrix<f64>,
    /// max(pivot) / min(pivot) of R is refused above [`MAX_CONDITION`]; this is cond(A_scaled).
    pub condition: f64,
}

/// min |A x - b| by QR on unit-norm columns. `None` when A is rank-deficient or its scaled
/// condition exceeds [`MAX_CONDITION`].
pub fn least_squares(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<LsSolution> {
    let (n, p) = a.shape();
    if n <= p {
        return None;
    }
    let d: Vec<f64> = a.column_iter().map(|c| c.norm()).collect();
    if d.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
        return None;
    }
    let mut s = a.clone();
    for (j, dj) in d.iter().enumerate() {
        s.column_mut(j).scale_mut(1.0 / dj);
    }
    let qr = s.qr();
    let r = qr.r();
    let sv = r.singular_values();
    let condition = sv.max() / sv.min();
    if !(condition.is_finite() && condition <= MAX_CONDITION) {
        return None;
    }
    let mut qtb = b.clone();
    qr.q_tr_mul(&mut qtb);
    let top = qtb.rows(0, p).into_owned();
    let xs = r.solve_upper_triangular(&top)?;
    let resid2: f64 = qtb.rows(p, n - p).norm_squared();
    let s2 = resid2 / (n - p) as f64;
    let rinv = r.solve_upper_triangular(&DMatrix::identity(p, p))?;
    let cov_s = &rinv * rinv.transpose() * s2;
    let x = DVector::from_fn(p, |j, _| xs[j] / d[j]);
    let cov = DMatrix::from_fn(p, p, |i, j| cov_s[(i, j)] / (d[i] * d[j]));
    Some(LsSolution { x, cov, condition })
}

/// The identified base parameters of one run.
#[derive(Debug, Clone)]
pub struct Fit {
    pub base: BaseParameters,
    /// Base parameters (WLS) and their covariance.
    pub beta: DVector<f64>,
    pub cov: DMatrix<f64>,
    /// Noise standard deviation per actuator (N), from the OLS residual.
    pub noise_std: [f64; 4],
    /// Condition number of the unit-column base regressor of the run.
    pub condition: f64,
    /// RMS force residual / RMS force of the WLS fit on this run.
    pub rms_rel_residual: f64,
    pub samples: usize,
}

/// OLS, the per-actuator noise from its residual, then WLS (docs/identification.md).
pub fn fit(stacked: &Stacked, base: &BaseParameters, source: &str) -> Result<Fit, MeasuredError> {
    let wb = base_columns(&stacked.w, base);
    let y = &stacked.tau;
    let refuse = || {
        MeasuredError::new(
            source,
            format!(
                "the run does not excite the {} base parameters: its base regressor is rank-deficient \
                 or its condition number exceeds {MAX_CONDITION:e}; record a richer motion \
                 (docs/identification.md, Inputs)",
                base.independent.len()
            ),
        )
    };
    let ols = least_squares(&wb, y).ok_or_else(refuse)?;
    let r = y - &wb * &ols.x;
    let n = y.len() / 4;
    let dof = (n as f64 - base.independent.len() as f64 / 4.0).max(1.0);
    // Noise per actuator; floored so that noise-free data still weighs every limb.
    let rms_tau = (y.norm_squared() / y.len() as f64).sqrt();
    let noise_std: [f64; 4] = std::array::from_fn(|i| {
        let s2: f64 = (0..n).map(|k| r[4 * k + i].powi(2)).sum::<f64>() / dof;
        s2.sqrt().max(1e-9 * rms_tau.max(1e-300))
    });
    let mut ww = wb.clone();
    let mut yw = y.clone();
    for k in 0..n {
        for i in 0..4 {
            let s = 1.0 / noise_std[i];
            ww.row_mut(4 * k + i).scale_mut(s);
            yw[4 * k + i] *= s;
        }
    }
    let wls = least_squares(&ww, &yw).ok_or_else(refuse)?;
    let r = y - &wb * &wls.x;
    let rms_rel_residual = (r.norm_squared() / y.norm_squared().max(1e-300)).sqrt();
    Ok(Fit {
        base: base.clone(),
        beta: wls.x,
        cov: wls.cov * stacked.cov_scale,
        noise_std,
        condition: ols.condition,
        rms_rel_residual,
        samples: n,
    })
}

/// Forces predicted along the samples by the full parameter vector `theta`.
pub fn predict(stacked: &Stacked, theta: &Theta) -> Vec<Vector4<f64>> {
    let t = DVector::from_column_slice(theta.as_slice());
    let v = &stacked.w * t;
    (0..v.len() / 4)
        .map(|k| Vector4::new(v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]))
        .collect()
}

/// RMS force residual / RMS force of a prediction.
pub fn rms_rel_residual(measured: &[Vector4<f64>], predicted: &[Vector4<f64>]) -> f64 {
    let (mut r2, mut t2) = (0.0, 0.0);
    for (m, p) in measured.iter().zip(predicted) {
        r2 += (m - p).norm_squared();
        t2 += m.norm_squared();
    }
    (r2 / t2.max(1e-300)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn least_squares_recovers_a_line_with_the_textbook_covariance() {
        // y = 2 + 3 t + noise (std 0.1): cov = s^2 (A^T A)^-1, compared with the closed form.
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let n = 500;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / n as f64).collect();
        let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { t[i] * 1e3 });
        let b = DVector::from_fn(n, |i, _| {
            2.0 + 3.0 * t[i] + {
                let z: f64 = StandardNormal.sample(&mut rng);
                0.1 * z
            }
        });
        let s = least_squares(&a, &b).unwrap();
        assert!((s.x[0] - 2.0).abs() < 0.05 && (s.x[1] * 1e3 - 3.0).abs() < 0.1);
        let r = &b - &a * &s.x;
        let s2 = r.norm_squared() / (n - 2) as f64;
        let cov = (a.transpose() * &a).try_inverse().unwrap() * s2;
        assert!(((s.cov[(1, 1)] - cov[(1, 1)]) / cov[(1, 1)]).abs() < 1e-8);
        assert!(((s.cov[(0, 1)] - cov[(0, 1)]) / cov[(0, 1)]).abs() < 1e-8);
        // A rank-deficient system is refused.
        let bad = DMatrix::from_fn(n, 2, |i, _| t[i] + rng.random_range(0.0..1e-30));
        assert!(least_squares(&bad, &b).is_none());
    }
}
