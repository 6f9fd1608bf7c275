//! Interleaved pairs: the twin's batch and MuJoCo's batch taken one right after the other
//! (A B A B ...), the ratio computed per pair, and the median and spread of those ratios.
//! Both halves of a pair see the same machine load, so the ratio holds still when the load
//! moves the figures themselves (docs/performance.md, "Ratios on a shared machine").

use serde::Serialize;

use super::config::BenchError;
use super::harness::{Sample, Timing};

/// The `p`-quantile (0..=1) of sorted values, interpolated linearly between order statistics.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        n => {
            let h = p.clamp(0.0, 1.0) * (n - 1) as f64;
            let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// Median and spread of per-pair ratios (MuJoCo's time over the twin's: > 1 = the twin is
/// faster).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairRatio {
    pub median: f64,
    /// First and third quartile.
    pub q1: f64,
    pub q3: f64,
    pub min: f64,
    pub max: f64,
    /// (q3 - q1) / median.
    pub relative_iqr: f64,
    pub pairs: usize,
}

impl PairRatio {
    pub fn from_ratios(ratios: &[f64]) -> Self {
        let mut r = ratios.to_vec();
        r.sort_by(f64::total_cmp);
        let (median, q1, q3) = (quantile(&r, 0.5), quantile(&r, 0.25), quantile(&r, 0.75));
        Self {
            median,
            q1,
            q3,
            min: r.first().copied().unwrap_or(f64::NAN),
            max: r.last().copied().unwrap_or(f64::NAN),
            relative_iqr: (q3 - q1) / median,
            pairs: r.len(),
        }
    }
}

/// The samples of both sides, pair k = (`twin[k]`, `mujoco[k]`).
#[derive(Debug, Clone, Default)]
pub struct Pairs {
    pub twin: Vec<Sample>,
    pub mujoco: Vec<Sample>,
}

impl Pairs {
    fn ratio(&self, f: impl Fn(&Sample) -> f64) -> PairRatio {
        let r: Vec<f64> = self
            .twin
            .iter()
            .zip(&self.mujoco)
            .map(|(a, b)| f(b) / f(a))
            .collect();
        PairRatio::from_ratios(&r)
    }

    /// MuJoCo's CPU time over the twin's, per pair.
    pub fn ratio_cpu(&self) -> PairRatio {
        self.ratio(|s| s.cpu_us)
    }

    /// MuJoCo's wall time over the twin's, per pair.
    pub fn ratio_wall(&self) -> PairRatio {
        self.ratio(|s| s.wall_us)
    }
}

/// `n` pairs: a twin sample, then a MuJoCo sample, and again.
pub fn interleave(
    n: usize,
    mut twin: impl FnMut() -> Result<Sample, BenchError>,
    mut mujoco: impl FnMut() -> Result<Sample, BenchError>,
) -> Result<Pairs, BenchError> {
    let mut p = Pairs {
        twin: Vec::with_capacity(n),
        mujoco: Vec::with_capacity(n),
    };
    for _ in 0..n.max(1) {
        p.twin.push(twin()?);
        p.mujoco.push(mujoco()?);
    }
    Ok(p)
}

/// A row timed on both sides in interleaved pairs.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Comparison {
    pub twin: Timing,
    pub mujoco: Timing,
    /// MuJoCo's time over the twin's, per pair: CPU time (what ratios and targets use) and wall.
    pub ratio_cpu: PairRatio,
    pub ratio_wall: PairRatio,
}

impl Comparison {
    pub fn new(p: &Pairs, twin_calls: usize, mujoco_calls: usize) -> Self {
        Self {
            twin: Timing::from_samples(&p.twin, twin_calls),
            mujoco: Timing::from_samples(&p.mujoco, mujoco_calls),
            ratio_cpu: p.ratio_cpu(),
            ratio_wall: p.ratio_wall(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(cpu_us: f64) -> Sample {
        Sample {
            wall_us: 2.0 * cpu_us,
            cpu_us,
        }
    }

    #[test]
    fn pair_ratio_median_quartiles_and_range() {
        let r = PairRatio::from_ratios(&[5.0, 1.0, 4.0, 2.0, 3.0]);
        assert_eq!((r.median, r.q1, r.q3), (3.0, 2.0, 4.0));
        assert_eq!((r.min, r.max, r.pairs), (1.0, 5.0, 5));
        assert!((r.relative_iqr - 2.0 / 3.0).abs() < 1e-15);
        // Even count: interpolated between order statistics.
        let r = PairRatio::from_ratios(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((r.median, r.q1, r.q3), (2.5, 1.75, 3.25));
        let one = PairRatio::from_ratios(&[7.0]);
        assert_eq!(
            (one.median, one.q1, one.q3, one.relative_iqr),
            (7.0, 7.0, 7.0, 0.0)
        );
    }

    #[test]
    fn ratios_are_taken_per_pair_not_from_the_medians() {
        // The load doubles both sides of the second pair and triples the third: per pair the
        // ratio is always 3, while the ratio of the medians (6 / 1.5 = 4) is not.
        let p = Pairs {
            twin: vec![s(1.0), s(2.0), s(1.5)],
            mujoco: vec![s(3.0), s(6.0), s(4.5)],
        };
        let r = p.ratio_cpu();
        assert_eq!((r.median, r.min, r.max), (3.0, 3.0, 3.0));
        let p = Pairs {
            twin: vec![s(1.0), s(1.0), s(1.0)],
            mujoco: vec![s(2.0), s(4.0), s(3.0)],
        };
        let c = Comparison::new(&p, 10, 20);
        assert_eq!(
            (c.ratio_cpu.median, c.ratio_cpu.min, c.ratio_cpu.max),
            (3.0, 2.0, 4.0)
        );
        assert_eq!(c.ratio_wall.median, 3.0);
        assert_eq!(
            (c.twin.cpu_us, c.mujoco.cpu_us, c.mujoco.wall_us),
            (1.0, 3.0, 6.0)
        );
        assert_eq!((c.twin.calls_per_sample, c.mujoco.samples), (10, 3));
    }

    #[test]
    fn interleave_alternates_the_sides() {
        let order = std::cell::RefCell::new(Vec::new());
        let p = interleave(
            3,
            || {
                order.borrow_mut().push('A');
                Ok(s(1.0))
            },
            || {
                order.borrow_mut().push('B');
                Ok(s(2.0))
            },
        )
        .unwrap();
        assert_eq!(order.into_inner(), ['A', 'B', 'A', 'B', 'A', 'B']);
        assert_eq!((p.twin.len(), p.mujoco.len()), (3, 3));
    }
}
