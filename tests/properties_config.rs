//! Damaged scenario, robot and study files (see `support/mutate.rs`) never panic: each either
//! loads or gives one line that names the file and the key (or, for malformed TOML, the byte).
//! Through the library's parse-and-validate functions, which are what every command calls.

#[path = "support/mutate.rs"]
mod mutate;

use proptest::prelude::*;

use upsps_twin::config::ConfigError;
use upsps_twin::experiments::study::resolved::Resolved;
use upsps_twin::experiments::study::Study;
use upsps_twin::robot::params::DEFAULT_ROBOT_TOML;
use upsps_twin::robot::RobotParams;
use upsps_twin::run::scenario::{Scenario, DEFAULT_SCENARIO_TOML};

const SMOKE_STUDY: &str = include_str!("../models/studies/smoke.toml");
const MC_STUDY: &str = include_str!("../models/studies/monte_carlo.toml");

/// A refusal is one line, names `origin`, and says where: a field or a byte offset.
fn one_line_naming_a_key<T>(r: Result<T, ConfigError>, origin: &str) -> Result<(), TestCaseError> {
    let Err(e) = r else { return Ok(()) };
    let msg = e.to_string();
    prop_assert!(!msg.contains('\n'), "more than one line: {msg:?}");
    prop_assert!(msg.starts_with(origin), "does not name the file: {msg}");
    match &e {
        ConfigError::Invalid { field, .. } => prop_assert!(!field.is_empty(), "{msg}"),
        ConfigError::Parse { msg: m, .. } => prop_assert!(
            m.contains("(at line") || m.contains('`'),
            "names neither a key nor a place: {msg}"
        ),
        ConfigError::Refused { msg: m, .. } => prop_assert!(!m.is_empty(), "{msg}"),
        ConfigError::Io { .. } => prop_assert!(false, "no file was read: {msg}"),
    }
    Ok(())
}

/// A study whose base and robot are the embedded ones.
fn resolved(study: &str) -> Resolved {
    Resolved {
        study: study.to_string(),
        base: None,
        robot: DEFAULT_ROBOT_TOML.to_string(),
        robot_from: None,
    }
}

/// Every case is drawn from this seed: the same cases on every run.
const SEED: u64 = 1;

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    #[test]
    fn damaged_scenarios_load_or_name_a_key((_m, text) in mutate::damaged(DEFAULT_SCENARIO_TOML)) {
        let text = String::from_utf8_lossy(&text);
        one_line_naming_a_key(Scenario::from_toml_str(&text, "s.toml"), "s.toml")?;
    }

    #[test]
    fn damaged_robots_load_or_name_a_key((_m, text) in mutate::damaged(DEFAULT_ROBOT_TOML)) {
        let text = String::from_utf8_lossy(&text);
        one_line_naming_a_key(RobotParams::from_toml_str(&text, "r.toml"), "r.toml")?;
    }

    #[test]
    fn damaged_grid_studies_load_or_name_a_key((_m, text) in mutate::damaged(SMOKE_STUDY)) {
        let text = String::from_utf8_lossy(&text);
        one_line_naming_a_key(Study::from_resolved(resolved(&text), "st.toml"), "st.toml")?;
    }

    #[test]
    fn damaged_monte_carlo_studies_load_or_name_a_key((_m, text) in mutate::damaged(MC_STUDY)) {
        let text = String::from_utf8_lossy(&text);
        one_line_naming_a_key(Study::from_resolved(resolved(&text), "st.toml"), "st.toml")?;
    }
}

/// The damage bites: over a fixed stream of mutated scenarios, some still load, most are
/// refused, and many refusals are range checks naming a field (not only TOML syntax).
#[test]
fn the_mutations_reach_the_range_checks() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = mutate::damaged(DEFAULT_SCENARIO_TOML);
    let (mut loaded, mut syntax, mut range) = (0, 0, 0);
    for _ in 0..400 {
        let (_, text) = strategy.new_tree(&mut runner).unwrap().current();
        match Scenario::from_toml_str(&String::from_utf8_lossy(&text), "s.toml") {
            Ok(_) => loaded += 1,
            Err(ConfigError::Invalid { .. }) => range += 1,
            Err(_) => syntax += 1,
        }
    }
    assert!(
        loaded > 20 && syntax > 50 && range > 5,
        "loaded {loaded}, malformed {syntax}, out of range {range}"
    );
}
