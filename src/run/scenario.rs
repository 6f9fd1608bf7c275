//! Scenario files (TOML): trajectory, initial error, controller and gains, plant, friction,
//! disturbance, mismatch, limits, duration and seed. The paper's Section 4 setup
//! (`models/scenarios/paper.toml`) is embedded as the default.

use std::path::Path;

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::config::ConfigError;
use crate::control::ctc::Gains;
use crate::control::ga::GaSettings;
use crate::plant::imperfections::{DisturbanceConfig, Friction, Mismatch};
use crate::plant::rapier::RapierSettings;
use crate::robot::{State, Variant};
pub use crate::run::sensor::SensorConfig;
use crate::trajectory::Septic;

pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../models/scenarios/paper.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Scenario::bare")]
pub struct Scenario {
    pub name: String,
    /// Seed of every random draw of the run (disturbance noise, GA).
    pub seed: u64,
    pub duration: f64,
    pub control_period: f64,
    pub trajectory: TrajectoryConfig,
    pub initial: InitialConfig,
    pub controller: ControllerConfig,
    pub plant: PlantConfig,
    pub friction: Friction,
    pub disturbance: DisturbanceConfig,
    pub mismatch: Mismatch,
    pub limits: Limits,
    pub record: RecordConfig,
    pub sensor: SensorConfig,
    pub rapier: RapierSettings,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectoryConfig {
    /// [z (m), phi_x, phi_y, phi_z (deg)].
    pub start: [f64; 4],
    pub end: [f64; 4],
    pub duration: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialConfig {
    /// e0: x(0) = x_d(0) - error (m, rad).
    pub error: [f64; 4],
    pub velocity: [f64; 4],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum ControllerKind {
    #[serde(rename = "ctc")]
    #[value(name = "ctc")]
    Ctc,
    #[serde(rename = "ga-ctc")]
    #[value(name = "ga-ctc")]
    GaCtc,
    /// Open loop: the analytic inverse dynamics of the reference, no feedback.
    #[serde(rename = "feedforward")]
    #[value(name = "feedforward")]
    Feedforward,
}

impl ControllerKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Ctc => "ctc",
            ControllerKind::GaCtc => "ga-ctc",
            ControllerKind::Feedforward => "feedforward",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    pub kind: ControllerKind,
    /// The controller's model.
    pub variant: Variant,
    pub kp: [f64; 4],
    pub kd: [f64; 4],
    pub force_limit: Option<[f64; 4]>,
    pub ga: GaSettings,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PlantKind {
    Analytic,
    Rapier,
}

impl PlantKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Analytic => "analytic",
            PlantKind::Rapier => "rapier",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    pub kind: PlantKind,
    /// The analytic plant's model (`paper` makes it a model-mismatch case).
    pub variant: Variant,
    /// RK4 steps per control period (analytic plant).
    pub substeps: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    pub max_jacobian_condition: f64,
    pub max_closure_error: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordConfig {
    /// Write every n-th control period.
    pub decimation: usize,
}

impl Default for Scenario {
    fn default() -> Self {
        Self::from_toml_str(
            DEFAULT_SCENARIO_TOML,
            "<embedded models/scenarios/paper.toml>",
        )
        .expect("embedded scenario is valid (tested)")
    }
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            start: [0.313, 0.0, 0.0, -10.0],
            end: [0.323, 10.0, 10.0, 0.0],
            duration: 10.0,
        }
    }
}

impl Default for InitialConfig {
    fn default() -> Self {
        Self {
            error: [0.001; 4],
            velocity: [0.0; 4],
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        let g = Gains::default();
        Self {
            kind: ControllerKind::Ctc,
            variant: Variant::Exact,
            kp: g.kp,
            kd: g.kd,
            force_limit: None,
            ga: GaSettings::default(),
        }
    }
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            kind: PlantKind::Analytic,
            variant: Variant::Exact,
            substeps: 1,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_jacobian_condition: 1.0e6,
            max_closure_error: 1.0e-3,
        }
    }
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self { decimation: 1 }
    }
}

impl Scenario {
    /// The defaults of fields a file leaves out (the same values as the embedded paper setup).
    fn bare() -> Self {
        Self {
            name: "unnamed".into(),
            seed: 20240601,
            duration: 10.0,
            control_period: 1e-3,
            trajectory: TrajectoryConfig::default(),
            initial: InitialConfig::default(),
            controller: ControllerConfig::default(),
            plant: PlantConfig::default(),
            friction: Friction::default(),
            disturbance: DisturbanceConfig::default(),
            mismatch: Mismatch::default(),
            limits: Limits::default(),
            record: RecordConfig::default(),
            sensor: SensorConfig::default(),
            rapier: RapierSettings::default(),
        }
    }

    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_str(
            &crate::config::read_config(path)?,
            &path.display().to_string(),
        )
    }

    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| ConfigError::parse(origin, &e))?;
        if s.name.is_empty() {
            s.name = "unnamed".into();
        }
        s.validate(origin)?;
        Ok(s)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario serialises")
    }

    /// The trajectory in SI units (angles converted from degrees).
    pub fn septic(&self) -> Septic {
        let conv = |v: [f64; 4]| {
            Vector4::new(
                v[0],
                v[1].to_radians(),
                v[2].to_radians(),
                v[3].to_radians(),
            )
        };
        Septic::new(
            conv(self.trajectory.start),
            conv(self.trajectory.end),
            self.trajectory.duration,
        )
    }

    /// x(0) = x_d(0) - e0, x_dot(0) as configured.
    pub fn initial_state(&self) -> State {
        let r = self.septic().eval(0.0);
        State {
            x: r.x - Vector4::from(self.initial.error),
            xd: r.xd + Vector4::from(self.initial.velocity),
        }
    }

    pub fn gains(&self) -> Gains {
        Gains {
            kp: self.controller.kp,
            kd: self.controller.kd,
        }
    }

    /// Number of control periods.
    pub fn steps(&self) -> usize {
        (self.duration / self.control_period).round() as usize
    }

    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, msg: String| ConfigError::Invalid {
            file: origin.to_string(),
            field: field.to_string(),
            msg,
        };
        let range = |field: &str, v: f64, lo: f64, hi: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v > lo && v <= hi {
                Ok(())
            } else {
                Err(bad(field, format!("is {v}; allowed range ({lo}, {hi}]")))
            }
        };
        range("duration", self.duration, 0.0, 3600.0)?;
        range("control_period", self.control_period, 0.0, 0.1)?;
        if self.control_period > self.duration {
            return Err(bad(
                "control_period",
                format!(
                    "is {}; must not exceed duration = {}",
                    self.control_period, self.duration
                ),
            ));
        }
        range("trajectory.duration", self.trajectory.duration, 0.0, 3600.0)?;
        for (k, v) in self
            .trajectory
            .start
            .iter()
            .chain(&self.trajectory.end)
            .enumerate()
        {
            if !v.is_finite() {
                let f = if k < 4 {
                    "trajectory.start"
                } else {
                    "trajectory.end"
                };
                return Err(bad(f, format!("has a non-finite entry {v}")));
            }
        }
        for (name, arr) in [
            ("initial.error", &self.initial.error),
            ("initial.velocity", &self.initial.velocity),
        ] {
            if let Some(v) = arr.iter().find(|v| !v.is_finite()) {
                return Err(bad(name, format!("has a non-finite entry {v}")));
            }
        }
        for (name, arr) in [
            ("controller.kp", &self.controller.kp),
            ("controller.kd", &self.controller.kd),
        ] {
            for (i, v) in arr.iter().enumerate() {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(bad(
                        &format!("{name}[{i}]"),
                        format!(
                            "is {v}; allowed range (0, inf) (positive gains keep Eq. 44 stable)"
                        ),
                    ));
                }
            }
        }
        if let Some(l) = &self.controller.force_limit {
            for (i, v) in l.iter().enumerate() {
                range(&format!("controller.force_limit[{i}]"), *v, 0.0, f64::MAX)?;
            }
        }
        if self.plant.substeps == 0 || self.plant.substeps > 1000 {
            return Err(bad(
                "plant.substeps",
                format!("is {}; allowed range [1, 1000]", self.plant.substeps),
            ));
        }
        let f = &self.friction;
        for (name, v) in [
            ("friction.coulomb", f.coulomb),
            ("friction.viscous", f.viscous),
            ("friction.passive_viscous", f.passive_viscous),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, format!("is {v}; allowed range [0, inf)")));
            }
        }
        range(
            "friction.coulomb_velocity",
            f.coulomb_velocity,
            0.0,
            f64::MAX,
        )?;
        let d = &self.disturbance;
        for (name, v) in [
            ("disturbance.force_amplitude", d.force_amplitude),
            ("disturbance.force_frequency", d.force_frequency),
            ("disturbance.force_noise_std", d.force_noise_std),
            ("disturbance.torque_amplitude", d.torque_amplitude),
            ("disturbance.torque_frequency", d.torque_frequency),
            ("disturbance.torque_noise_std", d.torque_noise_std),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, format!("is {v}; allowed range [0, inf)")));
            }
        }
        let nyquist = 0.5 / self.control_period;
        if !(d.noise_bandwidth > 0.0 && d.noise_bandwidth < nyquist) {
            return Err(bad(
                "disturbance.noise_bandwidth",
                format!(
                    "is {}; allowed range (0, {nyquist}) Hz (below Nyquist of the control period)",
                    d.noise_bandwidth
                ),
            ));
        }
        let m = &self.mismatch;
        for (name, v) in [
            ("mismatch.platform_mass_scale", m.platform_mass_scale),
            ("mismatch.platform_inertia_scale", m.platform_inertia_scale),
            ("mismatch.leg_mass_scale", m.leg_mass_scale),
            ("mismatch.leg_inertia_scale", m.leg_inertia_scale),
            (
                "mismatch.central_piston_mass_scale",
                m.central_piston_mass_scale,
            ),
        ] {
            range(name, v, 0.0, 1000.0)?;
        }
        if !(m.payload_mass.is_finite() && m.payload_mass >= 0.0) {
            return Err(bad(
                "mismatch.payload_mass",
                format!("is {}; allowed range [0, inf)", m.payload_mass),
            ));
        }
        range(
            "limits.max_jacobian_condition",
            self.limits.max_jacobian_condition,
            1.0,
            f64::MAX,
        )?;
        range(
            "limits.max_closure_error",
            self.limits.max_closure_error,
            0.0,
            1.0,
        )?;
        for (name, arr) in [
            ("sensor.position_noise_std", &self.sensor.position_noise_std),
            ("sensor.velocity_noise_std", &self.sensor.velocity_noise_std),
        ] {
            for (i, v) in arr.iter().enumerate() {
                if !(v.is_finite() && *v >= 0.0) {
                    return Err(bad(
                        &format!("{name}[{i}]"),
                        format!("is {v}; allowed range [0, inf)"),
                    ));
                }
            }
        }
        if self.record.decimation == 0 {
            return Err(bad(
                "record.decimation",
                "is 0; allowed range [1, inf)".into(),
            ));
        }
        self.controller.ga.validate(origin)?;
        self.rapier.validate(origin)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_the_paper_setup() {
        let s = Scenario::default();
        assert_eq!(s.steps(), 10_000);
        let x0 = s.initial_state();
        assert!((x0.x[0] - (0.313 - 0.001)).abs() < 1e-15);
        assert!((x0.x[3] - (-10f64.to_radians() - 0.001)).abs() < 1e-15);
        assert_eq!(s.controller.kp, [5000.0; 4]);
    }

    #[test]
    fn partial_file_takes_defaults_and_unknown_keys_are_refused() {
        let s = Scenario::from_toml_str("duration = 2.0\n[controller]\nkind = \"ctc\"\n", "p.toml")
            .unwrap();
        assert_eq!(s.duration, 2.0);
        assert_eq!(s.controller.kd, [2000.0; 4]);
        let e = Scenario::from_toml_str("[plant]\nkynd = \"rapier\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.toml") && e.contains("kynd"), "{e}");
        let e = Scenario::from_toml_str("[controller]\nkp = [1.0, -2.0, 1.0, 1.0]\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("controller.kp[1]") && e.contains("(0, inf)"),
            "{e}"
        );
        let e = Scenario::from_toml_str("duration = [", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("malformed TOML"), "{e}");
    }
}
