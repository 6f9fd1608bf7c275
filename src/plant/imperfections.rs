//! The true plant's imperfections (docs/model.md: Friction, Disturbance, Mismatch): limb
//! friction, passive-joint damping, the platform disturbance of Eq. (34), and parameter
//! mismatch. Each is configurable and can be switched off; every random draw comes from the
//! scenario seed.

use nalgebra::{Vector3, Vector4};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::payload::{with_point_mass, Payload};
use crate::robot::RobotParams;

/// One value per limb (q0..q3). A scenario gives one number for all four or an array of four
/// (docs/model.md, Friction); it is written back as one number when all four are equal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerLimb(pub [f64; 4]);

impl PerLimb {
    pub const fn all(v: f64) -> Self {
        Self([v; 4])
    }
}

impl std::ops::Index<usize> for PerLimb {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl Serialize for PerLimb {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.iter().all(|v| *v == self.0[0]) {
            s.serialize_f64(self.0[0])
        } else {
            self.0.serialize(s)
        }
    }
}

impl<'de> Deserialize<'de> for PerLimb {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum OneOrFour {
            One(f64),
            Four([f64; 4]),
        }
        match OneOrFour::deserialize(d) {
            Ok(OneOrFour::One(v)) => Ok(Self::all(v)),
            Ok(OneOrFour::Four(v)) => Ok(Self(v)),
            Err(_) => Err(serde::de::Error::custom(
                "must be one number (all limbs) or an array of four (q0..q3)",
            )),
        }
    }
}

/// Friction of the limbs and the passive joints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    pub enabled: bool,
    /// Coulomb force on each prismatic joint (N), smoothed by tanh(v / coulomb_velocity); one
    /// value or one per limb.
    pub coulomb: PerLimb,
    /// Smoothing velocity of the Coulomb term (m/s).
    pub coulomb_velocity: f64,
    /// Viscous coefficient of each prismatic joint (N s/m); one value or one per limb.
    pub viscous: PerLimb,
    /// Viscous coefficient of every passive rotational joint axis (U and S) (N m s/rad).
    pub passive_viscous: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Self {
            enabled: true,
            coulomb: PerLimb::all(1.0),
            coulomb_velocity: 1e-3,
            viscous: PerLimb::all(5.0),
            passive_viscous: 1e-3,
        }
    }
}

impl Friction {
    /// Friction force along limb i (0..4) at extension rate v (N, opposing v).
    #[inline]
    pub fn limb_force(&self, i: usize, v: f64) -> f64 {
        if !self.enabled {
            return 0.0;
        }
        -(self.coulomb[i] * (v / self.coulomb_velocity).tanh() + self.viscous[i] * v)
    }

    /// The law's secant -f(v) / v at rate v (N s/m, >= 0; its limit, the slope, at rest).
    #[inline]
    pub fn limb_secant(&self, i: usize, v: f64) -> f64 {
        if !self.enabled {
            return 0.0;
        }
        if v.abs() > 1e-12 {
            -self.limb_force(i, v) / v
        } else {
            self.coulomb[i] / self.coulomb_velocity + self.viscous[i]
        }
    }

    /// Passive-joint viscous coefficient in force (0 when disabled).
    #[inline]
    pub fn passive(&self) -> f64 {
        if self.enabled {
            self.passive_viscous
        } else {
            0.0
        }
    }
}

/// The disturbance wrench on the platform [f_z; n_x; n_y; n_z] (Eq. 34; docs/model.md,
/// Disturbance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    pub enabled: bool,
    /// f_z = force_amplitude sin(2 pi force_frequency t) + noise (N, Hz).
    pub force_amplitude: f64,
    pub force_frequency: f64,
    /// Standard deviation of the band-limited noise on f_z (N).
    pub force_noise_std: f64,
    /// n_j = torque_amplitude sin(2 pi torque_frequency t + j) + noise (N m, Hz), j = 0, 1, 2.
    pub torque_amplitude: f64,
    pub torque_frequency: f64,
    /// Standard deviation of the band-limited noise on each torque (N m).
    pub torque_noise_std: f64,
    /// Bandwidth of the noise (Hz): white noise through a 2nd-order Butterworth low-pass.
    pub noise_bandwidth: f64,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            force_amplitude: 2.0,
            force_frequency: 1.0,
            force_noise_std: 0.5,
            torque_amplitude: 0.05,
            torque_frequency: 0.7,
            torque_noise_std: 0.01,
            noise_bandwidth: 20.0,
        }
    }
}

/// A realised disturbance: the noise is drawn once (seeded) on a grid at the control period and
/// interpolated linearly in between, so that every plant and every RK4 stage sees the same
/// continuous signal.
#[derive(Debug, Clone)]
pub struct Disturbance {
    pub config: DisturbanceConfig,
    dt: f64,
    /// Noise samples [f_z, n_x, n_y, n_z] at t = k dt.
    noise: Vec<[f64; 4]>,
}

impl Disturbance {
    /// Draws the noise for `duration` seconds at period `dt` from `seed`.
    pub fn new(config: DisturbanceConfig, duration: f64, dt: f64, seed: u64) -> Self {
        // In f64 first and saturating after: no size can overflow (run::budget bounds it).
        let n = ((duration / dt).ceil() as usize).saturating_add(2);
        let mut noise = vec![[0.0; 4]; n];
        if config.enabled {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD157_0AB5_u64);
            let stds = [
                config.force_noise_std,
                config.torque_noise_std,
                config.torque_noise_std,
                config.torque_noise_std,
            ];
            for (ch, std) in stds.iter().enumerate() {
                let white: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
                let filtered = butterworth2_lowpass(&white, config.noise_bandwidth, 1.0 / dt);
                // Scale the realisation to the requested standard deviation exactly.
                let mean = filtered.iter().sum::<f64>() / n as f64;
                let var = filtered.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
                let k = if var > 0.0 { std / var.sqrt() } else { 0.0 };
                for (slot, v) in noise.iter_mut().zip(&filtered) {
                    slot[ch] = (v - mean) * k;
                }
            }
        }
        Self { config, dt, noise }
    }

    /// A disturbance that is identically zero.
    pub fn none() -> Self {
        Self {
            config: DisturbanceConfig {
                enabled: false,
                ..Default::default()
            },
            dt: 1.0,
            noise: vec![[0.0; 4]; 2],
        }
    }

    /// The wrench [f_z, n_x, n_y, n_z] at time t (no allocation).
    pub fn wrench(&self, t: f64) -> Vector4<f64> {
        if !self.config.enabled {
            return Vector4::zeros();
        }
        let c = &self.config;
        let tau = std::f64::consts::TAU;
        let k = (t / self.dt).max(0.0);
        let i = (k.floor() as usize).min(self.noise.len() - 2);
        let f = (k - i as f64).clamp(0.0, 1.0);
        let lerp = |ch: usize| self.noise[i][ch] * (1.0 - f) + self.noise[i + 1][ch] * f;
        let mut w = Vector4::zeros();
        w[0] = c.force_amplitude * (tau * c.force_frequency * t).sin() + lerp(0);
        for j in 0..3 {
            w[j + 1] =
                c.torque_amplitude * (tau * c.torque_frequency * t + j as f64).sin() + lerp(j + 1);
        }
        w
    }
}

/// 2nd-order Butterworth low-pass (bilinear transform), run forward once from rest.
pub fn butterworth2_lowpass(x: &[f64], fc: f64, fs: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * fc / fs).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    let b1 = 2.0 * b0;
    let b2 = b0;
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - k / q + k * k) * norm;
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&x0| {
            let y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            y0
        })
        .collect()
}

/// Parameter mismatch: how the plant's robot differs from the controller's nominal model.
/// Scales multiply, offsets add. The identity (all scales 1, offsets 0) is the default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    pub platform_mass_scale: f64,
    pub platform_inertia_scale: f64,
    /// Added to the platform centre of mass (platform frame, m).
    pub platform_com_offset: [f64; 3],
    pub leg_mass_scale: f64,
    pub leg_inertia_scale: f64,
    /// Added to the cylinder's and the piston's centre-of-mass offsets along the leg (m).
    pub leg_com_offset: f64,
    pub central_piston_mass_scale: f64,
    /// Added to each base point B_i (base frame, m).
    pub base_point_offset: [[f64; 3]; 3],
    /// Added to each platform point A_i (platform frame, m).
    pub platform_point_offset: [[f64; 3]; 3],
    /// A point payload rigidly fixed to the platform (kg), at `payload_position` (platform frame).
    pub payload_mass: f64,
    pub payload_position: [f64; 3],
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            platform_mass_scale: 1.0,
            platform_inertia_scale: 1.0,
            platform_com_offset: [0.0; 3],
            leg_mass_scale: 1.0,
            leg_inertia_scale: 1.0,
            leg_com_offset: 0.0,
            central_piston_mass_scale: 1.0,
            base_point_offset: [[0.0; 3]; 3],
            platform_point_offset: [[0.0; 3]; 3],
            payload_mass: 0.0,
            payload_position: [0.0; 3],
        }
    }
}

impl Mismatch {
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The plant's parameters: `nominal` with this mismatch applied. The U-joint axes are
    /// recomputed from the moved base points (docs/model.md, Universal joints).
    pub fn apply(&self, nominal: &RobotParams) -> RobotParams {
        let mut p = nominal.clone();
        let pl = &mut p.platform;
        pl.mass *= self.platform_mass_scale;
        pl.com = (Vector3::from(pl.com) + Vector3::from(self.platform_com_offset)).into();
        for row in &mut pl.inertia {
            for v in row {
                *v *= self.platform_inertia_scale;
            }
        }
        let payload = Payload {
            mass: self.payload_mass,
            position: Vector3::from(self.payload_position),
        };
        let mut p = with_point_mass(&p, &payload);

        p.central.piston_mass *= self.central_piston_mass_scale;
        for body in [&mut p.leg_cylinder, &mut p.leg_piston] {
            body.mass *= self.leg_mass_scale;
            body.inertia_transverse *= self.leg_inertia_scale;
            body.inertia_axial *= self.leg_inertia_scale;
            body.com_offset += self.leg_com_offset;
        }
        for (i, leg) in p.legs.iter_mut().enumerate() {
            let moved = Vector3::from(leg.base) + Vector3::from(self.base_point_offset[i]);
            if moved != Vector3::from(leg.base) {
                let th = moved.y.atan2(moved.x);
                leg.u_axis = [-th.sin(), th.cos(), 0.0];
            }
            leg.base = moved.into();
            leg.platform =
                (Vector3::from(leg.platform) + Vector3::from(self.platform_point_offset[i])).into();
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disturbance_is_seeded_and_has_the_requested_statistics() {
        let cfg = DisturbanceConfig::default();
        let a = Disturbance::new(cfg, 10.0, 1e-3, 7);
        let b = Disturbance::new(cfg, 10.0, 1e-3, 7);
        let c = Disturbance::new(cfg, 10.0, 1e-3, 8);
        assert_eq!(a.noise, b.noise);
        assert_ne!(a.noise, c.noise);
        let n = a.noise.len() as f64;
        let std0 = (a.noise.iter().map(|v| v[0] * v[0]).sum::<f64>() / n).sqrt();
        assert!((std0 - 0.5).abs() < 1e-9, "{std0}");
        // Band-limited: successive samples are strongly correlated at 1 kHz with a 20 Hz band.
        let lag1 =
            a.noise.windows(2).map(|w| w[0][0] * w[1][0]).sum::<f64>() / (n - 1.0) / (std0 * std0);
        assert!(lag1 > 0.9, "lag-1 autocorrelation {lag1}");
        // The deterministic part: f_z at t = 0.25 s is 2 sin(pi/2) = 2 plus noise.
        let w = a.wrench(0.25);
        assert!((w[0] - 2.0 - a.noise[250][0]).abs() < 1e-12);
    }

    #[test]
    fn the_secant_times_the_rate_is_the_law_and_rest_takes_the_slope() {
        let f = Friction::default();
        for v in [-0.3, -1e-3, 2e-4, 0.05] {
            assert!((-f.limb_secant(1, v) * v - f.limb_force(1, v)).abs() < 1e-12);
            assert!(f.limb_secant(1, v) > 0.0);
        }
        let slope = f.coulomb[1] / f.coulomb_velocity + f.viscous[1];
        assert!((f.limb_secant(1, 0.0) - slope).abs() < 1e-9);
        assert!((f.limb_secant(1, 1e-9) - slope).abs() < 1e-3);
        let off = Friction {
            enabled: false,
            ..f
        };
        assert_eq!(off.limb_secant(1, 0.1), 0.0);
    }

    #[test]
    fn friction_takes_one_value_or_four_and_writes_back_the_same() {
        let f: Friction =
            toml::from_str("coulomb = [1.0, 1.5, 2.0, 0.8]\nviscous = 3.0\n").unwrap();
        assert_eq!(f.coulomb, PerLimb([1.0, 1.5, 2.0, 0.8]));
        assert_eq!(f.viscous, PerLimb::all(3.0));
        assert_eq!(f.limb_force(2, 1.0), -(2.0 * (1.0f64 / 1e-3).tanh() + 3.0));
        let text = toml::to_string(&f).unwrap();
        assert!(text.contains("viscous = 3.0"), "{text}");
        assert_eq!(toml::from_str::<Friction>(&text).unwrap(), f);
        let e = toml::from_str::<Friction>("coulomb = [1.0, 2.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("array of four"), "{e}");
    }

    #[test]
    fn mismatch_payload_conserves_mass_and_moves_the_com() {
        let nominal = RobotParams::default();
        let m = Mismatch {
            payload_mass: 1.0,
            payload_position: [0.1, 0.0, 0.05],
            ..Default::default()
        };
        let p = m.apply(&nominal);
        assert!((p.platform.mass - 6.5).abs() < 1e-12);
        assert!((p.platform.com[0] - 0.1 / 6.5).abs() < 1e-12);
        assert!(p.validate("test").is_ok());
        assert_eq!(Mismatch::default().apply(&nominal), nominal);
    }
}
