//! Online GA self-gain tuning (paper Section 3.2, Fig. 5): the CTC law of Eq. 43 whose PD gains a
//! genetic algorithm retunes every few control periods.
//!
//! Per axis j an individual is (Kp_j, Kd_j). Its fitness is the tracking error that the closed-loop
//! error equation (44), e_dd + Kd e_dot + Kp e = N, predicts over a short horizon from the error
//! measured now (Eq. 46: min |e|). The choices the paper leaves open, each a `[controller.ga]`
//! option (see [`GaSettings`]; docs/ga.md explains the defaults):
//!
//! - **Error equation under zero-order hold.** The controller acts every dt with held forces, so
//!   the feedback acceleration u = Kp e_k + Kd e_dot_k is constant over a period and e_dd is
//!   constant too: the prediction steps (44) exactly under that hold ([`error_step`]), which is
//!   cheap and shows what the continuous equation hides. By Jury's test the sampled loop is
//!   stable iff 0 < Kp dt^2 / 2 < Kd dt < 2; at 1 ms the paper's CTC (Kd = 2000) sits on that
//!   limit, with one error mode at z = -1.
//! - **N estimated online** as the model residual in acceleration units: over the last period
//!   e_dd was constant, so N_hat = (e_dot_k - e_dot_{k-1}) / dt + Kd e_dot_{k-1} + Kp e_{k-1}
//!   (gains then in force), low-pass filtered, and held constant over the horizon.
//! - **Fitness** = mean |e| (or RMS e) over `horizon_steps` periods, plus a gain-size penalty
//!   (at steady state |e| ~ N / Kp, so without it Kp would always sit on its bound) and a
//!   gain-change penalty (the landscape is flat near the optimum; without it the gains jitter).
//! - **Constraints** (Deb's rule: any feasible individual beats any infeasible one, infeasible
//!   ones rank by violation): damping ratio >= `min_damping` (the prediction holds N constant
//!   and cannot see a lightly damped loop ring when N changes), spectral radius of the sampled
//!   error dynamics <= `max_spectral_radius`, and predicted |e_dd| within
//!   `max_error_acceleration` (a large error is not met with a stiff kick).
//! - **Encoding and operators.** Genes are ln Kp and ln Kd within the bounds, so Kp, Kd > 0 (the
//!   paper's stability condition) holds by construction and mutation is scale-free; tournament
//!   selection, blend crossover (BLX-0.5), Gaussian mutation, clamping, elitism.
//! - **Stopping rule**: `max_generations`, or earlier when the best individual's predicted
//!   tracking error is under `accuracy` (the paper's "accuracy requirement"; off by default).
//! - **Carry-over**: the population survives between tuning events (re-evaluated with the new
//!   error and N) with `immigrants` of its worst replaced by random individuals, or restarts.
//!
//! No heap allocation in [`Controller::compute`]: every array is sized in [`GaCtc::new`].
//! Every draw comes from one ChaCha8 stream seeded from the scenario seed.

use nalgebra::Vector4;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::ctc::CtcLaw;
use super::{ControlOutput, Controller};
use crate::config::ConfigError;
use crate::robot::ModelError;
use crate::robot::{RobotModel, State};
use crate::trajectory::Reference;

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
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, msg: String| ConfigError::Invalid {
            file: origin.to_string(),
            field: format!("controller.ga.{field}"),
            msg,
        };
        let int = |field: &str, v: usize, lo: usize, hi: usize| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(bad(field, format!("is {v}; allowed range [{lo}, {hi}]")))
            }
        };
        let real = |field: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(bad(field, format!("is {v}; allowed range [{lo}, {hi}]")))
            }
        };
        int("population", self.population, 4, 1000)?;
        int("max_generations", self.max_generations, 1, 1000)?;
        int(
            "tuning_period_steps",
            self.tuning_period_steps,
            1,
            1_000_000,
        )?;
        int("horizon_steps", self.horizon_steps, 1, 10_000)?;
        int("elite", self.elite, 0, self.population - 1)?;
        int("tournament", self.tournament, 1, self.population)?;
        int(
            "immigrants",
            self.immigrants,
            0,
            self.population - self.elite,
        )?;
        real("accuracy", self.accuracy, 0.0, f64::MAX)?;
        real("gain_penalty", self.gain_penalty, 0.0, f64::MAX)?;
        real("change_penalty", self.change_penalty, 0.0, f64::MAX)?;
        real("n_filter_time", self.n_filter_time, 0.0, 10.0)?;
        real("crossover_rate", self.crossover_rate, 0.0, 1.0)?;
        real("mutation_rate", self.mutation_rate, 0.0, 1.0)?;
        real("mutation_scale", self.mutation_scale, 1e-6, 1.0)?;
        real("min_damping", self.min_damping, 0.0, 10.0)?;
        let u = self.max_error_acceleration;
        if u.is_nan() || u <= 0.0 {
            return Err(bad(
                "max_error_acceleration",
                format!("is {u}; allowed range (0, inf]"),
            ));
        }
        let r = self.max_spectral_radius;
        if !(r > 0.0 && r < 1.0) {
            return Err(bad(
                "max_spectral_radius",
                format!("is {r}; allowed range (0, 1) (1 is the sampled loop's stability limit)"),
            ));
        }
        for (name, [lo, hi]) in [("kp_bounds", self.kp_bounds), ("kd_bounds", self.kd_bounds)] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo && hi <= 1e9) {
                return Err(bad(
                    name,
                    format!(
                        "is [{lo}, {hi}]; needs 0 < min < max <= 1e9 (positive gains keep Eq. 44 stable)"
                    ),
                ));
            }
        }
        let kd_needed = 2.0 * self.min_damping * self.kp_bounds[0].sqrt();
        if kd_needed > self.kd_bounds[1] {
            return Err(bad(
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

    /// How far gains (kp, kd), whose predicted peak error acceleration over the horizon is
    /// `peak_a`, violate the constraints (0 = feasible): damping under `min_damping`, spectral
    /// radius over `max_spectral_radius`, acceleration over `max_error_acceleration`.
    pub fn violation(&self, kp: f64, kd: f64, dt: f64, peak_a: f64) -> f64 {
        let zeta = kd / (2.0 * kp.sqrt());
        let v_damp = if self.min_damping > 0.0 {
            (1.0 - zeta / self.min_damping).max(0.0)
        } else {
            0.0
        };
        let v_rho = (sampled_spectral_radius(kp, kd, dt) - self.max_spectral_radius).max(0.0);
        let v_acc = (peak_a / self.max_error_acceleration - 1.0).max(0.0);
        v_damp + v_rho + v_acc
    }

    /// The penalties of the fitness: gain size, and change from the gains in force measured
    /// as (g - g_now) / (g + g_now) (0.33 for a factor of 2).
    pub fn penalty(&self, kp: f64, kd: f64, p: &Prediction) -> f64 {
        let (rp, rd) = (kp / self.kp_bounds[1], kd / self.kd_bounds[1]);
        let (cp, cd) = (
            (kp - p.kp_now) / (kp + p.kp_now),
            (kd - p.kd_now) / (kd + p.kd_now),
        );
        self.gain_penalty * (rp * rp + rd * rd) + self.change_penalty * (cp * cp + cd * cd)
    }
}

/// Spectral radius of the sampled error dynamics of one axis: e_dd = N - Kp e_k - Kd e_dot_k held
/// over a period dt gives [e, e_dot]_{k+1} = A [e, e_dot]_k + b N with
/// A = [[1 - Kp dt^2/2, dt - Kd dt^2/2], [-Kp dt, 1 - Kd dt]].
pub fn sampled_spectral_radius(kp: f64, kd: f64, dt: f64) -> f64 {
    let tr = 2.0 - 0.5 * kp * dt * dt - kd * dt;
    let det = 1.0 - kd * dt + 0.5 * kp * dt * dt;
    let disc = tr * tr - 4.0 * det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        (0.5 * (tr + s)).abs().max((0.5 * (tr - s)).abs())
    } else {
        det.max(0.0).sqrt()
    }
}

/// The error equation (44) under zero-order hold, advanced one control period: the feedback
/// acceleration Kp e + Kd e_dot is held, so e_dd is constant and the step is exact.
#[inline]
pub fn error_step(e: f64, ed: f64, kp: f64, kd: f64, n: f64, dt: f64) -> (f64, f64) {
    let a = n - (kp * e + kd * ed);
    (e + (dt * ed + 0.5 * dt * dt * a), ed + dt * a)
}

/// The situation a tuning event predicts from, for one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Measured error and its rate.
    pub e: f64,
    pub ed: f64,
    /// Estimated N of Eq. 44 (held constant over the horizon).
    pub n: f64,
    pub dt: f64,
    /// Gains in force (0 before the first event: then every candidate pays the same).
    pub kp_now: f64,
    pub kd_now: f64,
}

/// Fitness of every infeasible candidate, plus its violation: any feasible one ranks first
/// (Deb's feasibility rule; feasible fitness values are errors in m or rad, far below 1).
pub const INFEASIBLE: f64 = 1.0e6;

/// The error equation (44) solved over the horizon for gains (kp, kd): the predicted tracking
/// error (in the units of `error_norm`) and the peak error acceleration |e_dd| =
/// |N - (Kp e + Kd e_dot)|.
pub fn predict(s: &GaSettings, p: &Prediction, kp: f64, kd: f64) -> (f64, f64) {
    let (mut e, mut ed) = (p.e, p.ed);
    let (mut acc, mut peak_a) = (0.0, 0.0f64);
    for _ in 0..s.horizon_steps {
        let a = p.n - (kp * e + kd * ed);
        if a.abs() > peak_a {
            peak_a = a.abs();
        }
        (e, ed) = error_step(e, ed, kp, kd, p.n, p.dt);
        acc += match s.error_norm {
            ErrorNorm::MeanAbs => e.abs(),
            ErrorNorm::Rms => e * e,
        };
    }
    (finish_norm(s, acc), peak_a)
}

#[inline]
fn finish_norm(s: &GaSettings, acc: f64) -> f64 {
    let mean = acc / s.horizon_steps as f64;
    match s.error_norm {
        ErrorNorm::MeanAbs => mean,
        ErrorNorm::Rms => mean.sqrt(),
    }
}

/// Fitness (lower is better): Eq. 46 over the horizon plus the gain penalty when the gains are
/// feasible, else [`INFEASIBLE`] plus the violation; +inf when the prediction is not finite.
pub fn fitness(s: &GaSettings, p: &Prediction, kp: f64, kd: f64) -> f64 {
    let (track, peak_a) = predict(s, p, kp, kd);
    finish_fitness(s, p, kp, kd, track, peak_a)
}

#[inline]
fn finish_fitness(
    s: &GaSettings,
    p: &Prediction,
    kp: f64,
    kd: f64,
    track: f64,
    peak_a: f64,
) -> f64 {
    let v = s.violation(kp, kd, p.dt, peak_a);
    let z = if v > 0.0 {
        INFEASIBLE + v
    } else {
        track + s.penalty(kp, kd, p)
    };
    if z.is_finite() {
        z
    } else {
        f64::INFINITY
    }
}

/// One axis' population: genes [ln Kp, ln Kd], their fitness and predicted tracking error,
/// and the scratch of the next generation.
struct AxisGa {
    genes: Vec<[f64; 2]>,
    fit: Vec<f64>,
    track: Vec<f64>,
    next: Vec<[f64; 2]>,
    next_fit: Vec<f64>,
    next_track: Vec<f64>,
    /// Indices by fitness, best first (the front `elite` during an event, all after it).
    order: Vec<usize>,
}

/// Scratch of the batched error-equation solution (one lane per individual).
struct Lanes {
    kp: Vec<f64>,
    kd: Vec<f64>,
    e: Vec<f64>,
    ed: Vec<f64>,
    acc: Vec<f64>,
    peak_a: Vec<f64>,
}

/// The GA tuner of all four axes (no controller law; see [`GaCtc`]).
pub struct GaTuner {
    pub settings: GaSettings,
    axes: [AxisGa; 4],
    lanes: Lanes,
    rng: ChaCha8Rng,
    /// Bounds in gene space: [[ln Kp min, ln Kp max], [ln Kd min, ln Kd max]].
    lo: [f64; 2],
    hi: [f64; 2],
    /// Generations run by the last event, per axis.
    pub last_generations: [usize; 4],
}

impl GaTuner {
    /// Random initial population (paper step 1), drawn from `seed`.
    pub fn new(settings: GaSettings, seed: u64) -> Self {
        let n = settings.population;
        let axis = || AxisGa {
            genes: vec![[0.0; 2]; n],
            fit: vec![f64::INFINITY; n],
            track: vec![f64::INFINITY; n],
            next: vec![[0.0; 2]; n],
            next_fit: vec![f64::INFINITY; n],
            next_track: vec![f64::INFINITY; n],
            order: (0..n).collect(),
        };
        let lo = [settings.kp_bounds[0].ln(), settings.kd_bounds[0].ln()];
        let hi = [settings.kp_bounds[1].ln(), settings.kd_bounds[1].ln()];
        let mut t = Self {
            settings,
            axes: [axis(), axis(), axis(), axis()],
            lanes: Lanes {
                kp: vec![0.0; n],
                kd: vec![0.0; n],
                e: vec![0.0; n],
                ed: vec![0.0; n],
                acc: vec![0.0; n],
                peak_a: vec![0.0; n],
            },
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6A5E_1F7C_u64),
            lo,
            hi,
            last_generations: [0; 4],
        };
        for j in 0..4 {
            for i in 0..n {
                t.axes[j].genes[i] = t.random_genes();
            }
        }
        t
    }

    fn random_genes(&mut self) -> [f64; 2] {
        [
            self.rng.random_range(self.lo[0]..=self.hi[0]),
            self.rng.random_range(self.lo[1]..=self.hi[1]),
        ]
    }

    /// Fitness of individuals `from..` of axis j: the same arithmetic as [`fitness`], with the
    /// horizon loop outside so that the individuals' independent recurrences run in parallel.
    fn evaluate(&mut self, j: usize, p: &Prediction, from: usize) {
        let (s, ax, l) = (&self.settings, &mut self.axes[j], &mut self.lanes);
        let n = ax.genes.len();
        for i in from..n {
            (l.kp[i], l.kd[i]) = s.gains_of(ax.genes[i]);
            (l.e[i], l.ed[i], l.acc[i], l.peak_a[i]) = (p.e, p.ed, 0.0, 0.0);
        }
        let square = s.error_norm == ErrorNorm::Rms;
        // Equal-length slices: the loop below has no bounds checks and vectorises.
        let m = n - from;
        let (kp, kd) = (&l.kp[from..n], &l.kd[from..n]);
        let (e, ed) = (&mut l.e[from..n], &mut l.ed[from..n]);
        let (acc, peak) = (&mut l.acc[from..n], &mut l.peak_a[from..n]);
        let (kp, kd, e, ed) = (&kp[..m], &kd[..m], &mut e[..m], &mut ed[..m]);
        let (acc, peak) = (&mut acc[..m], &mut peak[..m]);
        let (h, hh) = (p.dt, 0.5 * p.dt * p.dt);
        for _ in 0..s.horizon_steps {
            for i in 0..m {
                // error_step, written out to share e_dd with the peak.
                let a = p.n - (kp[i] * e[i] + kd[i] * ed[i]);
                if a.abs() > peak[i] {
                    peak[i] = a.abs();
                }
                e[i] += h * ed[i] + hh * a;
                ed[i] += h * a;
                acc[i] += if square { e[i] * e[i] } else { e[i].abs() };
            }
        }
        for i in from..n {
            ax.track[i] = finish_norm(s, l.acc[i]);
            ax.fit[i] = finish_fitness(s, p, l.kp[i], l.kd[i], ax.track[i], l.peak_a[i]);
        }
    }

    /// Puts the `k` best individuals of axis j, sorted, at the front of its `order` (all of them
    /// when k = population). Ties are broken by index: the gains depend on the seed only.
    fn rank(&mut self, j: usize, k: usize) {
        let ax = &mut self.axes[j];
        let fit = &ax.fit;
        let cmp = |a: &usize, b: &usize| fit[*a].total_cmp(&fit[*b]).then(a.cmp(b));
        let k = k.clamp(1, ax.order.len());
        if k < ax.order.len() {
            ax.order.select_nth_unstable_by(k - 1, cmp);
        }
        ax.order[..k].sort_unstable_by(cmp);
    }

    /// A uniform index below n by multiply-shift (bias < n / 2^32; cheaper than rejection).
    fn index(&mut self, n: usize) -> usize {
        ((u64::from(self.rng.next_u32()) * n as u64) >> 32) as usize
    }

    fn tournament(&mut self, j: usize) -> usize {
        let n = self.settings.population;
        let mut best = self.index(n);
        for _ in 1..self.settings.tournament {
            let c = self.index(n);
            if self.axes[j].fit[c] < self.axes[j].fit[best] {
                best = c;
            }
        }
        best
    }

    /// One tuning event of axis j (paper steps 2-4): the best (Kp, Kd), which may be the least
    /// infeasible; None if even that one's sampled loop is unstable.
    fn tune_axis(&mut self, j: usize, p: &Prediction) -> Option<(f64, f64)> {
        let n = self.settings.population;
        match self.settings.carry_over {
            CarryOver::Restart => {
                for i in 0..n {
                    self.axes[j].genes[i] = self.random_genes();
                }
            }
            CarryOver::Population => {
                // The previous event's order: its worst are replaced.
                for r in 0..self.settings.immigrants {
                    let i = self.axes[j].order[n - 1 - r];
                    self.axes[j].genes[i] = self.random_genes();
                }
            }
        }
        let elite = self.settings.elite;
        self.evaluate(j, p, 0);
        self.rank(j, elite);
        let mut gens = 0;
        while gens < self.settings.max_generations && !self.accurate(j) {
            self.next_generation(j);
            // The elite, at the front, keeps its fitness: the prediction has not changed.
            self.evaluate(j, p, elite);
            self.rank(j, elite);
            gens += 1;
        }
        // A full ranking for the next event's immigrants.
        self.rank(j, n);
        self.last_generations[j] = gens;
        let best = self.axes[j].order[0];
        let (kp, kd) = self.settings.gains_of(self.axes[j].genes[best]);
        (self.axes[j].fit[best].is_finite() && sampled_spectral_radius(kp, kd, p.dt) < 1.0)
            .then_some((kp, kd))
    }

    /// The paper's accuracy requirement, met by the best individual.
    fn accurate(&self, j: usize) -> bool {
        let ax = &self.axes[j];
        let best = ax.order[0];
        self.settings.accuracy > 0.0
            && ax.fit[best].is_finite()
            && ax.track[best] <= self.settings.accuracy
    }

    /// Selection, crossover, mutation; the elite is copied unchanged.
    fn next_generation(&mut self, j: usize) {
        let s = &self.settings;
        let (n, elite) = (s.population, s.elite);
        let (pc, pm, sigma) = (s.crossover_rate, s.mutation_rate, s.mutation_scale);
        for k in 0..elite {
            let ax = &mut self.axes[j];
            let i = ax.order[k];
            ax.next[k] = ax.genes[i];
            (ax.next_fit[k], ax.next_track[k]) = (ax.fit[i], ax.track[i]);
        }
        for k in elite..n {
            let a = self.tournament(j);
            let b = self.tournament(j);
            let (ga, gb) = (self.axes[j].genes[a], self.axes[j].genes[b]);
            let mut child = ga;
            if self.rng.random_bool(pc) {
                // Blend crossover (BLX-0.5): uniform on the parents' interval widened by half.
                for (d, c) in child.iter_mut().enumerate() {
                    let (l, h) = (ga[d].min(gb[d]), ga[d].max(gb[d]));
                    let w = h - l;
                    *c = self.rng.random_range((l - 0.5 * w)..=(h + 0.5 * w));
                }
            }
            for (d, c) in child.iter_mut().enumerate() {
                if self.rng.random_bool(pm) {
                    let z: f64 = self.rng.sample(StandardNormal);
                    *c += z * sigma * (self.hi[d] - self.lo[d]);
                }
                *c = c.clamp(self.lo[d], self.hi[d]);
            }
            self.axes[j].next[k] = child;
        }
        let ax = &mut self.axes[j];
        std::mem::swap(&mut ax.genes, &mut ax.next);
        for k in 0..elite {
            (ax.fit[k], ax.track[k]) = (ax.next_fit[k], ax.next_track[k]);
        }
    }

    /// The best individual of axis j after the last event: (Kp, Kd, fitness).
    pub fn best(&self, j: usize) -> (f64, f64, f64) {
        let ax = &self.axes[j];
        let (kp, kd) = self.settings.gains_of(ax.genes[ax.order[0]]);
        (kp, kd, ax.fit[ax.order[0]])
    }

    /// Every individual's gains of axis j (for checks).
    pub fn population(&self, j: usize) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.axes[j]
            .genes
            .iter()
            .map(|g| self.settings.gains_of(*g))
    }

    /// One tuning event of every axis: updates `kp`, `kd` with the best gains (an axis whose
    /// best individual is sampled-unstable keeps its gains).
    pub fn tune(&mut self, p: &[Prediction; 4], kp: &mut Vector4<f64>, kd: &mut Vector4<f64>) {
        for j in 0..4 {
            if let Some(g) = self.tune_axis(j, &p[j]) {
                (kp[j], kd[j]) = g;
            }
        }
    }
}

/// GA-CTC: the CTC law of Eq. 43 with the gains of the GA tuner.
pub struct GaCtc {
    pub law: CtcLaw,
    pub tuner: GaTuner,
    dt: f64,
    step: usize,
    kp: Vector4<f64>,
    kd: Vector4<f64>,
    /// Filtered N estimate and the last period's error, rate and gains (for the residual).
    n_hat: Vector4<f64>,
    prev: Option<(Vector4<f64>, Vector4<f64>)>,
}

impl GaCtc {
    /// `dt` is the control period; `seed` the scenario seed.
    pub fn new(
        model: RobotModel,
        settings: GaSettings,
        dt: f64,
        seed: u64,
        force_limit: Option<Vector4<f64>>,
    ) -> Self {
        // Replaced by the tuning event at t = 0 unless no candidate is feasible: then the
        // fallback is the softest stiffness, critically damped within the bounds.
        let kp = settings.kp_bounds[0];
        let kd = (2.0 * kp.sqrt()).clamp(settings.kd_bounds[0], settings.kd_bounds[1]);
        Self {
            law: CtcLaw::new(model, force_limit),
            tuner: GaTuner::new(settings, seed),
            dt,
            step: 0,
            kp: Vector4::repeat(kp),
            kd: Vector4::repeat(kd),
            n_hat: Vector4::zeros(),
            prev: None,
        }
    }

    /// The current N estimate of Eq. 44 per axis.
    pub fn n_estimate(&self) -> Vector4<f64> {
        self.n_hat
    }

    /// Updates N_hat from the residual of the last period (e_dd was constant over it).
    fn update_n(&mut self, e: &Vector4<f64>, ed: &Vector4<f64>) {
        if let Some((e0, ed0)) = self.prev {
            let tau = self.tuner.settings.n_filter_time;
            let alpha = self.dt / (tau + self.dt);
            for j in 0..4 {
                let raw = (ed[j] - ed0[j]) / self.dt + self.kd[j] * ed0[j] + self.kp[j] * e0[j];
                self.n_hat[j] += alpha * (raw - self.n_hat[j]);
            }
        }
        self.prev = Some((*e, *ed));
    }
}

impl Controller for GaCtc {
    fn name(&self) -> &'static str {
        "ga-ctc"
    }

    fn compute(
        &mut self,
        _t: f64,
        reference: &Reference,
        measured: &State,
    ) -> Result<ControlOutput, ModelError> {
        let cond = self.law.prepare(measured)?;
        let e = reference.x - measured.x;
        let ed = reference.xd - measured.xd;
        self.update_n(&e, &ed);
        if self.step % self.tuner.settings.tuning_period_steps == 0 {
            let use_n = self.tuner.settings.estimate_n;
            let p = std::array::from_fn(|j| Prediction {
                e: e[j],
                ed: ed[j],
                n: if use_n { self.n_hat[j] } else { 0.0 },
                dt: self.dt,
                kp_now: if self.step == 0 { 0.0 } else { self.kp[j] },
                kd_now: if self.step == 0 { 0.0 } else { self.kd[j] },
            });
            self.tuner.tune(&p, &mut self.kp, &mut self.kd);
        }
        self.step += 1;
        let (tau, saturated) = self.law.forces(reference, measured, &self.kp, &self.kd)?;
        Ok(ControlOutput {
            tau,
            kp: self.kp,
            kd: self.kd,
            jacobian_condition: cond,
            saturated,
        })
    }
}
