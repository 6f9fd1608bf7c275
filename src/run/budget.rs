//! The resource budget of one run, estimated before it starts: control and plant steps, the
//! memory of every buffer sized from the scenario, and the bytes of its MCAP. A run that does
//! not fit is refused naming the key and the bound, instead of panicking on a buffer size,
//! aborting on an allocation or filling a disk (docs/model.md, Checks).
//!
//! Every estimate is an f64 (no integer can overflow on the way); the limits are the constants
//! below, one per limit.

use crate::config::{Checker, ConfigError};
use crate::run::scenario::{PlantKind, Scenario};

/// Most control periods of one run (duration / control_period).
pub const MAX_CONTROL_STEPS: f64 = 1e8;
/// Most plant steps of one run (control periods x the plant's sub-steps).
pub const MAX_PLANT_STEPS: f64 = 1e9;
/// Most memory of the buffers sized from the scenario (bytes).
pub const MAX_MEMORY_BYTES: f64 = 4e9;
/// Default bound of a run's MCAP, estimated before compression (bytes); `--max-mcap-bytes`
/// changes it.
pub const DEFAULT_MAX_MCAP_BYTES: f64 = 20e9;

/// Bytes per sample of the disturbance noise at its peak: the [f_z, n_x, n_y, n_z] grid
/// (4 x f64) and, while it is drawn, one channel's white and filtered samples (2 x f64).
const DISTURBANCE_BYTES_PER_SAMPLE: f64 = 48.0;

/// What a run keeps besides its plant and controller, as the caller knows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// Bytes kept in memory per recorded period (an in-memory series: `compare` keeps one per
    /// run; 0 when nothing is kept).
    pub kept_bytes_per_period: f64,
    /// Estimated bytes of the MCAP the run writes (0 when it writes none).
    pub mcap_bytes: f64,
}

/// One run's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    pub control_steps: f64,
    pub plant_steps: f64,
    /// Periods the recorder sees: every `record.decimation`-th and the final one.
    pub recorded_periods: f64,
    /// Bytes of the buffers sized from the scenario.
    pub memory_bytes: f64,
    pub mcap_bytes: f64,
}

impl Budget {
    /// The estimate of one run of `scenario` with `outputs`.
    pub fn of(scenario: &Scenario, outputs: &Outputs) -> Self {
        let control_steps = (scenario.duration / scenario.control_period).round();
        let substeps = match scenario.plant.kind {
            PlantKind::Analytic => scenario.plant.substeps,
            PlantKind::Rapier => scenario.rapier.substeps,
        } as f64;
        let recorded_periods = (control_steps / scenario.record.decimation as f64).ceil() + 1.0;
        let noise_samples = (scenario.duration / scenario.control_period).ceil() + 2.0;
        let disturbance = if scenario.disturbance.enabled {
            noise_samples * DISTURBANCE_BYTES_PER_SAMPLE
        } else {
            0.0
        };
        Self {
            control_steps,
            plant_steps: control_steps * substeps,
            recorded_periods,
            memory_bytes: disturbance + recorded_periods * outputs.kept_bytes_per_period,
            mcap_bytes: outputs.mcap_bytes,
        }
    }

    /// Refuses a run over a limit, naming the key of `origin` that sets it and the bound.
    pub fn check(
        &self,
        scenario: &Scenario,
        origin: &str,
        max_mcap_bytes: f64,
    ) -> Result<(), ConfigError> {
        let c = Checker::new(origin);
        if over(self.control_steps, MAX_CONTROL_STEPS) {
            return Err(c.invalid(
                "control_period",
                format!(
                    "gives {:.3e} control steps; at most {MAX_CONTROL_STEPS:e} \
                     (duration / control_period)",
                    self.control_steps
                ),
            ));
        }
        if over(self.plant_steps, MAX_PLANT_STEPS) {
            let key = match scenario.plant.kind {
                PlantKind::Analytic => "plant.substeps",
                PlantKind::Rapier => "rapier.substeps",
            };
            return Err(c.invalid(
                key,
                format!(
                    "gives {:.3e} plant steps; at most {MAX_PLANT_STEPS:e} \
                     (duration / control_period x substeps)",
                    self.plant_steps
                ),
            ));
        }
        if over(self.memory_bytes, MAX_MEMORY_BYTES) {
            return Err(c.invalid(
                "control_period",
                format!(
                    "needs {} of buffers (disturbance noise, kept series); at most {}",
                    bytes_text(self.memory_bytes),
                    bytes_text(MAX_MEMORY_BYTES)
                ),
            ));
        }
        if over(self.mcap_bytes, max_mcap_bytes) {
            return Err(c.invalid(
                "control_period",
                format!(
                    "gives an MCAP of about {} before compression; at most {} (raise \
                     record.decimation, or the bound with --max-mcap-bytes)",
                    bytes_text(self.mcap_bytes),
                    bytes_text(max_mcap_bytes)
                ),
            ));
        }
        Ok(())
    }
}

/// Above the bound, or not a number at all.
fn over(v: f64, bound: f64) -> bool {
    v.is_nan() || v > bound
}

/// Bytes as a user reads them: `58.0 GB`, `512.0 kB`.
pub fn bytes_text(b: f64) -> String {
    let units = [(1e12, "TB"), (1e9, "GB"), (1e6, "MB"), (1e3, "kB")];
    match units.iter().find(|(u, _)| b >= *u) {
        Some((u, name)) if b.is_finite() => format!("{:.1} {name}", b / u),
        _ if b.is_finite() => format!("{b:.0} B"),
        _ => format!("{b} B"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Scenario {
        Scenario::from_toml_str(text, "s.toml").unwrap()
    }

    fn refusal(s: &Scenario, outputs: &Outputs, max_mcap: f64) -> String {
        Budget::of(s, outputs)
            .check(s, "s.toml", max_mcap)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn the_paper_run_fits_and_its_figures_follow_from_the_scenario() {
        let s = Scenario::default();
        let b = Budget::of(&s, &Outputs::default());
        assert_eq!((b.control_steps, b.plant_steps), (1e4, 1e4));
        assert_eq!(b.recorded_periods, 1e4 + 1.0);
        assert_eq!(b.memory_bytes, (1e4 + 2.0) * DISTURBANCE_BYTES_PER_SAMPLE);
        b.check(&s, "s.toml", DEFAULT_MAX_MCAP_BYTES).unwrap();
    }

    #[test]
    fn each_limit_names_its_key_and_bound() {
        // 1e-300 s: 1e301 steps, as an f64 (no usize overflow on the way).
        let s = scenario("control_period = 1e-300\n");
        let e = refusal(&s, &Outputs::default(), DEFAULT_MAX_MCAP_BYTES);
        assert!(
            e.starts_with(
                "s.toml: field `control_period` gives 1.000e301 control steps; at most 1e8"
            ),
            "{e}"
        );
        let s = scenario("[plant]\nsubsteps = 1000\n[disturbance]\nenabled = false\n");
        let mut s2 = s.clone();
        s2.control_period = 1e-5;
        s2.duration = 1000.0;
        let e = refusal(&s2, &Outputs::default(), DEFAULT_MAX_MCAP_BYTES);
        assert!(
            e.contains("`plant.substeps` gives 1.000e11 plant steps"),
            "{e}"
        );
        // 1e-7 s over 10 s: 1e8 steps fit, their disturbance noise does not.
        let s = scenario("control_period = 1e-7\n");
        let e = refusal(&s, &Outputs::default(), DEFAULT_MAX_MCAP_BYTES);
        assert!(
            e.contains("4.8 GB of buffers") && e.contains("at most 4.0 GB"),
            "{e}"
        );
        let kept = Outputs {
            kept_bytes_per_period: 1e6,
            mcap_bytes: 0.0,
        };
        let e = refusal(&Scenario::default(), &kept, DEFAULT_MAX_MCAP_BYTES);
        assert!(e.contains("kept series"), "{e}");
        let big = Outputs {
            kept_bytes_per_period: 0.0,
            mcap_bytes: 58e9,
        };
        let e = refusal(&Scenario::default(), &big, DEFAULT_MAX_MCAP_BYTES);
        assert!(
            e.contains("58.0 GB") && e.contains("--max-mcap-bytes"),
            "{e}"
        );
        assert!(Budget::of(&Scenario::default(), &big)
            .check(&Scenario::default(), "s.toml", 1e11)
            .is_ok());
    }

    #[test]
    fn bytes_print_in_their_unit() {
        assert_eq!(bytes_text(512.0), "512 B");
        assert_eq!(bytes_text(2.5e6), "2.5 MB");
        assert_eq!(bytes_text(f64::INFINITY), "inf B");
    }
}
