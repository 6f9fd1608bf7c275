//! The fit's weights from the noise as it reaches the forces (docs/identification.md, Noise in
//! the regressor). Limb-length noise, low-passed and differentiated twice, enters the regressor
//! through the accelerations: linearised, the model's force error is M_q dq_dd with
//! M_q = J^-T M J^-1 the limb-space mass matrix (x_dd = J^-1 q_dd to first order). Near the yaw
//! singularity M_q is large, so those samples say little about the parameters and get little
//! weight. Each sample's force covariance is diag(s_i^2) + M_q diag(g sigma_q,i^2) M_q^T, with
//! s_i the force noise and model error per actuator and g the variance gain of the filter and the
//! second difference.

use nalgebra::{Matrix4, Vector4};

use crate::robot::dynamics::update_dynamics;
use crate::robot::kinematics::update_kinematics;
use crate::robot::{ModelData, RobotModel};

/// Variance gain of white noise through the forward-backward Butterworth at `fc` (none when
/// `None`) and then the central second difference (`second`) or the central first difference,
/// at sampling rate `fs`: (1 / pi) int_0^pi |H(w)|^4 |D(w)|^2 dw, numerically.
pub fn difference_gain(fc: Option<f64>, fs: f64, second: bool) -> f64 {
    let dt = 1.0 / fs;
    let steps = 4096;
    let h2 = |w: f64| -> f64 {
        let Some(fc) = fc else { return 1.0 };
        // The bilinear biquad of `butterworth2_lowpass`, |H(e^jw)|^2.
        let k = (std::f64::consts::PI * fc / fs).tan();
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b = [k * k * norm, 2.0 * k * k * norm, k * k * norm];
        let a = [
            1.0,
            2.0 * (k * k - 1.0) * norm,
            (1.0 - k / q + k * k) * norm,
        ];
        let mag2 = |c: &[f64; 3]| {
            let re = c[0] + c[1] * w.cos() + c[2] * (2.0 * w).cos();
            let im = -c[1] * w.sin() - c[2] * (2.0 * w).sin();
            re * re + im * im
        };
        mag2(&b) / mag2(&a)
    };
    let mut sum = 0.0;
    for s in 0..steps {
        let w = std::f64::consts::PI * (s as f64 + 0.5) / steps as f64;
        let d = if second {
            (2.0 - 2.0 * w.cos()) / (dt * dt)
        } else {
            w.sin() / dt
        };
        let h = h2(w);
        sum += h * h * d * d;
    }
    sum / steps as f64
}

/// The noise that reaches each sample's forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseModel {
    /// Variance of each limb's acceleration noise (m^2/s^4): sigma_q,i^2 times the gain.
    pub limb_acceleration_var: Vector4<f64>,
    /// Variance of the force noise and model error per actuator (N^2).
    pub force_var: Vector4<f64>,
}

impl NoiseModel {
    pub fn new(limb_length_noise: &[f64; 4], cutoff_hz: Option<f64>, fs: f64) -> Self {
        let g = difference_gain(cutoff_hz, fs, true);
        Self {
            limb_acceleration_var: Vector4::from_fn(|i, _| limb_length_noise[i].powi(2) * g),
            force_var: Vector4::repeat(1.0),
        }
    }

    /// The force covariance at (x, x_dot); `data` is scratch. Allocation-free.
    pub fn covariance(
        &self,
        model: &RobotModel,
        data: &mut ModelData,
        x: &Vector4<f64>,
        xd: &Vector4<f64>,
    ) -> Matrix4<f64> {
        update_kinematics(model, data, x, xd);
        update_dynamics(model, data);
        let mut c = Matrix4::from_diagonal(&self.force_var);
        if let Some(jinv) = data.jac.try_inverse() {
            let mq = jinv.transpose() * data.mass * jinv;
            c += mq * Matrix4::from_diagonal(&self.limb_acceleration_var) * mq.transpose();
        }
        c
    }

    /// The part of [`Self::covariance`] that the limb lengths bring, on the diagonal.
    pub fn propagated_diagonal(
        &self,
        model: &RobotModel,
        data: &mut ModelData,
        x: &Vector4<f64>,
        xd: &Vector4<f64>,
    ) -> Vector4<f64> {
        (self.covariance(model, data, x, xd) - Matrix4::from_diagonal(&self.force_var)).diagonal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gains_match_the_differences_of_white_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let fs = 1000.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let x: Vec<f64> = (0..200_000)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let y = crate::identify::signal::filtfilt(&x, 10.0, fs);
        let dt = 1.0 / fs;
        let dd: Vec<f64> = y
            .windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]) / (dt * dt))
            .collect();
        let var =
            dd[1000..dd.len() - 1000].iter().map(|v| v * v).sum::<f64>() / (dd.len() - 2000) as f64;
        let g = difference_gain(Some(10.0), fs, true);
        assert!((var / g - 1.0).abs() < 0.05, "measured {var}, gain {g}");
        // Unfiltered: the second difference of unit white noise has variance 6 / dt^4.
        let g0 = difference_gain(None, fs, true);
        assert!((g0 * dt.powi(4) / 6.0 - 1.0).abs() < 1e-3, "{g0}");
    }
}
