//! Scenario files (TOML): trajectory, initial error, controller and gains, plant, friction,
//! disturbance, mismatch, limits, duration and seed. The paper's Section 4 setup
//! (`models/scenarios/paper.toml`) is embedded as the default.

use std::path::PathBuf;

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};
use crate::control::ctc::{FrictionCompensation, Gains};
use crate::control::ga::settings::MAX_GAIN;
use crate::control::ga::GaSettings;
use crate::plant::imperfections::{DisturbanceConfig, Friction, Mismatch};
use crate::plant::payload::{check_events, PayloadEvent};
use crate::plant::rapier::RapierSettings;
use crate::robot::model::DEFAULT_COND_LIMIT;
use crate::robot::{State, Variant};
use crate::run::bounds;
use crate::run::estimator::settings::{EstimatorConfig, ModelSource};
pub use crate::run::sensor::SensorConfig;
pub use crate::trajectory::config::{FourierConfig, TrajectoryConfig, TrajectoryKind};
use crate::trajectory::{Septic, Trajectory, PAPER_DURATION};

pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../models/scenarios/paper.toml");

/// The name of a scenario that gives none.
pub const UNNAMED: &str = "unnamed";
/// Seed of a scenario that gives none.
pub const DEFAULT_SEED: u64 = 20240601;
/// Control period of a scenario that gives none (s): the paper's 1 kHz.
pub const DEFAULT_CONTROL_PERIOD: f64 = 1e-3;
/// Initial error e0 of every axis (Table III; m, rad).
pub const DEFAULT_INITIAL_ERROR: f64 = 0.001;
/// Largest loop-closure error of the rapier plant before a run stops (m).
pub const DEFAULT_MAX_CLOSURE_ERROR: f64 = 1.0e-3;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default = "Scenario::bare")]
pub struct Scenario {
    /// A scenario file this one builds on (relative to it; `run::scenario_base`). Resolved when
    /// the file is read, so a loaded scenario never has one, and it is never written out.
    #[serde(skip_serializing)]
    pub base: Option<String>,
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
    /// The online parameter estimator (docs/online.md); none unless the section is given.
    pub estimator: Option<EstimatorConfig>,
    /// Timed plant events, `[[event]]` (`plant::payload`): the payload the platform carries from
    /// each event's time on. Written last (TOML puts arrays of tables after the sections).
    #[serde(rename = "event", skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<PayloadEvent>,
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
    /// A robot file for the controller's model (e.g. an identification's estimate), relative to
    /// the scenario file; default: the run's robot, which the plant also starts from.
    pub robot: Option<PathBuf>,
    /// Limb friction the controller cancels in its feedforward (default: none).
    pub friction_compensation: Option<FrictionCompensation>,
    /// Where the controller's model comes from: the robot file, or the online estimate. Left
    /// out of the resolved scenario when it is the default, as a run without it always was.
    #[serde(skip_serializing_if = "ModelSource::is_robot")]
    pub model: ModelSource,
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

impl Default for InitialConfig {
    fn default() -> Self {
        Self {
            error: [DEFAULT_INITIAL_ERROR; 4],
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
            robot: None,
            friction_compensation: None,
            model: ModelSource::Robot,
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
            max_jacobian_condition: DEFAULT_COND_LIMIT,
            max_closure_error: DEFAULT_MAX_CLOSURE_ERROR,
        }
    }
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self { decimation: 1 }
    }
}

impl Scenario {
    /// The defaults of fields a file leaves out: each section's `Default` and the constants
    /// above; the run lasts as long as the move. The embedded paper setup differs from these
    /// only in its name (tested).
    fn bare() -> Self {
        Self {
            base: None,
            name: UNNAMED.into(),
            seed: DEFAULT_SEED,
            duration: PAPER_DURATION,
            control_period: DEFAULT_CONTROL_PERIOD,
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
            estimator: None,
            events: Vec::new(),
        }
    }

    // `Scenario::load` (a file and its bases) is in `run::scenario_base`.

    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let mut s: Scenario =
            toml::from_str(text).map_err(|e| ConfigError::parse(origin, text, &e))?;
        if s.name.is_empty() {
            s.name = UNNAMED.into();
        }
        if let Some(b) = &s.base {
            return Err(Checker::new(origin).invalid(
                "base",
                format!("names {b}, but only a scenario read from a file may have a base"),
            ));
        }
        s.validate(origin)?;
        Ok(s)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario serialises")
    }

    /// The septic move of `[trajectory]` in SI units (angles converted from degrees): what a
    /// scenario of the default kind follows; [`Self::trajectory`] is what the run follows.
    pub fn septic(&self) -> Septic {
        self.trajectory.septic()
    }

    /// The trajectory the run follows, of the kind `[trajectory] kind` names, in SI units.
    pub fn trajectory(&self) -> Trajectory {
        self.trajectory.trajectory()
    }

    /// x(0) = x_d(0) - e0, x_dot(0) as configured.
    pub fn initial_state(&self) -> State {
        let r = self.trajectory().eval(0.0);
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

    /// Checks every field; an error names the file, the key and the allowed range.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Checker::new(origin);
        self.validate_timing(&c)?;
        self.trajectory.validate(&c)?;
        self.validate_initial_and_controller(&c)?;
        c.int_range("plant.substeps", self.plant.substeps, 1, 1000)?;
        self.validate_disturbance(&c)?;
        self.validate_mismatch(&c)?;
        self.validate_limits_and_sensor(&c)?;
        c.int_range("record.decimation", self.record.decimation, 1, usize::MAX)?;
        self.controller.ga.validate(origin)?;
        self.rapier.validate(origin)?;
        self.validate_estimator(&c, origin)?;
        check_events(&c, &self.events, self.steps(), self.control_period)?;
        let init = &self.initial;
        let limit = self.controller.force_limit.as_ref();
        bounds::check_initial(&c, &init.error, &init.velocity, limit)?;
        bounds::check_friction(&c, &self.friction)?;
        bounds::check_disturbance(&c, &self.disturbance, self.control_period)?;
        bounds::check_mismatch(&c, &self.mismatch)?;
        bounds::check_sensor(&c, &self.sensor)
    }

    /// `duration` and `control_period`.
    fn validate_timing(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range_open_closed("duration", self.duration, 0.0, 3600.0)?;
        c.range_open_closed("control_period", self.control_period, 0.0, 0.1)?;
        if self.control_period > self.duration {
            return Err(c.invalid(
                "control_period",
                format!(
                    "is {}; must not exceed duration = {}",
                    self.control_period, self.duration
                ),
            ));
        }
        Ok(())
    }

    /// `[initial]` and the controller's gains, force limit and friction compensation.
    fn validate_initial_and_controller(&self, c: &Checker) -> Result<(), ConfigError> {
        c.finite_array("initial.error", &self.initial.error)?;
        c.finite_array("initial.velocity", &self.initial.velocity)?;
        for (name, gains) in [
            ("controller.kp", &self.controller.kp),
            ("controller.kd", &self.controller.kd),
        ] {
            // Bounded too: Kp e + Kd e_dot must not overflow in the loop.
            c.each(name, gains, |c, k, v| {
                c.range_open_closed(k, v, 0.0, MAX_GAIN)
            })
            .map_err(|e| e.noted("positive gains keep Eq. 44 stable"))?;
        }
        if let Some(l) = &self.controller.force_limit {
            c.each("controller.force_limit", l, Checker::positive)?;
        }
        if let Some(f) = &self.controller.friction_compensation {
            c.each(
                "controller.friction_compensation.coulomb",
                &f.coulomb,
                Checker::non_negative,
            )?;
            c.each(
                "controller.friction_compensation.viscous",
                &f.viscous,
                Checker::non_negative,
            )?;
            c.positive(
                "controller.friction_compensation.coulomb_velocity",
                f.coulomb_velocity,
            )?;
        }
        Ok(())
    }

    /// `[estimator]` and what `controller.model = "online"` needs.
    fn validate_estimator(&self, c: &Checker, origin: &str) -> Result<(), ConfigError> {
        if let Some(e) = &self.estimator {
            e.check(origin, self.control_period)?;
        }
        if self.controller.model == ModelSource::Online {
            if self.estimator.is_none() {
                return Err(c.invalid(
                    "controller.model",
                    "is \"online\" but the scenario has no [estimator] section",
                ));
            }
            if self.controller.kind == ControllerKind::Feedforward {
                return Err(c.invalid(
                    "controller.model",
                    "is \"online\"; allowed with kind ctc or ga-ctc (the open loop has no model to update)",
                ));
            }
        }
        Ok(())
    }

    /// The field ranges of `[disturbance]` (its combined bounds: `bounds::check_disturbance`).
    fn validate_disturbance(&self, c: &Checker) -> Result<(), ConfigError> {
        let d = &self.disturbance;
        for (name, v) in [
            ("disturbance.force_amplitude", d.force_amplitude),
            ("disturbance.force_frequency", d.force_frequency),
            ("disturbance.force_noise_std", d.force_noise_std),
            ("disturbance.torque_amplitude", d.torque_amplitude),
            ("disturbance.torque_frequency", d.torque_frequency),
            ("disturbance.torque_noise_std", d.torque_noise_std),
        ] {
            c.non_negative(name, v)?;
        }
        let nyquist = 0.5 / self.control_period;
        c.range_open(
            "disturbance.noise_bandwidth",
            d.noise_bandwidth,
            0.0,
            nyquist,
        )
        .map_err(|e| e.noted("Hz, below the Nyquist frequency of the control period"))
    }

    /// The field ranges of `[mismatch]`.
    fn validate_mismatch(&self, c: &Checker) -> Result<(), ConfigError> {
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
            c.range_open_closed(name, v, 0.0, 1000.0)?;
        }
        c.non_negative("mismatch.payload_mass", m.payload_mass)
    }

    /// `[limits]` and the sensor noise.
    fn validate_limits_and_sensor(&self, c: &Checker) -> Result<(), ConfigError> {
        c.range_open(
            "limits.max_jacobian_condition",
            self.limits.max_jacobian_condition,
            1.0,
            f64::INFINITY,
        )?;
        c.range_open_closed(
            "limits.max_closure_error",
            self.limits.max_closure_error,
            0.0,
            1.0,
        )?;
        c.each(
            "sensor.position_noise_std",
            &self.sensor.position_noise_std,
            Checker::non_negative,
        )?;
        c.each(
            "sensor.velocity_noise_std",
            &self.sensor.velocity_noise_std,
            Checker::non_negative,
        )?;
        c.non_negative(
            "sensor.limb_length_noise_std",
            self.sensor.limb_length_noise_std,
        )?;
        c.non_negative("sensor.force_noise_std", self.sensor.force_noise_std)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{PAPER_END, PAPER_START};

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
    fn paper_toml_spells_out_the_trajectory_of_trajectory_rs() {
        // The raw file, not the parsed scenario: a key missing from the file would take the
        // default and hide the difference.
        let table: toml::Table = toml::from_str(DEFAULT_SCENARIO_TOML).unwrap();
        let t = table["trajectory"]
            .as_table()
            .expect("paper.toml has [trajectory]");
        let array = |k: &str| -> Vec<f64> {
            t[k].as_array()
                .unwrap_or_else(|| panic!("trajectory.{k} is given"))
                .iter()
                .map(|v| v.as_float().unwrap())
                .collect()
        };
        assert_eq!(array("start"), PAPER_START);
        assert_eq!(array("end"), PAPER_END);
        assert_eq!(t["duration"].as_float(), Some(PAPER_DURATION));
        assert_eq!(Scenario::default().septic(), Septic::paper());
        assert_eq!(Scenario::bare().septic(), Septic::paper());
    }

    #[test]
    fn paper_toml_differs_from_the_bare_defaults_only_in_its_name() {
        let paper = Scenario::default();
        let bare = Scenario::bare();
        assert_eq!(paper.name, "paper-section-4");
        assert_ne!(paper.name, bare.name);
        assert_eq!(
            Scenario {
                name: bare.name.clone(),
                ..paper
            },
            bare
        );
        // The paper's setup (Section 4, Table III) as the bare defaults hold it.
        assert_eq!(bare.duration, 10.0);
        assert_eq!(bare.control_period, 1e-3);
        assert_eq!(bare.initial.error, [0.001; 4]);
        assert_eq!(
            (bare.controller.kp, bare.controller.kd),
            ([5000.0; 4], [2000.0; 4])
        );
        assert_eq!(bare.limits.max_jacobian_condition, DEFAULT_COND_LIMIT);
        // A file with no key at all is the bare scenario.
        assert_eq!(Scenario::from_toml_str("", "empty.toml").unwrap(), bare);
    }

    #[test]
    fn unbounded_ranges_print_inf() {
        let e = Scenario::from_toml_str(
            "[controller]\nforce_limit = [1.0, 0.0, 1.0, 1.0]\n",
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("controller.force_limit[1]") && e.ends_with("is 0; allowed range (0, inf)"),
            "{e}"
        );
        let e = Scenario::from_toml_str("[limits]\nmax_jacobian_condition = 0.5\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("allowed range (1, inf)"), "{e}");
        let e = Scenario::from_toml_str("[record]\ndecimation = 0\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("record.decimation") && e.ends_with("[1, inf)"),
            "{e}"
        );
        let e = Scenario::from_toml_str("[disturbance]\nnoise_bandwidth = 600.0\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("disturbance.noise_bandwidth") && e.contains("(0, 500)"),
            "{e}"
        );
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
            e.contains("controller.kp[1]") && e.contains("(0, 1e9]"),
            "{e}"
        );
        let e = Scenario::from_toml_str("duration = [", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("malformed TOML"), "{e}");
    }
}
