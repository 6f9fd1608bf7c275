//! Settings of the GA tuner (scenario section `[controller.ga]`) and their validation: the
//! choices paper Section 3.2 leaves open (population size, generations, the fitness' norm and
//! penalties, the constraints, the operators). docs/ga.md explains the defaults.

use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};

/// Largest admissible gain bound (Kp in 1/s^2, Kd in 1/s).
pub const MAX_GAIN: f64 = 1e9;

/// Spectral radius of the sampled error dynamics (Eq. 45 under zero-order hold) at and above
/// which the loop is unstable (Jury's test).
pub const STABILITY_LIMIT: f64 = 1.0;

/// How the tracking part of the fitness measures the predicted error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorNorm {
    /// Mean |e| over the horizon (Eq. 46 averaged).
    MeanAbs,
    /// RMS of e over the horizon.
    Rms,
}

/// What the population does between tuning events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CarryOver {
    /// Keep the last population (re-evaluated), worst `immigrants` replaced by random ones.
    Population,
    /// Draw a fresh random population every event.
    Restart,
}

/// Settings of the GA tuner (scenario section `[controller.ga]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaSettings {
    /// Individuals per axis (paper: 50). Default 50.
    pub population: usize,
    /// Generations per tuning event at most. Default 5 (the population carries over, so the
    /// search continues from event to event).
    pub max_generations: usize,
    /// Stop a tuning event early once the best predicted tracking error (in the units of
    /// `error_norm`, m or rad) is at most this; 0 always runs `max_generations`.
    pub accuracy: f64,
    /// Control periods between tuning events (the first is at t = 0). Default 10 (10 ms).
    pub tuning_period_steps: usize,
    /// Prediction horizon of the error equation, in control periods. Default 20 (20 ms, about
    /// three time constants of the stiffest admissible loop).
    pub horizon_steps: usize,
    /// [min, max] of Kp (1/s^2); min > 0. Default [100, 1e5]: the tilt axes' friction makes
    /// N ~ 5 rad/s^2, so |e| < 1e-4 needs Kp > 5e4 (the paper's optimum lies in (0, 18000)).
    pub kp_bounds: [f64; 2],
    /// [min, max] of Kd (1/s); min > 0. Default [10, 600] (Kd dt <= 0.6 at 1 ms; the paper's
    /// optimum lies in (0, 300)).
    pub kd_bounds: [f64; 2],
    /// Tracking part of the fitness: `mean-abs` (default) or `rms`.
    pub error_norm: ErrorNorm,
    /// Weight (m or rad) of the gain penalty (Kp/Kp_max)^2 + (Kd/Kd_max)^2. Default 1e-6.
    pub gain_penalty: f64,
    /// Weight (m or rad) of the change penalty ((Kp - Kp_now)/(Kp + Kp_now))^2 + (same for Kd):
    /// gains move only when the predicted gain is worth it. Default 1e-5.
    pub change_penalty: f64,
    /// Largest spectral radius of the sampled error dynamics a candidate may have, < 1.
    /// Default 0.99 (the slowest error mode's time constant at most 0.1 s at 1 ms).
    pub max_spectral_radius: f64,
    /// Smallest damping ratio Kd / (2 sqrt(Kp)) a candidate may have. Default 0.7.
    pub min_damping: f64,
    /// Budget of the predicted error acceleration |e_dd| = |N - (Kp e + Kd e_dot)| over the
    /// horizon (m/s^2 or rad/s^2): the feedback beyond what rejecting N needs. Default 20 (the
    /// first tuning event meets e0 = 1e-3 with Kp <= 2e4).
    pub max_error_acceleration: f64,
    /// Time constant of the first-order low-pass on the N estimate (s); 0 = unfiltered.
    /// Default 0.005.
    pub n_filter_time: f64,
    /// Use the N estimate in the prediction (false: predict with N = 0). Default true.
    pub estimate_n: bool,
    /// Individuals copied unchanged into the next generation. Default 2.
    pub elite: usize,
    /// Tournament size of the parent selection. Default 2.
    pub tournament: usize,
    /// Probability that two parents are blended (else the first is copied). Default 0.9.
    pub crossover_rate: f64,
    /// Probability that each gene of a child is mutated. Default 0.3.
    pub mutation_rate: f64,
    /// Standard deviation of a mutation, as a fraction of the gene's log range. Default 0.1.
    pub mutation_scale: f64,
    /// Worst individuals replaced by random ones at each tuning event (carry_over =
    /// population). Default 5.
    pub immigrants: usize,
    /// `population` (default) or `restart`.
    pub carry_over: CarryOver,
}

impl Default for GaSettings {
    fn default() -> Self {
        Self {
            population: 50,
            max_generations: 5,
            accuracy: 0.0,
            tuning_period_steps: 10,
            horizon_steps: 20,
            kp_bounds: [100.0, 100_000.0],
            kd_bounds: [10.0, 600.0],
            error_norm: ErrorNorm::MeanAbs,
            gain_penalty: 1e-6,
            change_penalty: 1e-5,
            max_spectral_radius: 0.99,
            min_damping: 0.7,
            max_error_acceleration: 20.0,
            n_filter_time: 0.005,
            estimate_n: true,
            elite: 2,
            tournament: 2,
            crossover_rate: 0.9,
            mutation_rate: 0.3,
            mutation_scale: 0.1,
            immigrants: 5,
            carry_over: CarryOver::Population,
        }
    }
}

impl GaSettings {
    /// Checks every field; an error names `controller.ga.<field>` and the allowed range.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Checker::section(origin, "controller.ga");
        c.int_range("population", self.population, 4, 1000)?;
        c.int_range("max_generations", self.max_generations, 1, 1000)?;
        c.int_range(
            "tuning_period_steps",
            self.tuning_period_steps,
            1,
            1_000_000,
        )?;
        c.int_range("horizon_steps", self.horizon_steps, 1, 10_000)?;
        c.int_range("elite", self.elite, 0, self.population - 1)?;
        c.int_range("tournament", self.tournament, 1, self.population)?;
        c.int_range(
            "immigrants",
            self.immigrants,
            0,
            self.population - self.elite,
        )?;
        c.non_negative("accuracy", self.accuracy)?;
        c.non_negative("gain_penalty", self.gain_penalty)?;
        c.non_negative("change_penalty", self.change_penalty)?;
        c.range_closed("n_filter_time", self.n_filter_time, 0.0, 10.0)?;
        c.range_closed("crossover_rate", self.crossover_rate, 0.0, 1.0)?;
        c.range_closed("mutation_rate", self.mutation_rate, 0.0, 1.0)?;
        c.range_closed("mutation_scale", self.mutation_scale, 1e-6, 1.0)?;
        c.range_closed("min_damping", self.min_damping, 0.0, 10.0)?;
        // No budget at all is allowed: infinity switches the acceleration constraint off.
        c.range_open_closed(
            "max_error_acceleration",
            self.max_error_acceleration,
            0.0,
            f64::INFINITY,
        )?;
        c.range_open(
            "max_spectral_radius",
            self.max_spectral_radius,
            0.0,
            STABILITY_LIMIT,
        )
        .map_err(|e| e.noted("1 is the sampled loop's stability limit"))?;
        for (name, [lo, hi]) in [("kp_bounds", self.kp_bounds), ("kd_bounds", self.kd_bounds)] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo && hi <= MAX_GAIN) {
                return Err(c.invalid(
                    name,
                    format!(
                        "is [{lo}, {hi}]; needs 0 < min < max <= {MAX_GAIN:e} (positive gains keep Eq. 44 stable)"
                    ),
                ));
            }
        }
        let kd_needed = 2.0 * self.min_damping * self.kp_bounds[0].sqrt();
        if kd_needed > self.kd_bounds[1] {
            return Err(c.invalid(
                "kd_bounds",
                format!(
                    "max {} is below 2 min_damping sqrt(Kp_min) = {kd_needed}: no candidate is feasible",
                    self.kd_bounds[1]
                ),
            ));
        }
        Ok(())
    }

    /// The gains of genes [ln Kp, ln Kd], exactly within the bounds (exp may round past them).
    #[inline]
    pub fn gains_of(&self, g: [f64; 2]) -> (f64, f64) {
        let [p, d] = [self.kp_bounds, self.kd_bounds];
        (g[0].exp().clamp(p[0], p[1]), g[1].exp().clamp(d[0], d[1]))
    }
}
