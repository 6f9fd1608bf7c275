//! Rest-to-rest septic trajectory (paper Section 2.3, Eqs. 31-33; docs/model.md, Trajectory).
//!
//! P(t) = P0 + h (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7), s = t / T: position, velocity, acceleration
//! and jerk match the boundary conditions (31) at both ends. Eq. (33) as printed has sign and
//! coefficient misprints for phi_z and z; the corrected reading ([`PAPER_START`],
//! [`PAPER_END`], [`PAPER_DURATION`]: z 0.313 -> 0.323 m, phi_x and phi_y 0 -> 10 deg, phi_z
//! -10 -> 0 deg over 10 s) is [`Septic::paper`] and the scenario default, and is written out in
//! `models/scenarios/paper.toml`.

use nalgebra::Vector4;

use super::reference::Reference;

/// Start of the paper's move (Eq. 33 corrected), in a scenario file's units:
/// [z (m), phi_x, phi_y, phi_z (deg)].
pub const PAPER_START: [f64; 4] = [0.313, 0.0, 0.0, -10.0];
/// End of the paper's move, [z (m), phi_x, phi_y, phi_z (deg)].
pub const PAPER_END: [f64; 4] = [0.323, 10.0, 10.0, 0.0];
/// Duration of the paper's move (s); the paper's simulation lasts as long.
pub const PAPER_DURATION: f64 = 10.0;

/// A septic rest-to-rest move of every axis from `start` to `end` over `duration` seconds;
/// constant outside [0, duration].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Septic {
    pub start: Vector4<f64>,
    pub end: Vector4<f64>,
    pub duration: f64,
}

impl Septic {
    pub fn new(start: Vector4<f64>, end: Vector4<f64>, duration: f64) -> Self {
        Self {
            start,
            end,
            duration,
        }
    }

    /// A move given in a scenario file's units: [z (m), phi_x, phi_y, phi_z (deg)].
    pub fn from_degrees(start: [f64; 4], end: [f64; 4], duration: f64) -> Self {
        let si = |v: [f64; 4]| {
            Vector4::new(
                v[0],
                v[1].to_radians(),
                v[2].to_radians(),
                v[3].to_radians(),
            )
        };
        Self::new(si(start), si(end), duration)
    }

    /// The paper's move (Eq. 33 corrected; docs/model.md, Trajectory), 10 s.
    pub fn paper() -> Self {
        Self::from_degrees(PAPER_START, PAPER_END, PAPER_DURATION)
    }

    /// Position, velocity, acceleration and jerk at time t.
    pub fn eval_with_jerk(&self, t: f64) -> (Reference, Vector4<f64>) {
        let tt = self.duration;
        let s = (t / tt).clamp(0.0, 1.0);
        let [p, v, a, j] = septic_shape(s);
        let h = self.end - self.start;
        let inside = t > 0.0 && t < tt;
        let k = |c: f64, n: i32| if inside { c / tt.powi(n) } else { 0.0 };
        (
            Reference {
                x: self.start + h * p,
                xd: h * k(v, 1),
                xdd: h * k(a, 2),
            },
            h * k(j, 3),
        )
    }

    pub fn eval(&self, t: f64) -> Reference {
        self.eval_with_jerk(t).0
    }
}

/// The septic shape 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 (Eq. 32 under Eq. 31) and its first
/// three derivatives with respect to s; also the Fourier kind's ramp window.
pub fn septic_shape(s: f64) -> [f64; 4] {
    let s2 = s * s;
    let s3 = s2 * s;
    let s4 = s3 * s;
    [
        s4 * (35.0 - 84.0 * s + 70.0 * s2 - 20.0 * s3),
        s3 * (140.0 - 420.0 * s + 420.0 * s2 - 140.0 * s3),
        s2 * (420.0 - 1680.0 * s + 2100.0 * s2 - 840.0 * s3),
        s * (840.0 - 5040.0 * s + 8400.0 * s2 - 4200.0 * s3),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_conditions_hold() {
        let tr = Septic::paper();
        for t in [0.0, tr.duration] {
            let (r, j) = tr.eval_with_jerk(t);
            let want = if t == 0.0 { tr.start } else { tr.end };
            assert!((r.x - want).amax() < 1e-15);
            assert!(r.xd.amax() < 1e-15 && r.xdd.amax() < 1e-15 && j.amax() < 1e-15);
        }
        // Just inside the ends the derivatives also tend to zero (no jump).
        let (r, j) = tr.eval_with_jerk(1e-6);
        assert!(r.xd.amax() < 1e-15 && r.xdd.amax() < 1e-12 && j.amax() < 1e-6);
        let (r, j) = tr.eval_with_jerk(tr.duration - 1e-6);
        assert!(r.xd.amax() < 1e-15 && r.xdd.amax() < 1e-12 && j.amax() < 1e-6);
    }

    #[test]
    fn paper_move_is_eq33_corrected_in_radians() {
        let tr = Septic::paper();
        let d = std::f64::consts::PI / 180.0;
        let start = Vector4::new(0.313, 0.0, 0.0, -10.0 * d);
        let end = Vector4::new(0.323, 10.0 * d, 10.0 * d, 0.0);
        assert_eq!((tr.start, tr.end, tr.duration), (start, end, 10.0));
    }

    #[test]
    fn derivatives_match_finite_differences_and_eq33_phi_x() {
        let tr = Septic::new(
            Vector4::new(0.3, -0.1, 0.2, 0.0),
            Vector4::new(0.35, 0.1, 0.0, 0.3),
            3.0,
        );
        let h = 1e-5;
        for &t in &[0.3, 1.1, 2.2, 2.9] {
            let (r, j) = tr.eval_with_jerk(t);
            let (rp, jp) = tr.eval_with_jerk(t + h);
            let (rm, jm) = tr.eval_with_jerk(t - h);
            assert!(((rp.x - rm.x) / (2.0 * h) - r.xd).amax() < 1e-8);
            assert!(((rp.xd - rm.xd) / (2.0 * h) - r.xdd).amax() < 1e-7);
            assert!(((rp.xdd - rm.xdd) / (2.0 * h) - j).amax() < 1e-6);
            let _ = (jp, jm);
        }
        // Eq. (33), phi_x (printed correctly): (0.035 t^4 - 0.0084 t^5 + 7e-4 t^6 - 2e-5 t^7) deg.
        let tr = Septic::paper();
        for &t in &[1.0f64, 4.0, 7.5] {
            let deg: f64 =
                0.035 * t.powi(4) - 0.0084 * t.powi(5) + 7e-4 * t.powi(6) - 2e-5 * t.powi(7);
            assert!((tr.eval(t).x[1] - deg.to_radians()).abs() < 1e-12);
        }
    }
}
