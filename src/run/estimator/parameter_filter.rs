//! The recursion on the parameters (docs/online.md, The recursion): a Kalman filter on a
//! random-walk parameter model, or recursive least squares with forgetting, on the fixed-size
//! vector of the parameters an online estimate may follow (the platform's ten, the limbs'
//! Coulomb and viscous eight). A parameter not estimated has no variance, so the update leaves
//! it at its prior. Both recursions keep every variance between a floor (it never stops
//! learning) and the prior's (it never winds up on a motion that excites nothing).

use nalgebra::{Matrix4, SMatrix, SVector, Vector4};

use super::settings::EstimatorKind;

/// Parameters of the online estimate: [`crate::robot::regressor::PARAM_NAMES`] 0..10
/// (platform) then the Coulomb and viscous columns.
pub const N_ONLINE: usize = 18;
pub type OnlineVector = SVector<f64, N_ONLINE>;
pub type OnlineMatrix = SMatrix<f64, N_ONLINE, N_ONLINE>;
/// Four forces by the online parameters.
pub type OnlineBlock = SMatrix<f64, 4, N_ONLINE>;

/// The state of the recursion and its constants.
#[derive(Debug, Clone)]
pub struct ParameterFilter {
    pub kind: EstimatorKind,
    pub theta: OnlineVector,
    pub cov: OnlineMatrix,
    /// Per-period process variance (Kalman), the forgetting factor (RLS).
    process: OnlineVector,
    forgetting: f64,
    /// Variance bounds of every parameter (0 for those not estimated).
    floor: OnlineVector,
    ceiling: OnlineVector,
    /// Measurement variance of each force (N^2).
    noise: f64,
    updates: u64,
}

/// A copy of the recursion's state, fixed-size (no allocation).
#[derive(Debug, Clone, Copy)]
pub struct Checkpoint {
    theta: OnlineVector,
    cov: OnlineMatrix,
}

/// Updates between two symmetrisations of the covariance.
const SYMMETRISE_EVERY: u64 = 64;

impl ParameterFilter {
    /// Starts at the prior (`mean`, `std`; std 0 for a parameter not estimated).
    pub fn new(
        kind: EstimatorKind,
        mean: OnlineVector,
        std: OnlineVector,
        process_std: OnlineVector,
        forgetting: f64,
        floor_fraction: f64,
        noise_std: f64,
    ) -> Self {
        let var = std.component_mul(&std);
        Self {
            kind,
            theta: mean,
            cov: OnlineMatrix::from_diagonal(&var),
            process: process_std.component_mul(&process_std),
            forgetting,
            floor: var * (floor_fraction * floor_fraction),
            ceiling: var,
            noise: noise_std * noise_std,
            updates: 0,
        }
    }

    /// One measurement y = Y theta + v; returns the innovation y - Y theta before the update,
    /// or `None` (state unchanged) when its covariance is not positive definite.
    pub fn update(&mut self, y_block: &OnlineBlock, y: &Vector4<f64>) -> Option<Vector4<f64>> {
        let innovation = y - y_block * self.theta;
        let pyt: SMatrix<f64, N_ONLINE, 4> = self.cov * y_block.transpose();
        let s = y_block * pyt + Matrix4::identity() * self.noise;
        let chol = s.cholesky()?;
        let gain: SMatrix<f64, N_ONLINE, 4> = chol.solve(&pyt.transpose()).transpose();
        let step = gain * innovation;
        if !step.iter().all(|v| v.is_finite()) {
            return None;
        }
        self.theta += step;
        self.cov -= gain * pyt.transpose();
        self.propagate();
        Some(innovation)
    }

    /// The covariance between two measurements: the random walk's growth or the forgetting,
    /// then the variance bounds. Scaling a row and column keeps the matrix positive
    /// semi-definite, and so does adding to the diagonal.
    fn propagate(&mut self) {
        match self.kind {
            EstimatorKind::Kalman => {
                for j in 0..N_ONLINE {
                    self.cov[(j, j)] += self.process[j];
                }
            }
            EstimatorKind::Rls => self.cov /= self.forgetting,
        }
        // Rounding leaves the update's symmetry to 1e-16 relative per period: restored now and then.
        self.updates += 1;
        if self.updates % SYMMETRISE_EVERY == 0 {
            self.cov = (self.cov + self.cov.transpose()) * 0.5;
        }
        for j in 0..N_ONLINE {
            let v = self.cov[(j, j)];
            if v > self.ceiling[j] {
                let s = (self.ceiling[j] / v).sqrt();
                self.cov.row_mut(j).scale_mut(s);
                self.cov.column_mut(j).scale_mut(s);
            } else if v < self.floor[j] {
                self.cov[(j, j)] = self.floor[j];
            }
        }
    }

    /// Raises each variance below `var[j]` to it, with that parameter's covariances zeroed, so
    /// that the data that follow a detected change determine it again (docs/online.md,
    /// Changes). Zeroing a row and column and raising a diagonal entry keep the covariance
    /// positive semi-definite; the ceiling still bounds it.
    pub fn reopen(&mut self, var: &OnlineVector) {
        for j in 0..N_ONLINE {
            if var[j] > self.cov[(j, j)] {
                self.cov.row_mut(j).fill(0.0);
                self.cov.column_mut(j).fill(0.0);
                self.cov[(j, j)] = var[j].min(self.ceiling[j]);
            }
        }
    }

    /// The state to return to ([`Self::restore`]).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            theta: self.theta,
            cov: self.cov,
        }
    }

    /// Returns to a checkpoint's estimate and covariance (the counters and constants stay).
    pub fn restore(&mut self, c: &Checkpoint) {
        self.theta = c.theta;
        self.cov = c.cov;
    }

    /// Standard deviation of parameter j.
    pub fn std(&self, j: usize) -> f64 {
        self.cov[(j, j)].max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn filter(kind: EstimatorKind) -> ParameterFilter {
        let mut std = OnlineVector::repeat(2.0);
        std[5] = 0.0; // not estimated
        ParameterFilter::new(
            kind,
            OnlineVector::zeros(),
            std,
            std * 1e-5,
            0.999,
            1e-3,
            0.1,
        )
    }

    #[test]
    fn both_recursions_find_the_parameters_and_leave_the_fixed_one_alone() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let truth = OnlineVector::from_fn(|j, _| if j == 5 { 0.0 } else { 1.0 + j as f64 * 0.1 });
        for kind in [EstimatorKind::Kalman, EstimatorKind::Rls] {
            let mut f = filter(kind);
            for _ in 0..3000 {
                let y_block = OnlineBlock::from_fn(|_, _| rng.random_range(-1.0..1.0));
                let noise = Vector4::from_fn(|_, _| rng.random_range(-0.1..0.1));
                f.update(&y_block, &(y_block * truth + noise)).unwrap();
            }
            assert!(
                (f.theta - truth).amax() < 0.02,
                "{kind:?}: {:?}",
                f.theta - truth
            );
            assert_eq!(f.theta[5], 0.0);
            assert_eq!(f.std(5), 0.0);
            assert!(
                f.std(0) < 0.01 && f.std(0) >= 2e-3,
                "{kind:?}: {}",
                f.std(0)
            );
        }
    }

    #[test]
    fn with_no_excitation_the_covariance_stays_at_most_the_prior_and_positive() {
        for kind in [EstimatorKind::Kalman, EstimatorKind::Rls] {
            let mut f = filter(kind);
            // Excite only parameter 0 for a while, then nothing at all.
            let mut y_block = OnlineBlock::zeros();
            y_block[(0, 0)] = 1.0;
            for _ in 0..2000 {
                f.update(&y_block, &Vector4::new(3.0, 0.0, 0.0, 0.0))
                    .unwrap();
            }
            let learnt = f.std(0);
            assert!(learnt < 0.01, "{learnt}");
            for _ in 0..200_000 {
                f.update(&OnlineBlock::zeros(), &Vector4::zeros()).unwrap();
            }
            for j in 0..N_ONLINE {
                assert!(f.std(j) <= 2.0 + 1e-12, "{kind:?} {j}: {}", f.std(j));
            }
            assert!(f.cov.symmetric_eigenvalues().min() >= -1e-12);
            assert!(
                (f.theta[0] - 3.0).abs() < 0.01,
                "the estimate is kept: {}",
                f.theta[0]
            );
        }
    }

    #[test]
    fn reopening_raises_only_the_smaller_variances_and_keeps_the_covariance_psd() {
        let mut f = filter(EstimatorKind::Kalman);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let y = OnlineBlock::from_fn(|_, _| rng.random_range(-1.0..1.0));
            f.update(&y, &Vector4::zeros());
        }
        let before = f.cov;
        let var = OnlineVector::from_fn(|j, _| if j < 3 { 1.0 } else { 1e-12 });
        f.reopen(&var);
        let reopened = |j: usize| j < 3 && before[(j, j)] < 1.0;
        assert!((0..3).all(reopened), "the test's variances are all below 1");
        for j in 0..N_ONLINE {
            for k in 0..N_ONLINE {
                let want = match (reopened(j), reopened(k)) {
                    (true, true) if j == k => 1.0,
                    (false, false) => before[(j, k)],
                    _ => 0.0,
                };
                assert_eq!(f.cov[(j, k)], want, "({j}, {k})");
            }
        }
        assert!(f.cov.symmetric_eigenvalues().min() >= -1e-12);
    }
}
