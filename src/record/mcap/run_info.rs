//! [`RunInfo`]: what the recorder stores besides the samples, the run's inputs and identity.

use crate::robot::RobotParams;
use crate::run::scenario::Scenario;

/// The run start all log times count from: 2024-06-01T00:00:00Z (ns since the Unix epoch).
pub const RUN_EPOCH_NS: u64 = 1_717_200_000_000_000_000;

/// A text file stored with the run.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    /// Where it came from (a path, or `<embedded ...>`).
    pub origin: String,
    pub text: String,
}

/// What the recorder stores besides the samples: the run's inputs and identity.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The scenario as run (after any command-line override).
    pub scenario: Scenario,
    /// The scenario file as given (or the embedded default).
    pub scenario_source: SourceFile,
    pub robot: RobotParams,
    /// The robot parameter file as given (or the embedded default).
    pub robot_source: SourceFile,
    /// The URDF published on `/robot_description` and attached; `/tf` follows its tree.
    pub urdf: String,
    /// Log time of simulated time 0 (ns since the Unix epoch).
    pub start_ns: u64,
}

impl RunInfo {
    /// A run of `scenario` on `robot`, from the embedded files, with the generated URDF.
    /// Use the `with_*` methods to name the files actually read.
    pub fn new(scenario: &Scenario, robot: &RobotParams) -> Self {
        Self {
            scenario: scenario.clone(),
            scenario_source: SourceFile {
                origin: "<embedded models/scenarios/paper.toml>".into(),
                text: crate::run::scenario::DEFAULT_SCENARIO_TOML.into(),
            },
            robot: robot.clone(),
            robot_source: SourceFile {
                origin: "<embedded models/robot.toml>".into(),
                text: crate::robot::params::DEFAULT_ROBOT_TOML.into(),
            },
            urdf: crate::export::urdf::urdf(robot),
            start_ns: RUN_EPOCH_NS,
        }
    }

    pub fn with_scenario_file(mut self, origin: &str, text: String) -> Self {
        self.scenario_source = SourceFile {
            origin: origin.into(),
            text,
        };
        self
    }

    pub fn with_robot_file(mut self, origin: &str, text: String) -> Self {
        self.robot_source = SourceFile {
            origin: origin.into(),
            text,
        };
        self
    }
}
