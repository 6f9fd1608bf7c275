//! The shipped Foxglove layout (models/foxglove_layout.json) against the recording's channel
//! list (models/channels.json, generated from the recorder's table and kept fresh by
//! tests/models_fresh.rs): every panel is placed once, and every topic and plotted field it
//! names is one the recording writes.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde_json::Value;

fn read_json(file: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(file);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: cannot read: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// topic -> the field names of its message (empty for messages without a field list).
fn channels() -> BTreeMap<String, BTreeSet<String>> {
    read_json("channels.json")["channels"]
        .as_array()
        .expect("channels.json: `channels` is a list")
        .iter()
        .map(|c| {
            let fields = c["fields"]
                .as_array()
                .map(|f| f.iter().map(|n| n.as_str().unwrap().to_string()).collect())
                .unwrap_or_default();
            (c["topic"].as_str().unwrap().to_string(), fields)
        })
        .collect()
}

fn placed(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        _ => {
            placed(&node["first"], out);
            placed(&node["second"], out);
        }
    }
}

#[test]
fn every_configured_panel_is_placed_once() {
    let layout = read_json("foxglove_layout.json");
    let mut ids = Vec::new();
    placed(&layout["layout"], &mut ids);
    ids.sort();
    let configured: Vec<String> = layout["configById"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(ids, configured);
}

#[test]
fn the_layout_names_only_recorded_topics_and_fields() {
    let channels = channels();
    let layout = read_json("foxglove_layout.json");
    let mut n_paths = 0;
    for (id, cfg) in layout["configById"].as_object().unwrap() {
        for topic in cfg["topics"].as_object().into_iter().flat_map(|t| t.keys()) {
            assert!(
                channels.contains_key(topic),
                "{id}: topic {topic} is not recorded"
            );
        }
        for p in cfg["paths"].as_array().into_iter().flatten() {
            let value = p["value"].as_str().unwrap();
            let (topic, field) = value.split_once('.').unwrap_or((value, ""));
            let fields = channels
                .get(topic)
                .unwrap_or_else(|| panic!("{id}: {value}: topic {topic} is not recorded"));
            assert!(
                fields.contains(field),
                "{id}: {value}: {topic} has no field `{field}` (it has {fields:?})"
            );
            n_paths += 1;
        }
    }
    assert!(n_paths >= 20, "only {n_paths} plotted paths");
}
