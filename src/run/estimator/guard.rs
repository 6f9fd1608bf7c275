//! What the controller is handed (docs/online.md, The guard): nothing until the estimator has
//! seen enough excitation (the mass known to `start_fraction` of its prior), then the target
//! ([`super::online`] makes it: the well-determined parameters of the consistent estimate)
//! approached at a bounded rate, and the last handed-on set whenever an update fails. The step towards the estimate is scaled as a whole, so each handed-on set is
//! a convex combination of consistent sets, and consistent itself (the constraints, a positive
//! definite pseudo-inertia, friction >= 0 and a bounded centre of mass, are convex).

use super::parameter_filter::OnlineVector;

#[derive(Debug, Clone)]
pub struct Guard {
    /// The set handed on (the prior until the start).
    pub handed: OnlineVector,
    /// Largest change per period of each parameter.
    step_limit: OnlineVector,
    /// When the controller first took the estimate (s).
    pub started_at: Option<f64>,
    /// Until this time (s) the rate limit is lifted: a detected change is real, and a model
    /// left on the old payload is what endangers the loop (docs/online.md, Changes).
    pub unlimited_until: f64,
}

impl Guard {
    /// `prior` must be consistent; `max_rate` is in prior standard deviations per second.
    pub fn new(prior: OnlineVector, prior_std: &OnlineVector, max_rate: f64, dt: f64) -> Self {
        Self {
            handed: prior,
            step_limit: prior_std * (max_rate * dt),
            started_at: None,
            unlimited_until: f64::NEG_INFINITY,
        }
    }

    /// One period at time `t`: `target` is this period's consistent target (`None`: the
    /// update failed, keep the last set); `ready` whether the excitation suffices. Returns
    /// whether the estimate is handed on (from the first ready period on).
    pub fn step(&mut self, t: f64, target: Option<&OnlineVector>, ready: bool) -> bool {
        if self.started_at.is_none() && ready {
            self.started_at = Some(t);
        }
        if self.started_at.is_none() {
            return false;
        }
        if let Some(c) = target.filter(|c| c.iter().all(|v| v.is_finite())) {
            let delta = c - self.handed;
            let mut scale: f64 = 1.0;
            for j in (0..delta.len()).filter(|_| t >= self.unlimited_until) {
                if delta[j].abs() > self.step_limit[j] {
                    scale = scale.min(self.step_limit[j] / delta[j].abs());
                }
            }
            self.handed += delta * scale;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guard_waits_for_the_covariance_then_moves_at_its_rate_and_falls_back() {
        let prior = OnlineVector::repeat(1.0);
        let std = OnlineVector::repeat(2.0);
        let mut g = Guard::new(prior, &std, 0.5, 1e-3);
        let target = OnlineVector::from_fn(|j, _| if j == 0 { 2.0 } else { 1.5 });
        assert!(!g.step(0.0, Some(&target), false));
        assert_eq!(g.handed, prior);
        assert!(g.step(0.001, Some(&target), true));
        assert_eq!(g.started_at, Some(0.001));
        // 0.5 std/s = 1 per second for parameter 0, the one that has furthest to go; the others
        // move in proportion (the same convex combination).
        assert!((g.handed[0] - 1.001).abs() < 1e-12, "{}", g.handed[0]);
        assert!((g.handed[1] - 1.0005).abs() < 1e-12, "{}", g.handed[1]);
        let before = g.handed;
        assert!(
            g.step(0.002, None, true),
            "a failed update keeps the last set"
        );
        assert_eq!(g.handed, before);
        let mut nan = target;
        nan[3] = f64::NAN;
        g.step(0.003, Some(&nan), true);
        assert_eq!(g.handed, before);
        for k in 0..2000 {
            g.step(0.004 + k as f64 * 1e-3, Some(&target), false);
        }
        assert!(
            (g.handed - target).amax() < 1e-12,
            "started stays started; reached"
        );
    }
}
