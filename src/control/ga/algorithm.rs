//! The genetic algorithm proper (paper Section 3.2, Fig. 5): per axis a population of
//! (Kp, Kd), evaluated by the error equation ([`super::error_equation`]), then selection,
//! crossover and mutation until the generation budget or the accuracy requirement is met.
//!
//! - **Initialization** (Fig. 5 step 1): `population` random individuals per axis.
//! - **Encoding and operators** (step 4). Genes are ln Kp and ln Kd within the bounds, so
//!   Kp, Kd > 0 (the paper's stability condition) holds by construction and mutation is
//!   scale-free; tournament selection, blend crossover (BLX-0.5), Gaussian mutation, clamping,
//!   elitism.
//! - **Stopping rule**: `max_generations`, or earlier when the best individual's predicted
//!   tracking error is under `accuracy` (the paper's "accuracy requirement"; off by default).
//! - **Carry-over**: the population survives between tuning events (re-evaluated with the new
//!   error and N) with `immigrants` of its worst replaced by random individuals, or restarts.
//!
//! Every array is sized in [`GaTuner::new`]; a tuning event does not allocate. Every draw comes
//! from one ChaCha8 stream, in a fixed order: the gains depend on the seed only.

use nalgebra::Vector4;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::error_equation::{finish_fitness, finish_norm, sampled_spectral_radius, Prediction};
use super::settings::{CarryOver, ErrorNorm, GaSettings, STABILITY_LIMIT};

/// Mixed into the scenario seed so that the GA's stream differs from the other draws of a run.
const SEED_SALT: u64 = 0x6A5E_1F7C;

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

/// The GA tuner of all four axes (no controller law; see [`GaCtc`](super::GaCtc)).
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
    /// Random initial population (Fig. 5 step 1), drawn from `seed`.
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
            rng: ChaCha8Rng::seed_from_u64(seed ^ SEED_SALT),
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

    /// Fitness of individuals `from..` of axis j: the same arithmetic as
    /// [`fitness`](super::error_equation::fitness), with the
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

    /// One tuning event of axis j (Fig. 5 steps 2-4): the best (Kp, Kd), which may be the least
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
        (self.axes[j].fit[best].is_finite()
            && sampled_spectral_radius(kp, kd, p.dt) < STABILITY_LIMIT)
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
