//! A study whose robots are drawn from `report.json` (`robot_from`), run through the CLI (the
//! including test crate has the `twin_cli` module).

use std::path::Path;

/// The study of one controller (CTC) on `plant`, `samples` robots drawn from `dir/report.json`,
/// `duration` seconds each, written as `dir/study.toml` and run into `dir/<out>`; its
/// results.csv.
pub fn study_from_report(
    dir: &Path,
    out: &str,
    seed: u64,
    plant: &str,
    samples: usize,
    duration: f64,
) -> String {
    let config = dir.join("study.toml");
    std::fs::write(
        &config,
        format!(
            "name = \"from-report\"\nseed = {seed}\nrobot_from = \"report.json\"\n\
             controllers = [\"ctc\"]\nplants = [\"{plant}\"]\nsamples = {samples}\n\n\
             [scenario]\nduration = {duration:?}\n"
        ),
    )
    .unwrap();
    let (c, o) = (
        config.display().to_string(),
        dir.join(out).display().to_string(),
    );
    crate::twin_cli::twin(&["study", "--config", &c, "--out", &o, "--no-mcap"]);
    std::fs::read_to_string(dir.join(out).join("results.csv")).unwrap()
}
