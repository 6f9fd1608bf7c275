//! Run metrics, accumulated online (no per-step allocation): per-axis tracking-error figures
//! and the run-wide peaks of a run's [`crate::run::outcome::Summary`].

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

/// The error bound of the paper's accuracy claim (Section 4).
pub const SETTLE_BOUND: f64 = 1e-4;
/// Metrics "after convergence" start here (s).
pub const CONVERGED_AFTER: f64 = 1.0;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisMetrics {
    pub rms_error: f64,
    /// max |e| for t >= 1 s; None (JSON null) for a run that ends before 1 s.
    pub max_abs_error_after_1s: Option<f64>,
    pub final_abs_error: f64,
    /// Time after which |e| stays under 1e-4 (None if it never does).
    pub settle_time_1e4: Option<f64>,
    /// Standard deviation of e after 1 s (the error fluctuation); None (JSON null) for a run
    /// that ends before 1 s, as the max.
    pub std_after_1s: Option<f64>,
    pub kp_min: f64,
    pub kp_max: f64,
    pub kd_min: f64,
    pub kd_max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxesMetrics {
    pub z: AxisMetrics,
    pub phi_x: AxisMetrics,
    pub phi_y: AxisMetrics,
    pub phi_z: AxisMetrics,
}

impl AxesMetrics {
    pub fn get(&self, i: usize) -> &AxisMetrics {
        [&self.z, &self.phi_x, &self.phi_y, &self.phi_z][i]
    }
}

/// Online accumulator of the metrics.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    n: usize,
    sum_sq: Vector4<f64>,
    max_after: Vector4<f64>,
    last: Vector4<f64>,
    last_violation: [Option<f64>; 4],
    n_after: usize,
    sum_after: Vector4<f64>,
    sum_sq_after: Vector4<f64>,
    kp_min: Vector4<f64>,
    kp_max: Vector4<f64>,
    kd_min: Vector4<f64>,
    kd_max: Vector4<f64>,
    max_tau: f64,
    max_cond: f64,
    max_closure: f64,
    t_last: f64,
    dt: f64,
}

impl MetricsAccumulator {
    pub fn new(dt: f64) -> Self {
        let inf = Vector4::repeat(f64::INFINITY);
        Self {
            n: 0,
            sum_sq: Vector4::zeros(),
            max_after: Vector4::zeros(),
            last: Vector4::zeros(),
            last_violation: [None; 4],
            n_after: 0,
            sum_after: Vector4::zeros(),
            sum_sq_after: Vector4::zeros(),
            kp_min: inf,
            kp_max: -inf,
            kd_min: inf,
            kd_max: -inf,
            max_tau: 0.0,
            max_cond: 0.0,
            max_closure: 0.0,
            t_last: 0.0,
            dt,
        }
    }

    /// One sample of the tracking error at time t.
    pub fn error(&mut self, t: f64, e: &Vector4<f64>) {
        self.n += 1;
        self.sum_sq += e.component_mul(e);
        self.last = *e;
        self.t_last = t;
        for i in 0..4 {
            if e[i].abs() >= SETTLE_BOUND || !e[i].is_finite() {
                self.last_violation[i] = Some(t);
            }
        }
        if t >= CONVERGED_AFTER - 1e-12 {
            self.n_after += 1;
            self.sum_after += e;
            self.sum_sq_after += e.component_mul(e);
            self.max_after = self.max_after.sup(&e.abs());
        }
    }

    /// The control output of one period.
    pub fn control(&mut self, tau: &Vector4<f64>, kp: &Vector4<f64>, kd: &Vector4<f64>, cond: f64) {
        self.max_tau = self.max_tau.max(tau.amax());
        self.max_cond = self.max_cond.max(cond);
        self.kp_min = self.kp_min.inf(kp);
        self.kp_max = self.kp_max.sup(kp);
        self.kd_min = self.kd_min.inf(kd);
        self.kd_max = self.kd_max.sup(kd);
    }

    pub fn closure(&mut self, err: f64) {
        self.max_closure = self.max_closure.max(err);
    }

    /// The per-axis figures so far.
    pub fn axes(&self) -> AxesMetrics {
        let axis = |i: usize| {
            let n = self.n.max(1) as f64;
            let na = self.n_after.max(1) as f64;
            let mean_a = self.sum_after[i] / na;
            let settle = match self.last_violation[i] {
                None => Some(0.0),
                Some(t) if t < self.t_last - 0.5 * self.dt => Some(t + self.dt),
                Some(_) => None,
            };
            let fin = |v: f64| if v.is_finite() { v } else { f64::NAN };
            AxisMetrics {
                rms_error: (self.sum_sq[i] / n).sqrt(),
                max_abs_error_after_1s: (self.n_after > 0).then_some(self.max_after[i]),
                final_abs_error: self.last[i].abs(),
                settle_time_1e4: settle,
                std_after_1s: (self.n_after > 0).then(|| {
                    (self.sum_sq_after[i] / na - mean_a * mean_a)
                        .max(0.0)
                        .sqrt()
                }),
                kp_min: fin(self.kp_min[i]),
                kp_max: fin(self.kp_max[i]),
                kd_min: fin(self.kd_min[i]),
                kd_max: fin(self.kd_max[i]),
            }
        };
        AxesMetrics {
            z: axis(0),
            phi_x: axis(1),
            phi_y: axis(2),
            phi_z: axis(3),
        }
    }

    pub fn max_abs_tau(&self) -> f64 {
        self.max_tau
    }
    pub fn max_jacobian_condition(&self) -> f64 {
        self.max_cond
    }
    pub fn max_loop_closure_error(&self) -> f64 {
        self.max_closure
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settle_time_is_the_last_violation_plus_one_period() {
        let dt = 0.5;
        let mut m = MetricsAccumulator::new(dt);
        for (k, e) in [1e-3, 5e-4, 2e-4, 5e-5, 1e-5, 1e-5].iter().enumerate() {
            m.error(k as f64 * dt, &Vector4::repeat(*e));
        }
        let a = m.axes();
        assert_eq!(a.z.settle_time_1e4, Some(1.5));
        assert!((a.z.final_abs_error - 1e-5).abs() < 1e-20);
        // An error that ends above the bound never settles.
        m.error(3.0, &Vector4::repeat(2e-4));
        assert_eq!(m.axes().phi_z.settle_time_1e4, None);
    }

    #[test]
    fn figures_after_1s_are_null_for_a_run_that_ends_before() {
        let mut m = MetricsAccumulator::new(1e-3);
        for k in 0..500 {
            m.error(k as f64 * 1e-3, &Vector4::repeat(1e-3 * k as f64));
        }
        let a = m.axes();
        assert_eq!(a.z.max_abs_error_after_1s, None);
        assert_eq!(a.z.std_after_1s, None);
        m.error(1.0, &Vector4::repeat(2.0));
        m.error(1.001, &Vector4::repeat(4.0));
        assert_eq!(m.axes().z.std_after_1s, Some(1.0));
    }
}
