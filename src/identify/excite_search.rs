//! The optimiser of the excitation design: a (1+1) evolution strategy with the 1/5th success
//! rule (Rechenberg; Beyer and Schwefel 2002, Sec. 3.2), on a score that ranks
//! (constraint violation, cost) lexicographically, so any feasible point beats every infeasible
//! one and infeasible points are pulled towards feasibility.
//!
//! Why not the GA of `control::ga`: that one tunes two genes per axis against the error
//! equation with fixed-size per-axis populations; the excitation has 8 H coupled coefficients
//! and an expensive cost (a QR of the stacked regressor per evaluation), where one sample per
//! evaluation and a self-adapted step use the budget better. Every draw comes from one ChaCha8
//! stream: the result depends on the seed only.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A point's score: (violation, cost); 0 violation is feasible. Lower is better.
pub type Score = (f64, f64);

/// Whether `a` is at least as good as `b` (NaN is worst).
pub fn no_worse(a: Score, b: Score) -> bool {
    let key = |s: Score| (nan_last(s.0), nan_last(s.1));
    let (ka, kb) = (key(a), key(b));
    ka.0 < kb.0 || (ka.0 == kb.0 && ka.1 <= kb.1)
}

fn nan_last(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

/// What a search ends with.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    pub best: Vec<f64>,
    pub score: Score,
    pub evaluations: usize,
    /// The step size at the end (relative to the parameters' scale).
    pub sigma: f64,
}

/// Minimises `score` from `start` with initial step `sigma` over `evaluations` evaluations
/// (the start's included), drawing from `seed`.
pub fn minimise(
    start: Vec<f64>,
    sigma: f64,
    evaluations: usize,
    seed: u64,
    mut score: impl FnMut(&[f64]) -> Score,
) -> SearchResult {
    let n = start.len().max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Success: sigma grows by e^(0.8/d); failure: shrinks by e^(-0.2/d); stationary at a
    // success rate of 1/5. d damps the adaptation in n dimensions.
    let d = 1.0 + (n as f64).sqrt();
    let (up, down) = ((0.8 / d).exp(), (-0.2 / d).exp());
    let mut best = start;
    let mut best_score = score(&best);
    let mut trial = best.clone();
    let mut sigma = sigma;
    for _ in 1..evaluations {
        for (t, b) in trial.iter_mut().zip(&best) {
            let z: f64 = StandardNormal.sample(&mut rng);
            *t = b + sigma * z;
        }
        let s = score(&trial);
        if no_worse(s, best_score) {
            std::mem::swap(&mut best, &mut trial);
            best_score = s;
            sigma *= up;
        } else {
            sigma *= down;
        }
    }
    SearchResult {
        best,
        score: best_score,
        evaluations: evaluations.max(1),
        sigma,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_unconstrained_and_reaches_a_bound_and_repeats_for_a_seed() {
        let sphere = |x: &[f64]| (0.0, x.iter().map(|v| v * v).sum::<f64>());
        let r = minimise(vec![3.0, -2.0, 1.0, 0.5], 0.5, 3000, 7, sphere);
        assert!(r.score.1 < 1e-8, "{r:?}");
        // Minimise (x0 - 3)^2 + sum x_i^2 subject to x0 <= 1: the optimum is x0 = 1, rest 0,
        // cost 4. Where the bound binds, half of all steps are refused and the step size
        // shrinks before the free coordinates settle (why a design restarts): the bound is
        // reached, the cost comes within 10 % of the optimum.
        let score = |x: &[f64]| {
            let viol = (x[0] - 1.0).max(0.0);
            let cost = (x[0] - 3.0).powi(2) + x[1..].iter().map(|v| v * v).sum::<f64>();
            (viol, cost)
        };
        let r = minimise(vec![-2.0, 1.0, -1.0, 0.5], 0.5, 3000, 7, score);
        assert_eq!(r.score.0, 0.0);
        assert!((r.best[0] - 1.0).abs() < 1e-3, "{:?}", r.best);
        assert!(r.score.1 < 4.4, "{r:?}");
        assert_eq!(minimise(vec![-2.0, 1.0, -1.0, 0.5], 0.5, 3000, 7, score), r);
        assert_ne!(
            minimise(vec![-2.0, 1.0, -1.0, 0.5], 0.5, 3000, 8, score).best,
            r.best
        );
    }

    #[test]
    fn feasibility_ranks_before_cost_and_nan_is_worst() {
        assert!(no_worse((0.0, 1e9), (0.1, 0.0)));
        assert!(!no_worse((0.1, 0.0), (0.0, 1e9)));
        assert!(no_worse((0.0, 1.0), (0.0, f64::NAN)));
        assert!(!no_worse((0.0, f64::NAN), (0.0, 1.0)));
    }
}
