//! A finite Fourier series per axis (Swevers et al.'s excitation trajectory), windowed so that
//! it starts and ends at rest (docs/excitation.md):
//!
//! g_i(t) = sum_l (a_il / (w l)) sin(w l t) - (b_il / (w l)) cos(w l t),  l = 1..H,
//! x_i(t) = x_i0 + W(t) g_i(t),
//!
//! with w = 2 pi f the base frequency and W a window that rises from 0 to 1 over the first
//! `ramp` seconds and falls back over the last, each ramp the septic shape of
//! [`super::septic_shape`]. W, W', W'' vanish at both ends, so x = x_0 (the centre pose) with
//! zero velocity and acceleration there whatever the coefficients: a run starts with only its
//! stated initial error, and any coefficients an optimiser proposes are admissible. Between the
//! ramps the reference is the pure series. Constant (the centre) outside [0, duration].

use nalgebra::Vector4;

use super::reference::Reference;
use super::septic::septic_shape;

/// Most harmonics a series may have: the arrays are fixed-size so evaluation never allocates.
pub const MAX_HARMONICS: usize = 10;

/// A windowed Fourier series of every axis, in SI units (m, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fourier {
    /// x_0: the pose at both ends and the series' mean [z (m), phi (rad)].
    pub centre: Vector4<f64>,
    /// Base angular frequency w (rad/s).
    pub omega: f64,
    /// Harmonics H used (1..=[`MAX_HARMONICS`]); entries past H are ignored.
    pub harmonics: usize,
    /// a_il, b_il per axis i and harmonic l (m/s, rad/s: velocity amplitudes).
    pub a: [[f64; MAX_HARMONICS]; 4],
    pub b: [[f64; MAX_HARMONICS]; 4],
    /// Length of the move (s).
    pub duration: f64,
    /// Length of each of the two window ramps (s), at most half the duration.
    pub ramp: f64,
}

impl Fourier {
    /// A series with all coefficients zero (the robot rests at `centre`).
    pub fn at_rest(
        centre: Vector4<f64>,
        base_frequency: f64,
        harmonics: usize,
        duration: f64,
        ramp: f64,
    ) -> Self {
        Self {
            centre,
            omega: std::f64::consts::TAU * base_frequency,
            harmonics: harmonics.clamp(1, MAX_HARMONICS),
            a: [[0.0; MAX_HARMONICS]; 4],
            b: [[0.0; MAX_HARMONICS]; 4],
            duration,
            ramp,
        }
    }

    /// Base frequency f = w / (2 pi) (Hz).
    pub fn base_frequency(&self) -> f64 {
        self.omega / std::f64::consts::TAU
    }

    /// The series g and its first two time derivatives, per axis.
    fn series(&self, t: f64) -> [Vector4<f64>; 3] {
        let (s1, c1) = (self.omega * t).sin_cos();
        // sin(l w t), cos(l w t) by the angle-addition recurrence: one sin_cos per evaluation.
        let (mut s, mut c) = (s1, c1);
        let mut out = [Vector4::zeros(); 3];
        for l in 0..self.harmonics {
            let wl = self.omega * (l + 1) as f64;
            for i in 0..4 {
                let (a, b) = (self.a[i][l], self.b[i][l]);
                out[0][i] += (a * s - b * c) / wl;
                out[1][i] += a * c + b * s;
                out[2][i] += wl * (b * c - a * s);
            }
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        out
    }

    /// The window W and its first two time derivatives.
    fn window(&self, t: f64) -> [f64; 3] {
        let r = self.ramp;
        if t < r {
            let [w, wd, wdd, _] = septic_shape(t / r);
            [w, wd / r, wdd / (r * r)]
        } else if t > self.duration - r {
            let [w, wd, wdd, _] = septic_shape((self.duration - t) / r);
            [w, -wd / r, wdd / (r * r)]
        } else {
            [1.0, 0.0, 0.0]
        }
    }

    pub fn eval(&self, t: f64) -> Reference {
        if !(t > 0.0 && t < self.duration) {
            return Reference {
                x: self.centre,
                ..Default::default()
            };
        }
        let [g, gd, gdd] = self.series(t);
        let [w, wd, wdd] = self.window(t);
        Reference {
            x: self.centre + g * w,
            xd: g * wd + gd * w,
            xdd: g * wdd + gd * (2.0 * wd) + gdd * w,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Fourier {
        let mut f = Fourier::at_rest(Vector4::new(0.318, 0.01, -0.02, 0.05), 0.2, 3, 12.0, 1.5);
        for i in 0..4 {
            for l in 0..3 {
                let k = (4 * l + i) as f64;
                f.a[i][l] = 0.01 * (k * 0.7).sin();
                f.b[i][l] = 0.01 * (k * 1.3).cos();
            }
        }
        f
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let f = sample();
        let h = 1e-5;
        // Inside the ramps, between them, and across a ramp's end.
        for &t in &[0.4, 1.2, 1.5, 3.3, 7.0, 10.6, 11.8] {
            let (r, rp, rm) = (f.eval(t), f.eval(t + h), f.eval(t - h));
            assert!(
                ((rp.x - rm.x) / (2.0 * h) - r.xd).amax() < 1e-8,
                "x_dot at {t}"
            );
            assert!(
                ((rp.xd - rm.xd) / (2.0 * h) - r.xdd).amax() < 1e-7,
                "x_dd at {t}"
            );
        }
    }

    #[test]
    fn series_part_matches_the_closed_form_between_the_ramps() {
        let f = sample();
        let t = 5.0;
        let w = f.omega;
        let mut want = f.centre;
        for i in 0..4 {
            for l in 0..3 {
                let wl = w * (l + 1) as f64;
                want[i] += f.a[i][l] / wl * (wl * t).sin() - f.b[i][l] / wl * (wl * t).cos();
            }
        }
        assert!((f.eval(t).x - want).amax() < 1e-14);
    }

    #[test]
    fn starts_and_ends_at_rest_at_the_centre() {
        let f = sample();
        for t in [0.0, f.duration, -1.0, f.duration + 1.0] {
            let r = f.eval(t);
            assert_eq!(r.x, f.centre);
            assert_eq!((r.xd.amax(), r.xdd.amax()), (0.0, 0.0));
        }
        // No jump just inside either end.
        for t in [1e-6, f.duration - 1e-6] {
            let r = f.eval(t);
            assert!(
                (r.x - f.centre).amax() < 1e-12 && r.xd.amax() < 1e-10,
                "{r:?}"
            );
            assert!(r.xdd.amax() < 1e-6, "{r:?}");
        }
        // The series is not trivially zero between the ramps.
        assert!((f.eval(6.0).x - f.centre).amax() > 1e-3);
    }
}
