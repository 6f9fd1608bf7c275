//! The committed models/upsps.urdf and models/upsps.xml are what `upsps-twin models` writes from
//! models/robot.toml, and models/channels.json is the recorder's channel table; after editing
//! robot.toml, a generator or the table, run `cargo run --release -- models` and commit the
//! result.

use std::path::Path;

use upsps_twin::export::{mjcf::mjcf, urdf::urdf, MJCF_FILE, URDF_FILE};
use upsps_twin::record::mcap::{channels_json, CHANNELS_FILE};
use upsps_twin::robot::RobotParams;

fn check(file: &str, generated: &str) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let path = dir.join(file);
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: cannot read ({e}); run `cargo run --release -- models`",
            path.display()
        )
    });
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map(|i| i + 1)
            .unwrap_or(committed.lines().count().min(generated.lines().count()) + 1);
        panic!(
            "models/{file} is stale (first difference at line {line}): run `cargo run --release -- models` and commit it"
        );
    }
}

fn params() -> RobotParams {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/robot.toml");
    RobotParams::load(&path).expect("models/robot.toml is valid")
}

#[test]
fn committed_urdf_is_fresh() {
    check(URDF_FILE, &urdf(&params()));
}

#[test]
fn committed_mjcf_is_fresh() {
    check(MJCF_FILE, &mjcf(&params()));
}

#[test]
fn committed_channel_list_is_fresh() {
    check(CHANNELS_FILE, &channels_json());
}
