//! The sensors: seeded white Gaussian noise (scenario `[sensor]`) on
//! - the platform state the controller sees (`position_noise_std`, `velocity_noise_std`);
//!   metrics and records use the true state;
//! - the recorded limb lengths (`limb_length_noise_std`): the encoders' reading of q in the
//!   record (`/joint_states` position), which is what an identification reads; the controller
//!   does not see it (its state noise is the keys above, so either can be studied alone);
//! - the actuator forces (`force_noise_std`): the force each actuator applies differs from the
//!   command by the noise, so the record (`/joint_states` effort, `/control/tau`, the trace),
//!   which holds the command, is a force measurement with that error.
//!
//! Each of the three has its own stream, so switching one on leaves the others' draws unchanged.

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::plant::Telemetry;
use crate::robot::State;

/// Measurement noise on the state the controller sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation per axis of x (m, rad).
    pub position_noise_std: [f64; 4],
    /// Standard deviation per axis of x_dot (m/s, rad/s).
    pub velocity_noise_std: [f64; 4],
    /// Standard deviation of each recorded limb length (m).
    pub limb_length_noise_std: f64,
    /// Standard deviation of each actuator's force about its command (N).
    pub force_noise_std: f64,
}

impl SensorConfig {
    pub fn is_noisy(&self) -> bool {
        self.position_noise_std
            .iter()
            .chain(&self.velocity_noise_std)
            .any(|v| *v > 0.0)
    }
}

/// The per-run state of the sensors: their random streams. A no-op when every std is zero.
pub struct Sensor {
    rng: ChaCha8Rng,
    pos: Vector4<f64>,
    vel: Vector4<f64>,
    on: bool,
    limb_rng: ChaCha8Rng,
    limb_std: f64,
    force_rng: ChaCha8Rng,
    force_std: f64,
}

/// `v` plus white noise of standard deviation `std` on every entry (untouched when 0).
fn add_noise(rng: &mut ChaCha8Rng, std: f64, mut v: Vector4<f64>) -> Vector4<f64> {
    if std > 0.0 {
        for x in v.iter_mut() {
            let n: f64 = StandardNormal.sample(rng);
            *x += n * std;
        }
    }
    v
}

impl Sensor {
    /// The stream is derived from the run's seed, apart from the disturbance's and the GA's.
    pub fn new(config: &SensorConfig, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5E45_0B5E),
            pos: Vector4::from(config.position_noise_std),
            vel: Vector4::from(config.velocity_noise_std),
            on: config.is_noisy(),
            limb_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x1140_0B5E),
            limb_std: config.limb_length_noise_std,
            force_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x000F_0ACE_0B5E),
            force_std: config.force_noise_std,
        }
    }

    /// The plant's measurements as recorded: limb lengths with the encoder noise.
    pub fn record_limbs(&mut self, mut telemetry: Telemetry) -> Telemetry {
        telemetry.q = add_noise(&mut self.limb_rng, self.limb_std, telemetry.q);
        telemetry
    }

    /// The forces the actuators apply for the command `tau`.
    pub fn actuate(&mut self, tau: &Vector4<f64>) -> Vector4<f64> {
        add_noise(&mut self.force_rng, self.force_std, *tau)
    }

    /// The measured state: the true one plus noise.
    pub fn measure(&mut self, mut state: State) -> State {
        if self.on {
            for i in 0..4 {
                let (a, b): (f64, f64) = (
                    StandardNormal.sample(&mut self.rng),
                    StandardNormal.sample(&mut self.rng),
                );
                state.x[i] += a * self.pos[i];
                state.xd[i] += b * self.vel[i];
            }
        }
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limb_and_force_noise_are_seeded_independent_and_of_the_requested_size() {
        let config = SensorConfig {
            limb_length_noise_std: 1e-5,
            force_noise_std: 0.2,
            ..Default::default()
        };
        let (mut a, mut b) = (Sensor::new(&config, 3), Sensor::new(&config, 3));
        let mut c = Sensor::new(&config, 4);
        let tel = Telemetry {
            q: Vector4::repeat(0.3),
            ..Default::default()
        };
        let tau = Vector4::new(10.0, -5.0, 0.0, 1.0);
        let n = 20_000;
        let (mut sq, mut sf, mut same) = (0.0, 0.0, true);
        for _ in 0..n {
            let (qa, fa) = (a.record_limbs(tel).q, a.actuate(&tau));
            let (qb, fb) = (b.record_limbs(tel).q, b.actuate(&tau));
            assert_eq!((qa, fa), (qb, fb), "same seed, same draws");
            same &= c.record_limbs(tel).q == qa;
            sq += (qa - tel.q).norm_squared();
            sf += (fa - tau).norm_squared();
        }
        assert!(!same, "another seed, other draws");
        let std_q = (sq / (4.0 * n as f64)).sqrt();
        let std_f = (sf / (4.0 * n as f64)).sqrt();
        assert!((std_q / 1e-5 - 1.0).abs() < 0.02, "{std_q}");
        assert!((std_f / 0.2 - 1.0).abs() < 0.02, "{std_f}");
        // The state the controller sees stays exact: these noises are not its.
        let s = State::default();
        assert_eq!(a.measure(s), s);
        // Off by default.
        let mut quiet = Sensor::new(&SensorConfig::default(), 3);
        assert_eq!(quiet.record_limbs(tel), tel);
        assert_eq!(quiet.actuate(&tau), tau);
    }
}
