//! The twin's own protobuf messages: flat records of named scalars with a leading
//! `google.protobuf.Timestamp timestamp` (the Foxglove convention), so that Foxglove and Rerun
//! decode them from the schema stored in the file and a plot can name `z`, `phi_x`, `tau1`...
//!
//! Each message type is described once, as a [`FlatMessage`] (a name and a field list); both
//! the schema (a serialised `FileDescriptorSet`) and the encoder are derived from that one
//! description, so they cannot drift apart. Encoding writes into a reused buffer: no allocation.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use crate::robot::names::{AXIS_NAMES, JOINT_NAMES};

/// The protobuf package of the twin's messages.
pub const PACKAGE: &str = "upsps";

/// Scalar field kinds the flat messages use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Double,
    Bool,
}

/// A run of fields of one kind, named `prefix + name + suffix` for each of `names`: e.g. the
/// axes of [`AXIS_NAMES`] with the suffix `_dot`. Names come from [`crate::robot::names`].
#[derive(Debug, Clone, Copy)]
pub struct Fields {
    pub prefix: &'static str,
    pub names: &'static [&'static str],
    pub suffix: &'static str,
    pub kind: Kind,
}

const fn doubles(
    prefix: &'static str,
    names: &'static [&'static str],
    suffix: &'static str,
) -> Fields {
    Fields {
        prefix,
        names,
        suffix,
        kind: Kind::Double,
    }
}

/// One message type: `upsps.<name>` with field 1 = `timestamp`, then the fields of `fields`, in
/// order, as numbers 2, 3...
#[derive(Debug, Clone, Copy)]
pub struct FlatMessage {
    pub name: &'static str,
    pub fields: &'static [Fields],
}

const STATE_FIELDS: [Fields; 2] = [
    doubles("", &AXIS_NAMES, ""),
    doubles("", &AXIS_NAMES, "_dot"),
];

/// Measured platform state x, x_dot (m, rad, m/s, rad/s).
pub const PLATFORM_STATE: FlatMessage = FlatMessage {
    name: "PlatformState",
    fields: &STATE_FIELDS,
};
/// Reference x_d, x_dot_d, x_ddot_d.
pub const REFERENCE: FlatMessage = FlatMessage {
    name: "Reference",
    fields: &[
        doubles("", &AXIS_NAMES, ""),
        doubles("", &AXIS_NAMES, "_dot"),
        doubles("", &AXIS_NAMES, "_ddot"),
    ],
};
/// e = x_d - x and e_dot (same field names as the state).
pub const TRACKING_ERROR: FlatMessage = FlatMessage {
    name: "TrackingError",
    fields: &STATE_FIELDS,
};
/// Commanded actuator forces tau0..tau3 (N, one per limb in q order) and whether a force limit
/// clipped them.
pub const ACTUATOR_FORCES: FlatMessage = FlatMessage {
    name: "ActuatorForces",
    fields: &[
        doubles("tau", &["0", "1", "2", "3"], ""),
        Fields {
            prefix: "",
            names: &["saturated"],
            suffix: "",
            kind: Kind::Bool,
        },
    ],
};
/// PD gains per axis.
pub const GAINS: FlatMessage = FlatMessage {
    name: "Gains",
    fields: &[
        doubles("kp_", &AXIS_NAMES, ""),
        doubles("kd_", &AXIS_NAMES, ""),
    ],
};
/// Disturbance wrench at A0 [f_z (N), n_x, n_y, n_z (N m)].
pub const WRENCH: FlatMessage = FlatMessage {
    name: "Wrench",
    fields: &[doubles("", &["f_z", "n_x", "n_y", "n_z"], "")],
};
/// A force along each limb (N), fields named by [`JOINT_NAMES`].
pub const LIMB_FORCES: FlatMessage = FlatMessage {
    name: "LimbForces",
    fields: &[doubles("", &JOINT_NAMES, "")],
};
/// The online estimate (`[estimator]`): platform mass (kg), centre of mass (m, platform frame),
/// per-limb Coulomb (N) and viscous (N s/m) friction, their standard deviations, and whether
/// the controller runs on it.
pub const ESTIMATE_PARAMETERS: FlatMessage = FlatMessage {
    name: "EstimateParameters",
    fields: &[
        doubles("", &ESTIMATE_PLATFORM, ""),
        doubles("coulomb_", &JOINT_NAMES, ""),
        doubles("viscous_", &JOINT_NAMES, ""),
        doubles("", &ESTIMATE_PLATFORM, "_std"),
        doubles("coulomb_", &JOINT_NAMES, "_std"),
        doubles("viscous_", &JOINT_NAMES, "_std"),
        Fields {
            prefix: "",
            names: &["handed_on"],
            suffix: "",
            kind: Kind::Bool,
        },
    ],
};
const ESTIMATE_PLATFORM: [&str; 4] = ["mass", "com_x", "com_y", "com_z"];
/// cond(J) and the plant's loop-closure error (m).
pub const DIAGNOSTICS: FlatMessage = FlatMessage {
    name: "Diagnostics",
    fields: &[doubles(
        "",
        &["jacobian_condition", "loop_closure_error"],
        "",
    )],
};

/// A plant event (`[[event]]`): the scenario's time (s) and the payload from then on (kg; m,
/// platform frame). The message's timestamp is when it took effect.
pub const PAYLOAD_EVENT: FlatMessage = FlatMessage {
    name: "PayloadEvent",
    fields: &[doubles(
        "",
        &[
            "time",
            "payload_mass",
            "payload_x",
            "payload_y",
            "payload_z",
        ],
        "",
    )],
};

const TIMESTAMP_FILE: &str = "google/protobuf/timestamp.proto";

fn field(name: &str, number: i32, ty: Type, type_name: Option<&str>) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(Label::Optional as i32),
        r#type: Some(ty as i32),
        type_name: type_name.map(str::to_string),
        json_name: Some(name.into()),
        ..Default::default()
    }
}

fn timestamp_file() -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(TIMESTAMP_FILE.into()),
        package: Some("google.protobuf".into()),
        message_type: vec![DescriptorProto {
            name: Some("Timestamp".into()),
            field: vec![
                field("seconds", 1, Type::Int64, None),
                field("nanos", 2, Type::Int32, None),
            ],
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    }
}

impl FlatMessage {
    /// `upsps.<name>`: the MCAP schema name.
    pub fn full_name(&self) -> String {
        format!("{PACKAGE}.{}", self.name)
    }

    /// Number of scalar fields after the timestamp.
    pub fn len(&self) -> usize {
        self.fields.iter().map(|f| f.names.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kind of each scalar field, in order (no allocation).
    fn kinds(&self) -> impl Iterator<Item = Kind> + '_ {
        self.fields
            .iter()
            .flat_map(|f| std::iter::repeat_n(f.kind, f.names.len()))
    }

    /// Each scalar field's name and kind, in order.
    pub fn field_names(&self) -> Vec<(String, Kind)> {
        self.fields
            .iter()
            .flat_map(|f| {
                f.names
                    .iter()
                    .map(move |n| (format!("{}{n}{}", f.prefix, f.suffix), f.kind))
            })
            .collect()
    }

    /// The serialised `FileDescriptorSet` (MCAP schema encoding `protobuf`).
    pub fn schema(&self) -> Vec<u8> {
        let mut fields = vec![field(
            "timestamp",
            1,
            Type::Message,
            Some(".google.protobuf.Timestamp"),
        )];
        for (i, (name, kind)) in self.field_names().iter().enumerate() {
            let ty = match kind {
                Kind::Double => Type::Double,
                Kind::Bool => Type::Bool,
            };
            fields.push(field(name, i as i32 + 2, ty, None));
        }
        let file = FileDescriptorProto {
            name: Some(format!("{PACKAGE}/{}.proto", self.name)),
            package: Some(PACKAGE.into()),
            dependency: vec![TIMESTAMP_FILE.into()],
            message_type: vec![DescriptorProto {
                name: Some(self.name.into()),
                field: fields,
                ..Default::default()
            }],
            syntax: Some("proto3".into()),
            ..Default::default()
        };
        FileDescriptorSet {
            file: vec![timestamp_file(), file],
        }
        .encode_to_vec()
    }

    /// Encodes one message into `buf` (cleared first). `values` holds one number per field, in
    /// order; a `Bool` field is true when its value is non-zero. Every field is written, zeros
    /// included, so a reader never has to guess a default.
    pub fn encode(&self, stamp_ns: u64, values: &[f64], buf: &mut Vec<u8>) {
        debug_assert_eq!(values.len(), self.len(), "{}", self.name);
        buf.clear();
        // Field 1: Timestamp { seconds = 1 (varint), nanos = 2 (varint) }, length-delimited.
        let secs = stamp_ns / 1_000_000_000;
        let nanos = stamp_ns % 1_000_000_000;
        let inner_len = 2 + varint_len(secs) + varint_len(nanos);
        buf.push((1 << 3) | 2);
        put_varint(buf, inner_len as u64);
        buf.push(1 << 3);
        put_varint(buf, secs);
        buf.push(2 << 3);
        put_varint(buf, nanos);
        for (i, (kind, v)) in self.kinds().zip(values).enumerate() {
            let number = i as u64 + 2;
            match kind {
                Kind::Double => {
                    put_varint(buf, (number << 3) | 1); // wire type 1: 64-bit
                    buf.extend_from_slice(&v.to_le_bytes());
                }
                Kind::Bool => {
                    put_varint(buf, number << 3); // wire type 0: varint
                    buf.push(u8::from(*v != 0.0));
                }
            }
        }
    }
}

fn varint_len(mut v: u64) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand encoder agrees with prost's on a message of the same shape.
    #[derive(Clone, PartialEq, prost::Message)]
    struct Ts {
        #[prost(int64, tag = "1")]
        seconds: i64,
        #[prost(int32, tag = "2")]
        nanos: i32,
    }
    #[derive(Clone, PartialEq, prost::Message)]
    struct Forces {
        #[prost(message, optional, tag = "1")]
        timestamp: Option<Ts>,
        #[prost(double, tag = "2")]
        tau0: f64,
        #[prost(double, tag = "3")]
        tau1: f64,
        #[prost(double, tag = "4")]
        tau2: f64,
        #[prost(double, tag = "5")]
        tau3: f64,
        #[prost(bool, tag = "6")]
        saturated: bool,
    }

    #[test]
    fn encoding_decodes_with_prost() {
        let mut buf = Vec::new();
        let stamp = 1_717_200_000_123_456_789u64;
        ACTUATOR_FORCES.encode(stamp, &[1.5, -2.0, 0.0, 1e-300, 1.0], &mut buf);
        let m = Forces::decode(buf.as_slice()).unwrap();
        assert_eq!(m.timestamp.as_ref().unwrap().seconds, 1_717_200_000);
        assert_eq!(m.timestamp.as_ref().unwrap().nanos, 123_456_789);
        assert_eq!((m.tau0, m.tau1, m.tau2, m.tau3), (1.5, -2.0, 0.0, 1e-300));
        assert!(m.saturated);
    }

    #[test]
    fn field_names_are_built_from_the_robot_names() {
        let names = |m: FlatMessage| -> Vec<String> {
            m.field_names().into_iter().map(|(n, _)| n).collect()
        };
        assert_eq!(
            names(REFERENCE),
            [
                "z",
                "phi_x",
                "phi_y",
                "phi_z",
                "z_dot",
                "phi_x_dot",
                "phi_y_dot",
                "phi_z_dot",
                "z_ddot",
                "phi_x_ddot",
                "phi_y_ddot",
                "phi_z_ddot"
            ]
        );
        assert_eq!(names(TRACKING_ERROR), names(PLATFORM_STATE));
        assert_eq!(names(PLATFORM_STATE).len(), 8);
        assert_eq!(
            names(ACTUATOR_FORCES),
            ["tau0", "tau1", "tau2", "tau3", "saturated"]
        );
        assert_eq!(names(LIMB_FORCES), ["central", "leg1", "leg2", "leg3"]);
        assert_eq!(names(GAINS)[4], "kd_z");
        assert_eq!(ACTUATOR_FORCES.len(), 5);
        assert_eq!(ACTUATOR_FORCES.field_names()[4].1, Kind::Bool);
    }

    #[test]
    fn schema_names_every_field() {
        let set = FileDescriptorSet::decode(GAINS.schema().as_slice()).unwrap();
        let msg = &set.file[1].message_type[0];
        assert_eq!(set.file[1].package.as_deref(), Some("upsps"));
        assert_eq!(msg.field.len(), GAINS.len() + 1);
        assert_eq!(msg.field[1].name.as_deref(), Some("kp_z"));
        assert_eq!(msg.field[8].name.as_deref(), Some("kd_phi_z"));
        assert_eq!(msg.field[8].number, Some(9));
    }
}
