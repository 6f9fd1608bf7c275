//! Scenario files that build on another (`base = "other.toml"`) through the CLI: a run records
//! the resolved scenario, and a study's base may itself have a base.

use upsps_twin::record::inspect::read_run;
use upsps_twin::run::scenario::Scenario;

#[path = "support/twin_cli.rs"]
mod twin_cli;

/// `upsps-twin args` run in `dir`.
fn twin(dir: &std::path::Path, args: &[&str]) {
    twin_cli::twin_in(Some(dir), args);
}

#[test]
fn a_run_records_the_resolved_scenario_and_a_study_reads_a_chain_of_bases() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("lab")).unwrap();
    std::fs::write(
        d.join("lab/short.toml"),
        "name = \"short\"\nduration = 0.5\n[mismatch]\nleg_mass_scale = 1.1\n",
    )
    .unwrap();
    let own = "base = \"lab/short.toml\"\nmismatch.platform_mass_scale = 1.2\n";
    std::fs::write(d.join("heavy.toml"), own).unwrap();
    twin(
        d,
        &["simulate", "--scenario", "heavy.toml", "--out", "run.mcap"],
    );
    let r = read_run(&std::fs::read(d.join("run.mcap")).unwrap());
    let meta = r.metadata("scenario").unwrap();
    assert_eq!(meta["source_toml"], own);
    let resolved = Scenario::from_toml_str(&meta["resolved_toml"], "resolved_toml").unwrap();
    assert_eq!(resolved, Scenario::load(&d.join("heavy.toml")).unwrap());
    assert_eq!(
        (
            resolved.name.as_str(),
            resolved.duration,
            resolved.mismatch.platform_mass_scale,
            resolved.mismatch.leg_mass_scale
        ),
        ("short", 0.5, 1.2, 1.1)
    );

    // A study whose base has a base: the resolved base is stored, and the runs use it.
    std::fs::write(
        d.join("study.toml"),
        "name = \"chain\"\nseed = 1\nbase = \"heavy.toml\"\n[[factors]]\n\
         key = \"friction.coulomb\"\ngrid = [0.0, 1.0]\n",
    )
    .unwrap();
    twin(
        d,
        &[
            "study",
            "--config",
            "study.toml",
            "--out",
            "st",
            "--no-mcap",
        ],
    );
    let stored = std::fs::read_to_string(d.join("st/resolved/base.toml")).unwrap();
    let stored = Scenario::from_toml_str(&stored, "base.toml").unwrap();
    assert_eq!(stored, resolved);
    let table = std::fs::read_to_string(d.join("st/results.csv")).unwrap();
    assert_eq!(table.lines().count(), 3, "{table}");
}
