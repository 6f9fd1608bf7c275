//! The sensor between plant and controller: seeded white Gaussian noise on the measured state
//! (scenario `[sensor]`). Metrics and records use the true state; only the controller sees this.

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::robot::State;

/// Measurement noise on the state the controller sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation per axis of x (m, rad).
    pub position_noise_std: [f64; 4],
    /// Standard deviation per axis of x_dot (m/s, rad/s).
    pub velocity_noise_std: [f64; 4],
}

impl SensorConfig {
    pub fn is_noisy(&self) -> bool {
        self.position_noise_std
            .iter()
            .chain(&self.velocity_noise_std)
            .any(|v| *v > 0.0)
    }
}

/// The per-run state of the sensor: its random stream. A no-op when every std is zero.
pub struct Sensor {
    rng: ChaCha8Rng,
    pos: Vector4<f64>,
    vel: Vector4<f64>,
    on: bool,
}

impl Sensor {
    /// The stream is derived from the run's seed, apart from the disturbance's and the GA's.
    pub fn new(config: &SensorConfig, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5E45_0B5E),
            pos: Vector4::from(config.position_noise_std),
            vel: Vector4::from(config.velocity_noise_std),
            on: config.is_noisy(),
        }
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
