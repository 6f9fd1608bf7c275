//! The channel table ([`CHANNELS`]) as JSON, written by `upsps-twin models` to
//! `models/channels.json` (a test fails when the committed copy is stale). The Python read-back
//! checks and the Foxglove layout test read the channel list from that file, so the table here
//! stays its one home.

use serde::Serialize;

use super::channels::{Cadence, Content, Schema, CHANNELS};

/// The file name inside the models directory.
pub const CHANNELS_FILE: &str = "channels.json";

/// One row of the file (the field order is the file's).
#[derive(Serialize)]
struct Row {
    topic: &'static str,
    schema: String,
    schema_encoding: &'static str,
    message_encoding: &'static str,
    cadence: &'static str,
    interval_ns: Option<u64>,
    fields: Option<Vec<String>>,
    description: &'static str,
}

#[derive(Serialize)]
struct File {
    channels: Vec<Row>,
}

/// Every channel, in table order: topic, schema name and encoding, message encoding, cadence
/// (with its interval in simulated ns where it has one), the message's field names (flat
/// messages) or the `JointState` names, and the description. Pretty-printed, newline-terminated.
pub fn channels_json() -> String {
    let channels = CHANNELS
        .iter()
        .map(|c| {
            let (cadence, interval_ns) = match c.cadence {
                Cadence::Once => ("once", None),
                Cadence::Every(ns) => ("every", Some(ns)),
                Cadence::Period => ("period", None),
                Cadence::Control => ("control", None),
                Cadence::ControlEvery(ns) => ("control", Some(ns)),
                Cadence::Event => ("event", None),
                Cadence::Estimate => ("estimate", None),
            };
            let fields: Option<Vec<String>> = match (c.schema, c.content) {
                (Schema::Flat(m), _) => Some(m.field_names().into_iter().map(|f| f.0).collect()),
                (_, Content::JointState { names, .. }) => {
                    Some(names.iter().map(|n| n.to_string()).collect())
                }
                _ => None,
            };
            Row {
                topic: c.topic,
                schema: c.schema.name(),
                schema_encoding: c.schema.encoding(),
                message_encoding: c.encoding,
                cadence,
                interval_ns,
                fields,
                description: c.description,
            }
        })
        .collect();
    let mut text =
        serde_json::to_string_pretty(&File { channels }).expect("a JSON value serialises");
    text.push('\n');
    text
}
