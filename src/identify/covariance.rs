//! The covariance of the estimate from the residual as it is (docs/identification.md,
//! Uncertainty): coloured by the filter and by model error, different per actuator. A sandwich
//! H^-1 (S + P) H^-1 around the posterior information H = A^T A + P, with S the long-run
//! variance of the weighted scores g_k = Y_k^T Sigma_k^-1 r_k estimated by batch means
//! (non-overlapping blocks of consecutive samples, adjacent blocks with Bartlett weight 1/2) and
//! P the prior's precision. The block length is the one, among doublings, that gives the
//! largest variance: correlation a block is too short to see makes S too small, never too
//! large, so the largest is the honest one. With white residuals and the right weights S = A^T A,
//! and the sandwich is H^-1 (S + P) H^-1 = H^-1.

use nalgebra::{DMatrix, DVector};

/// Fewest blocks per estimated parameter a block length must leave.
pub const MIN_BLOCKS_PER_PARAMETER: usize = 3;

/// The sandwich covariance and the block length (samples) it used.
pub fn sandwich(
    scores: &DMatrix<f64>,
    h_inv: &DMatrix<f64>,
    prior_precision: &DVector<f64>,
) -> (DMatrix<f64>, usize) {
    let (n, p) = scores.shape();
    let mut best: Option<(f64, DMatrix<f64>, usize)> = None;
    let mut block = 1usize;
    // Block sums at the current length, halved in number at each doubling.
    let mut sums: Vec<DVector<f64>> = (0..n).map(|k| scores.row(k).transpose()).collect();
    loop {
        let m = sums.len();
        let mut s = DMatrix::zeros(p, p);
        for (b, g) in sums.iter().enumerate() {
            s += g * g.transpose();
            if b + 1 < m {
                let cross = g * sums[b + 1].transpose();
                s += (&cross + cross.transpose()) * 0.5;
            }
        }
        let mut mid = s;
        for j in 0..p {
            mid[(j, j)] += prior_precision[j];
        }
        let cov = h_inv * mid * h_inv;
        // The geometric mean of the variances: one number that grows with every one of them.
        let score: f64 =
            (0..p).map(|j| cov[(j, j)].max(1e-300).ln()).sum::<f64>() / p.max(1) as f64;
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, cov, block));
        }
        if m / 2 < MIN_BLOCKS_PER_PARAMETER * p || m < 4 {
            break;
        }
        sums = sums
            .chunks(2)
            .filter(|c| c.len() == 2)
            .map(|c| &c[0] + &c[1])
            .collect();
        block *= 2;
    }
    let (_, cov, block) = best.expect("at least one block length");
    let sym = (&cov + cov.transpose()) * 0.5;
    (sym, block)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// The mean of an AR(1) series: the sandwich's variance matches the long-run variance,
    /// (1 + a) / (1 - a) times the white one, where the white formula is several times short.
    #[test]
    fn batch_means_see_the_correlation_that_the_white_formula_misses() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let a = 0.9;
        let n = 40_000;
        let mut e = 0.0;
        let x: Vec<f64> = (0..n)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                e = a * e + z * (1.0 - a * a).sqrt();
                e
            })
            .collect();
        // Model y = theta + e, one parameter: A = 1 per row, H = n, score = residual.
        let mean = x.iter().sum::<f64>() / n as f64;
        let scores = DMatrix::from_fn(n, 1, |k, _| x[k] - mean);
        let h_inv = DMatrix::from_element(1, 1, 1.0 / n as f64);
        let (cov, block) = sandwich(&scores, &h_inv, &DVector::zeros(1));
        let expected = (1.0 + a) / (1.0 - a) / n as f64;
        let ratio = cov[(0, 0)] / expected;
        assert!(ratio > 0.75 && ratio < 1.4, "ratio {ratio}, block {block}");
        assert!(block >= 16, "{block}");
    }
}
