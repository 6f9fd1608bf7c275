//! The online estimator's signal path, causal (it sees only the past): a second-order
//! Butterworth low-pass (bilinear, prewarped) on four channels at once, and the rates and
//! accelerations of the filtered limb lengths by central differences one period back. The
//! same low-pass runs on the forces, so that both sides of the regression carry the same delay
//! and the same attenuation (docs/online.md, The causal filter).

use nalgebra::Vector4;

/// A streaming second-order Butterworth low-pass on four channels (Direct Form I). It starts
/// at rest on its first input, so a constant signal passes with no start-up transient.
#[derive(Debug, Clone, Copy)]
pub struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 2],
    x1: Vector4<f64>,
    x2: Vector4<f64>,
    y1: Vector4<f64>,
    y2: Vector4<f64>,
    primed: bool,
}

impl Butterworth2 {
    /// Cutoff `fc` (Hz) at sampling rate `fs` (Hz), fc < fs / 2.
    pub fn new(fc: f64, fs: f64) -> Self {
        let k = (std::f64::consts::PI * fc / fs).tan();
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            x1: Vector4::zeros(),
            x2: Vector4::zeros(),
            y1: Vector4::zeros(),
            y2: Vector4::zeros(),
            primed: false,
        }
    }

    /// The next filtered sample.
    #[inline]
    pub fn push(&mut self, x: &Vector4<f64>) -> Vector4<f64> {
        if !self.primed {
            (self.x1, self.x2, self.y1, self.y2) = (*x, *x, *x, *x);
            self.primed = true;
        }
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let y = x * b0 + self.x1 * b1 + self.x2 * b2 - self.y1 * a1 - self.y2 * a2;
        (self.x2, self.x1, self.y2, self.y1) = (self.x1, *x, self.y1, y);
        y
    }

    /// The group delay at low frequency, in samples: that of the numerator (1, it is
    /// symmetric) less that of the denominator, sum(k a_k) / sum(a_k).
    pub fn group_delay_samples(&self) -> f64 {
        let [a1, a2] = self.a;
        1.0 - (a1 + 2.0 * a2) / (1.0 + a1 + a2)
    }
}

/// The delay (s) of what the estimator regresses behind the measurement: the low-pass's group
/// delay plus the one period of the central differences.
pub fn estimator_delay(cutoff: f64, control_period: f64) -> f64 {
    let f = Butterworth2::new(cutoff, 1.0 / control_period);
    (f.group_delay_samples() + 1.0) * control_period
}

/// Periods the estimator waits before its first update: five time constants of the low-pass's
/// start-up transient (1 / (zeta omega_c), zeta = 1/sqrt(2)). The filters start at rest on the
/// first samples, which is consistent only for a robot at rest; the initial error's kick is not.
pub fn warm_up_periods(cutoff: f64, control_period: f64) -> usize {
    let tau = std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * cutoff);
    (5.0 * tau / control_period).ceil() as usize
}

/// Filtered limb lengths and forces, and the limb rates and accelerations one period back.
#[derive(Debug, Clone, Copy)]
pub struct CausalSignals {
    q_filter: Butterworth2,
    tau_filter: Butterworth2,
    rate_filter: Butterworth2,
    /// Filtered q at k, k-1, k-2 and filtered forces of the periods k-1, k-2.
    q: [Vector4<f64>; 3],
    tau: [Vector4<f64>; 2],
    /// Filtered desired task rates at k and k-1.
    xd_desired: [Vector4<f64>; 2],
    seen: usize,
    warm_up: usize,
    dt: f64,
}

/// One sample of the regression, at the time one period before the newest measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbSample {
    pub q: Vector4<f64>,
    pub qd: Vector4<f64>,
    pub qdd: Vector4<f64>,
    /// The mean force over the two periods around that time: what the second difference of a
    /// zero-order-held motion sees.
    pub tau: Vector4<f64>,
    /// The reference's task rates through the same low-pass: free of the limb lengths' noise,
    /// for the friction columns (docs/online.md, The causal filter).
    pub xd_desired: Vector4<f64>,
}

impl CausalSignals {
    pub fn new(cutoff: f64, dt: f64) -> Self {
        let f = Butterworth2::new(cutoff, 1.0 / dt);
        Self {
            q_filter: f,
            tau_filter: f,
            rate_filter: f,
            q: [Vector4::zeros(); 3],
            tau: [Vector4::zeros(); 2],
            xd_desired: [Vector4::zeros(); 2],
            seen: 0,
            warm_up: warm_up_periods(cutoff, dt).max(3),
            dt,
        }
    }

    /// Takes the limb lengths measured now, the force commanded over the period that just
    /// ended and the reference's task rates now; returns the regression's sample once the
    /// filters' start-up has passed.
    pub fn push(
        &mut self,
        q: &Vector4<f64>,
        last_tau: &Vector4<f64>,
        xd_desired: &Vector4<f64>,
    ) -> Option<LimbSample> {
        let qf = self.q_filter.push(q);
        let tf = self.tau_filter.push(last_tau);
        let rf = self.rate_filter.push(xd_desired);
        self.q = [qf, self.q[0], self.q[1]];
        self.tau = [tf, self.tau[0]];
        self.xd_desired = [rf, self.xd_desired[0]];
        self.seen += 1;
        if self.seen < self.warm_up {
            return None;
        }
        let dt = self.dt;
        Some(LimbSample {
            q: self.q[1],
            qd: (self.q[0] - self.q[2]) / (2.0 * dt),
            qdd: (self.q[0] - self.q[1] * 2.0 + self.q[2]) / (dt * dt),
            tau: (self.tau[0] + self.tau[1]) * 0.5,
            xd_desired: self.xd_desired[1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_low_pass_has_unit_gain_minus_3_db_at_cutoff_and_its_stated_delay() {
        let (fc, fs) = (10.0, 1000.0);
        let mut f = Butterworth2::new(fc, fs);
        f.push(&Vector4::zeros()); // at rest on 0
                                   // Impulse response: its centroid is the group delay at DC, its sum the DC gain.
        let (mut sum, mut moment) = (0.0, 0.0);
        for k in 0..20_000 {
            let y = f.push(&Vector4::repeat(if k == 0 { 1.0 } else { 0.0 }))[0];
            sum += y;
            moment += k as f64 * y;
        }
        assert!((sum - 1.0).abs() < 1e-9, "{sum}");
        let delay = moment / sum;
        let stated = Butterworth2::new(fc, fs).group_delay_samples();
        assert!((delay - stated).abs() < 1e-6, "{delay} vs {stated}");
        // The analog prototype's sqrt(2) / (2 pi fc), to the bilinear warp.
        let analog = std::f64::consts::SQRT_2 / (2.0 * std::f64::consts::PI * fc) * fs;
        assert!((stated / analog - 1.0).abs() < 0.01, "{stated} vs {analog}");
        // Gain at the cutoff: 1/sqrt(2), from a long sine.
        let mut g = Butterworth2::new(fc, fs);
        let mut peak: f64 = 0.0;
        for k in 0..5000 {
            let s = (2.0 * std::f64::consts::PI * fc * k as f64 / fs).sin();
            let y = g.push(&Vector4::repeat(s))[0];
            if k > 3000 {
                peak = peak.max(y.abs());
            }
        }
        assert!(
            (peak - std::f64::consts::FRAC_1_SQRT_2).abs() < 2e-3,
            "{peak}"
        );
    }

    #[test]
    fn rates_and_accelerations_of_a_parabola_are_exact_one_period_back() {
        let dt = 1e-3;
        let mut s = CausalSignals::new(10.0, dt);
        let c = Vector4::new(0.3, 0.25, 0.28, 0.31);
        let tau = Vector4::new(1.0, 2.0, 3.0, 4.0);
        let mut last = None;
        // A constant: the filter is at rest on it, the rates are zero from the start.
        for _ in 0..warm_up_periods(10.0, dt) {
            last = s.push(&c, &tau, &Vector4::zeros());
        }
        let l = last.unwrap();
        assert!((l.q - c).amax() < 1e-12 && l.qd.amax() < 1e-9 && l.qdd.amax() < 1e-6);
        assert!((l.tau - tau).amax() < 1e-12);
        // A parabola through the filter: in steady state the filtered signal is the parabola
        // delayed by the group delay, whose second difference is exact.
        let a = 0.2;
        for k in 0..4000 {
            let t = k as f64 * dt;
            last = s.push(
                &(c + Vector4::repeat(0.5 * a * t * t)),
                &tau,
                &Vector4::zeros(),
            );
        }
        let l = last.unwrap();
        assert!((l.qdd - Vector4::repeat(a)).amax() < 1e-6, "{:?}", l.qdd);
        let t_back = 3999.0 * dt - estimator_delay(10.0, dt);
        assert!(
            (l.qd - Vector4::repeat(a * t_back)).amax() < 1e-6,
            "{:?}",
            l.qd
        );
    }
}
