//! The channel table of a run's MCAP: one [`Channel`] row per topic, with its schema, message
//! encoding, cadence and what fills it. The recorder registers and writes the rows in table order
//! and has no per-channel code; the table in the [`crate::record`] documentation (and in
//! `docs/viewing.md`) lists the same rows, and a test fails when they disagree.

use nalgebra::Vector4;

use crate::control::ControlOutput;
use crate::record::cdr;
use crate::record::proto::{self, FlatMessage};
use crate::robot::names::{AXIS_NAMES, JOINT_NAMES};
use crate::run::recorder::StepSample;

/// `/scene` is re-sent this often (simulated ns) so a viewer that seeks finds it.
pub const SCENE_PERIOD_NS: u64 = 1_000_000_000;
/// The `/plots/*` channels are written at most this often (simulated ns): plots need no more.
pub const PLOT_PERIOD_NS: u64 = 5_000_000;

/// The Foxglove message types the recorder writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FoxgloveType {
    SceneUpdate,
    FrameTransforms,
}

/// A channel's schema.
#[derive(Debug, Clone, Copy)]
pub enum Schema {
    /// A ROS 2 message definition (schema encoding `ros2msg`).
    Ros2 {
        name: &'static str,
        text: &'static str,
    },
    /// A Foxglove message (schema encoding `protobuf`, the crate's descriptor).
    Foxglove(FoxgloveType),
    /// One of the twin's flat messages (schema encoding `protobuf`).
    Flat(FlatMessage),
}

impl Schema {
    /// The schema's name as stored in the file.
    pub fn name(&self) -> String {
        match self {
            Schema::Ros2 { name, .. } => (*name).to_string(),
            Schema::Foxglove(t) => foxglove_schema(*t).name,
            Schema::Flat(m) => m.full_name(),
        }
    }

    /// The schema encoding: `ros2msg` or `protobuf`.
    pub fn encoding(&self) -> &'static str {
        match self {
            Schema::Ros2 { .. } => "ros2msg",
            Schema::Foxglove(_) | Schema::Flat(_) => "protobuf",
        }
    }

    /// The schema's bytes.
    pub fn data(&self) -> Vec<u8> {
        match self {
            Schema::Ros2 { text, .. } => text.as_bytes().to_vec(),
            Schema::Foxglove(t) => foxglove_schema(*t).data.into_owned(),
            Schema::Flat(m) => m.schema(),
        }
    }
}

fn foxglove_schema(t: FoxgloveType) -> foxglove::Schema {
    use foxglove::messages::{FrameTransforms, SceneUpdate};
    use foxglove::Encode;
    match t {
        FoxgloveType::SceneUpdate => SceneUpdate::get_schema(),
        FoxgloveType::FrameTransforms => FrameTransforms::get_schema(),
    }
    .expect("foxglove message types carry a schema")
}

/// When a channel gets a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cadence {
    /// Once, when the file is created (t = 0).
    Once,
    /// At the first recorded period, then at the first one at least this many ns later, etc.
    Every(u64),
    /// Every recorded period.
    Period,
    /// Every recorded period with a controller output (not the final sample).
    Control,
    /// As [`Cadence::Control`], at most every this many ns.
    ControlEvery(u64),
    /// Once per plant event the run reaches, at the start of the step it took effect
    /// (`plant::payload`, When), whatever the decimation.
    Event,
    /// Every recorded period of a run with an online estimator (`[estimator]`); none without.
    Estimate,
}

/// Position, velocity and effort of a `sensor_msgs/JointState` from a sample.
pub type JointStateFill = fn(&StepSample) -> [Vector4<f64>; 3];
/// The values of a flat message from a sample, appended in field order.
pub type FlatFill = fn(&StepSample, &mut Vec<f64>);

/// What fills a channel's messages.
#[derive(Debug, Clone, Copy)]
pub enum Content {
    /// The run's URDF (`std_msgs/String`).
    Urdf,
    /// Every body's shape in its link frame ([`crate::record::scene`]).
    Scene,
    /// The URDF's transform tree at the sample's link poses ([`crate::record::tf`]).
    Tf,
    /// A `sensor_msgs/JointState` with these names.
    JointState {
        names: &'static [&'static str; 4],
        fill: JointStateFill,
    },
    /// The channel's [`Schema::Flat`] message.
    Flat(FlatFill),
    /// A plant event of the scenario ([`proto::PAYLOAD_EVENT`]), not a sample.
    Event,
}

/// One channel of the file.
#[derive(Debug, Clone, Copy)]
pub struct Channel {
    pub topic: &'static str,
    pub schema: Schema,
    /// The message encoding: `cdr` (schema `ros2msg`) or `protobuf`.
    pub encoding: &'static str,
    pub cadence: Cadence,
    pub content: Content,
    /// The channel's `description` metadata.
    pub description: &'static str,
}

/// True when the sample carries a controller output (the final sample of a run does not).
pub fn acted(c: &ControlOutput) -> bool {
    c.kp != Vector4::zeros() || c.jacobian_condition != 0.0
}

const STRING: Schema = Schema::Ros2 {
    name: "std_msgs/msg/String",
    text: cdr::STRING_SCHEMA,
};
const JOINT_STATE: Schema = Schema::Ros2 {
    name: "sensor_msgs/msg/JointState",
    text: cdr::JOINT_STATE_SCHEMA,
};

const fn flat(
    topic: &'static str,
    message: FlatMessage,
    cadence: Cadence,
    fill: FlatFill,
    description: &'static str,
) -> Channel {
    Channel {
        topic,
        schema: Schema::Flat(message),
        encoding: "protobuf",
        cadence,
        content: Content::Flat(fill),
        description,
    }
}

/// Every channel of a run, in the order they are registered and written within a period.
pub const CHANNELS: [Channel; 17] = [
    Channel {
        topic: "/robot_description",
        schema: STRING,
        encoding: "cdr",
        cadence: Cadence::Once,
        content: Content::Urdf,
        description: "the URDF generated from models/robot.toml (Rerun draws it)",
    },
    Channel {
        topic: "/scene",
        schema: Schema::Foxglove(FoxgloveType::SceneUpdate),
        encoding: "protobuf",
        cadence: Cadence::Every(SCENE_PERIOD_NS),
        content: Content::Scene,
        description: "each body's shape in its link frame, frame-locked (Foxglove 3D)",
    },
    Channel {
        topic: "/tf",
        schema: Schema::Foxglove(FoxgloveType::FrameTransforms),
        encoding: "protobuf",
        cadence: Cadence::Period,
        content: Content::Tf,
        description: "the URDF's transform tree: every link's pose in its URDF parent link \
                      (parent_frame_id = parent link, child_frame_id = link), rooted at base",
    },
    Channel {
        topic: "/joint_states",
        schema: JOINT_STATE,
        encoding: "cdr",
        cadence: Cadence::Period,
        content: Content::JointState {
            names: &JOINT_NAMES,
            // Effort: the force commanded for this period, or (final sample) the one last applied.
            fill: |s| {
                let t = &s.telemetry;
                let effort = if acted(&s.control) {
                    s.control.tau
                } else {
                    t.tau
                };
                [t.q, t.qd, effort]
            },
        },
        description: "limb lengths q (m), rates (m/s), actuator forces (N) of central, leg1..3",
    },
    flat(
        "/state/desired",
        proto::REFERENCE,
        Cadence::Period,
        |s, v| {
            let r = &s.reference;
            v.extend_from_slice(r.x.as_slice());
            v.extend_from_slice(r.xd.as_slice());
            v.extend_from_slice(r.xdd.as_slice());
        },
        "reference x_d, x_dot_d, x_ddot_d (m, rad, /s, /s^2)",
    ),
    flat(
        "/state/actual",
        proto::PLATFORM_STATE,
        Cadence::Period,
        |s, v| {
            v.extend_from_slice(s.state.x.as_slice());
            v.extend_from_slice(s.state.xd.as_slice());
        },
        "measured platform state x, x_dot (m, rad, m/s, rad/s)",
    ),
    flat(
        "/control/error",
        proto::TRACKING_ERROR,
        Cadence::Period,
        |s, v| {
            v.extend_from_slice(s.error.as_slice());
            v.extend_from_slice(s.error_rate.as_slice());
        },
        "tracking error e = x_d - x and its rate",
    ),
    flat(
        "/control/tau",
        proto::ACTUATOR_FORCES,
        Cadence::Control,
        |s, v| {
            v.extend_from_slice(s.control.tau.as_slice());
            v.push(f64::from(u8::from(s.control.saturated)));
        },
        "actuator forces commanded for the period starting at the timestamp (N), held over it",
    ),
    flat(
        "/control/gains",
        proto::GAINS,
        Cadence::Control,
        |s, v| {
            v.extend_from_slice(s.control.kp.as_slice());
            v.extend_from_slice(s.control.kd.as_slice());
        },
        "PD gains in force per axis",
    ),
    flat(
        "/diagnostics",
        proto::DIAGNOSTICS,
        Cadence::Control,
        |s, v| {
            v.push(s.control.jacobian_condition);
            v.push(s.telemetry.closure_error);
        },
        "cond(J) at the measured pose and the plant's loop-closure error (m)",
    ),
    flat(
        "/plant/disturbance",
        proto::WRENCH,
        Cadence::Period,
        |s, v| v.extend_from_slice(s.telemetry.disturbance.as_slice()),
        "disturbance wrench at A0 (N, N m) applied over the period that ended at the timestamp",
    ),
    flat(
        "/plant/friction",
        proto::LIMB_FORCES,
        Cadence::Period,
        |s, v| v.extend_from_slice(s.telemetry.friction.as_slice()),
        "prismatic friction force along each limb over the period that ended (N)",
    ),
    flat(
        "/estimate/parameters",
        proto::ESTIMATE_PARAMETERS,
        Cadence::Estimate,
        |s, v| {
            let e = s.estimate.unwrap_or_default();
            v.push(e.mass);
            v.extend_from_slice(&e.com);
            v.extend_from_slice(&e.coulomb);
            v.extend_from_slice(&e.viscous);
            v.push(e.mass_std);
            v.extend_from_slice(&e.com_std);
            v.extend_from_slice(&e.coulomb_std);
            v.extend_from_slice(&e.viscous_std);
            v.push(f64::from(u8::from(e.handed_on)));
        },
        "online estimate: platform mass (kg), centre of mass (m, platform frame), per-limb \
         Coulomb (N) and viscous (N s/m) friction, their standard deviations, handed_on",
    ),
    flat(
        "/estimate/residual",
        proto::LIMB_FORCES,
        Cadence::Estimate,
        |s, v| v.extend_from_slice(&s.estimate.unwrap_or_default().residual),
        "online estimator: filtered measured force minus the model's before the update (N)",
    ),
    // Rerun plots JointState series by name but not protobuf fields: the tracking error and the
    // gains are also written in that form (decimated) so Rerun shows them with no setup.
    Channel {
        topic: "/plots/tracking_error",
        schema: JOINT_STATE,
        encoding: "cdr",
        cadence: Cadence::ControlEvery(PLOT_PERIOD_NS),
        content: Content::JointState {
            names: &AXIS_NAMES,
            fill: |s| {
                let c = &s.control;
                let feedback = c.kp.component_mul(&s.error) + c.kd.component_mul(&s.error_rate);
                [s.error, s.error_rate, feedback]
            },
        },
        description: "for Rerun's automatic plots, per axis: position = e, velocity = e_dot, \
                      effort = the PD feedback Kp e + Kd e_dot (Eq. 43); decimated",
    },
    Channel {
        topic: "/plots/gains",
        schema: JOINT_STATE,
        encoding: "cdr",
        cadence: Cadence::ControlEvery(PLOT_PERIOD_NS),
        content: Content::JointState {
            names: &AXIS_NAMES,
            fill: |s| {
                let c = &s.control;
                let zeta = c.kd.zip_map(&c.kp, |kd, kp| kd / (2.0 * kp.sqrt()));
                [c.kp, c.kd, zeta]
            },
        },
        description: "for Rerun's automatic plots, per axis: position = Kp, velocity = Kd, \
                      effort = the damping ratio Kd / (2 sqrt Kp) of Eq. 44; decimated",
    },
    Channel {
        topic: "/events",
        schema: Schema::Flat(proto::PAYLOAD_EVENT),
        encoding: "protobuf",
        cadence: Cadence::Event,
        content: Content::Event,
        description:
            "each plant event ([[event]]) at the step it took effect: the scenario's \
                      time (s), the payload mass (kg) and position (m, platform frame) from then on",
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows `| `topic` | `schema` | encoding | ... |` of a markdown table (in a `//!` doc
    /// or a plain file), as (topic, schema, encoding).
    fn doc_rows(text: &str) -> Vec<(String, String, String)> {
        text.lines()
            .map(|l| l.trim_start_matches("//!").trim())
            .filter(|l| l.starts_with("| `/"))
            .map(|l| {
                let cells: Vec<&str> = l.split('|').map(|c| c.trim().trim_matches('`')).collect();
                (cells[1].into(), cells[2].into(), cells[3].into())
            })
            .collect()
    }

    fn table() -> Vec<(String, String, String)> {
        CHANNELS
            .iter()
            .map(|c| (c.topic.into(), c.schema.name(), c.encoding.into()))
            .collect()
    }

    #[test]
    fn the_documented_channel_tables_are_the_channel_table() {
        assert_eq!(
            doc_rows(include_str!("../mod.rs")),
            table(),
            "src/record/mod.rs"
        );
        assert_eq!(
            doc_rows(include_str!("../../../docs/viewing.md")),
            table(),
            "docs/viewing.md"
        );
    }

    #[test]
    fn rows_are_consistent() {
        for c in &CHANNELS {
            // cdr messages have ros2msg schemas; protobuf messages protobuf schemas.
            let schema_encoding = match c.encoding {
                "cdr" => "ros2msg",
                other => other,
            };
            assert_eq!(c.schema.encoding(), schema_encoding, "{}", c.topic);
            assert!(!c.description.is_empty() && !c.schema.data().is_empty());
            let fits = matches!(
                (c.schema, c.content),
                (Schema::Flat(_), Content::Flat(_) | Content::Event)
                    | (
                        Schema::Ros2 { .. },
                        Content::Urdf | Content::JointState { .. }
                    )
                    | (Schema::Foxglove(FoxgloveType::SceneUpdate), Content::Scene)
                    | (Schema::Foxglove(FoxgloveType::FrameTransforms), Content::Tf)
            );
            assert!(fits, "{}: content does not fit the schema", c.topic);
        }
        let mut topics: Vec<_> = CHANNELS.iter().map(|c| c.topic).collect();
        topics.sort();
        topics.dedup();
        assert_eq!(topics.len(), CHANNELS.len(), "a topic appears twice");
    }

    #[test]
    fn flat_fills_give_one_value_per_field() {
        let sample = StepSample {
            t: 0.0,
            reference: Default::default(),
            state: Default::default(),
            error: Vector4::zeros(),
            error_rate: Vector4::zeros(),
            control: Default::default(),
            telemetry: Default::default(),
            link_poses: None,
            estimate: None,
        };
        for c in &CHANNELS {
            if let (Schema::Flat(m), Content::Flat(fill)) = (c.schema, c.content) {
                let mut v = Vec::new();
                fill(&sample, &mut v);
                assert_eq!(v.len(), m.len(), "{}", c.topic);
            }
        }
    }
}
