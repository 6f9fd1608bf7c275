//! Whether the data show a group of the online parameters away from the prior (docs/online.md,
//! The guard): the Mahalanobis distance of the determined parameters' estimate from the prior,
//! in the estimate's covariance, against the chi-square quantiles of as many degrees of
//! freedom. The controller keeps the robot file's values until then, so that a model the data
//! agree with is not traded for the estimate's noise, and returns to them when the data agree
//! again (after a place). Allocation-free: fixed-size matrices, the rest padded by identity.

use std::ops::Range;

use nalgebra::{SMatrix, SVector};

use super::parameter_filter::{OnlineMatrix, OnlineVector, N_ONLINE};

/// The groups tested: the platform's mass and first moment, and the limb friction (the
/// platform's inertia is never handed on).
pub const GROUPS: [Range<usize>; 2] = [0..4, 10..N_ONLINE];
const MAX_DOF: usize = 8;
/// Chi-square quantiles for 1..=8 degrees of freedom: 0.999, beyond which a group leaves the
/// prior, and 0.9, below which it returns (the gap keeps it from flickering).
const LEAVE: [f64; MAX_DOF] = [10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12];
const RETURN: [f64; MAX_DOF] = [2.71, 4.61, 6.25, 7.78, 9.24, 10.64, 12.02, 13.36];

#[derive(Debug, Clone, Copy, Default)]
pub struct Significance {
    moved: [bool; 2],
}

impl Significance {
    /// This period's verdict per group, from the raw estimate, the prior, the covariance and
    /// which parameters are determined; a group with none determined stays at the prior.
    pub fn update(
        &mut self,
        raw: &OnlineVector,
        prior: &OnlineVector,
        cov: &OnlineMatrix,
        determined: &[bool; N_ONLINE],
    ) -> [bool; 2] {
        for (g, range) in GROUPS.iter().enumerate() {
            let idx = || range.clone().filter(|&j| determined[j]);
            let dof = idx().count();
            if dof == 0 {
                self.moved[g] = false;
                continue;
            }
            let mut p = SMatrix::<f64, MAX_DOF, MAX_DOF>::identity();
            let mut d = SVector::<f64, MAX_DOF>::zeros();
            for (a, j) in idx().enumerate() {
                d[a] = raw[j] - prior[j];
                for (b, k) in idx().enumerate() {
                    p[(a, b)] = cov[(j, k)];
                }
            }
            // A covariance that has lost definiteness keeps the last verdict.
            if let Some(chol) = p.cholesky() {
                let d2 = d.dot(&chol.solve(&d));
                let bound = if self.moved[g] { RETURN } else { LEAVE };
                self.moved[g] = d2 > bound[dof - 1];
            }
        }
        self.moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_group_leaves_the_prior_beyond_the_0999_quantile_and_returns_below_the_09() {
        let mut s = Significance::default();
        let prior = OnlineVector::zeros();
        let cov = OnlineMatrix::identity() * 0.01; // std 0.1
        let mut determined = [false; N_ONLINE];
        determined[0] = true; // one degree of freedom in the platform's group
        let mut raw = prior;
        let verdict = |s: &mut Significance, v: f64| {
            let mut r = raw;
            r[0] = v;
            s.update(&r, &prior, &cov, &determined)[0]
        };
        assert!(!verdict(&mut s, 0.3), "3 std: d2 = 9 < 10.83");
        assert!(verdict(&mut s, 0.34), "3.4 std: d2 = 11.6");
        assert!(verdict(&mut s, 0.2), "2 std: d2 = 4 > 2.71, stays moved");
        assert!(!verdict(&mut s, 0.15), "1.5 std: d2 = 2.25 < 2.71, back");
        // The friction group, nothing determined: at the prior whatever the estimate.
        raw[12] = 100.0;
        assert!(!s.update(&raw, &prior, &cov, &determined)[1]);
        determined[12] = true;
        assert!(s.update(&raw, &prior, &cov, &determined)[1]);
    }
}
