//! The in-process timing harness: criterion's scheme without its statistics (warm-up, batches
//! sized to a target duration, the median of repeated batches), in wall-clock and in the
//! thread's CPU time. A [`Sampler`] yields one batch at a time, so that the bench can interleave
//! the twin's batches with MuJoCo's.

use std::time::{Duration, Instant};

use serde::Serialize;

use super::config::{BenchConfig, BenchError};

/// CPU time of the calling thread (s), from CLOCK_THREAD_CPUTIME_ID.
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One timed batch: wall and CPU time per call (microseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    pub wall_us: f64,
    pub cpu_us: f64,
}

impl Sample {
    /// The sample of `n` calls that took `wall_s` and `cpu_s` seconds.
    pub fn per_call(wall_s: f64, cpu_s: f64, n: usize) -> Self {
        let n = n.max(1) as f64;
        Self {
            wall_us: wall_s / n * 1e6,
            cpu_us: cpu_s / n * 1e6,
        }
    }

    pub fn scaled(self, k: f64) -> Self {
        Self {
            wall_us: self.wall_us * k,
            cpu_us: self.cpu_us * k,
        }
    }
}

/// Median wall and CPU time per call (microseconds) over the timed batches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    pub wall_us: f64,
    pub cpu_us: f64,
    pub samples: usize,
    pub calls_per_sample: usize,
}

impl Timing {
    pub fn from_samples(samples: &[Sample], calls_per_sample: usize) -> Self {
        let mut wall: Vec<f64> = samples.iter().map(|s| s.wall_us).collect();
        let mut cpu: Vec<f64> = samples.iter().map(|s| s.cpu_us).collect();
        Self {
            wall_us: median(&mut wall),
            cpu_us: median(&mut cpu),
            samples: samples.len(),
            calls_per_sample,
        }
    }
}

/// Batch size of a [`Harness`] measurement.
#[derive(Debug, Clone, Copy)]
pub enum Batch {
    /// As many calls as fill the harness's batch time, at most this many (e.g. how far a plant
    /// may run from its setup).
    Auto(usize),
    /// Exactly this many calls (e.g. one whole replayed run).
    Fixed(usize),
}

/// Warm-up, then `samples` batches, each after an untimed `setup`; medians per call.
#[derive(Debug, Clone, Copy)]
pub struct Harness {
    pub warmup: Duration,
    pub batch: Duration,
    pub samples: usize,
}

/// A warmed-up measurement: each [`Sampler::sample`] is one timed batch after an untimed setup.
pub struct Sampler<S, F, R> {
    setup: F,
    routine: R,
    calls: usize,
    _state: std::marker::PhantomData<S>,
}

impl<S, F, R> Sampler<S, F, R>
where
    F: FnMut() -> Result<S, BenchError>,
    R: FnMut(&mut S, usize) -> Result<(), BenchError>,
{
    /// Calls per batch.
    pub fn calls(&self) -> usize {
        self.calls
    }

    /// One timed batch.
    pub fn sample(&mut self) -> Result<Sample, BenchError> {
        let mut s = (self.setup)()?;
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        for i in 0..self.calls {
            (self.routine)(&mut s, i)?;
        }
        let (w, c) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
        Ok(Sample::per_call(w, c, self.calls))
    }
}

impl Harness {
    pub fn from_config(cfg: &BenchConfig) -> Self {
        Self {
            warmup: Duration::from_secs_f64(cfg.warmup_s),
            batch: Duration::from_secs_f64(cfg.batch_s),
            samples: cfg.samples,
        }
    }

    /// Warms up (whole batches until the warm-up time has passed) and sizes the batch.
    /// `routine(state, i)` is call `i` of a batch on the state `setup` made.
    pub fn prepare<S, F, R>(
        &self,
        mut setup: F,
        mut routine: R,
        batch: Batch,
    ) -> Result<Sampler<S, F, R>, BenchError>
    where
        F: FnMut() -> Result<S, BenchError>,
        R: FnMut(&mut S, usize) -> Result<(), BenchError>,
    {
        let cap = match batch {
            Batch::Auto(m) | Batch::Fixed(m) => m.max(1),
        };
        let (start, mut calls, mut probe) = (Instant::now(), 0usize, 1usize);
        while start.elapsed() < self.warmup || calls == 0 {
            let mut s = setup()?;
            let n = match batch {
                Batch::Auto(_) => probe.min(cap),
                Batch::Fixed(_) => cap,
            };
            for i in 0..n {
                routine(&mut s, i)?;
            }
            calls += n;
            probe = (probe * 2).min(cap);
        }
        let per_call = start.elapsed().as_secs_f64() / calls as f64;
        let calls = match batch {
            Batch::Auto(_) => ((self.batch.as_secs_f64() / per_call) as usize).clamp(1, cap),
            Batch::Fixed(_) => cap,
        };
        Ok(Sampler {
            setup,
            routine,
            calls,
            _state: std::marker::PhantomData,
        })
    }

    /// [`Harness::prepare`], then `samples` batches in a row: their medians.
    pub fn time<S>(
        &self,
        setup: impl FnMut() -> Result<S, BenchError>,
        routine: impl FnMut(&mut S, usize) -> Result<(), BenchError>,
        batch: Batch,
    ) -> Result<Timing, BenchError> {
        let mut sampler = self.prepare(setup, routine, batch)?;
        let samples = (0..self.samples.max(1))
            .map(|_| sampler.sample())
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Timing::from_samples(&samples, sampler.calls()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hint::black_box;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn harness_honours_the_batch_and_measures_time() {
        let h = Harness {
            warmup: Duration::from_millis(1),
            batch: Duration::from_millis(1),
            samples: 3,
        };
        let work = |acc: &mut f64, i: usize| {
            *acc += black_box((i as f64).sqrt());
            Ok(())
        };
        let fixed = h.time(|| Ok(0.0), work, Batch::Fixed(7)).unwrap();
        assert_eq!((fixed.calls_per_sample, fixed.samples), (7, 3));
        let auto = h.time(|| Ok(0.0), work, Batch::Auto(50)).unwrap();
        assert!(auto.calls_per_sample >= 1 && auto.calls_per_sample <= 50);
        assert!(fixed.wall_us > 0.0 && auto.wall_us > 0.0);
    }
}
