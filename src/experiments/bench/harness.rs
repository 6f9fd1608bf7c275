//! The in-process timing harness: criterion's scheme without its statistics (warm-up, batches
//! sized to a target duration, the median of repeated batches), in wall-clock and in the
//! thread's CPU time.

use std::time::{Duration, Instant};

use serde::Serialize;

use super::BenchError;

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

/// Median wall and CPU time per call (microseconds) over the timed batches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    pub wall_us: f64,
    pub cpu_us: f64,
    pub samples: usize,
    pub calls_per_sample: usize,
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

impl Harness {
    /// `routine(state, i)` is call `i` of a batch on the state `setup` made.
    pub fn time<S>(
        &self,
        mut setup: impl FnMut() -> Result<S, BenchError>,
        mut routine: impl FnMut(&mut S, usize) -> Result<(), BenchError>,
        batch: Batch,
    ) -> Result<Timing, BenchError> {
        let cap = match batch {
            Batch::Auto(m) | Batch::Fixed(m) => m.max(1),
        };
        // Warm-up: whole batches until the warm-up time has passed; estimates the call time.
        let (start, mut calls) = (Instant::now(), 0usize);
        let mut probe = 1usize;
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
        let n = match batch {
            Batch::Auto(_) => ((self.batch.as_secs_f64() / per_call) as usize).clamp(1, cap),
            Batch::Fixed(_) => cap,
        };
        let (mut wall, mut cpu) = (Vec::new(), Vec::new());
        for _ in 0..self.samples.max(1) {
            let mut s = setup()?;
            let (t0, c0) = (Instant::now(), thread_cpu_seconds());
            for i in 0..n {
                routine(&mut s, i)?;
            }
            let (w, c) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
            wall.push(w / n as f64 * 1e6);
            cpu.push(c / n as f64 * 1e6);
        }
        Ok(Timing {
            wall_us: median(&mut wall),
            cpu_us: median(&mut cpu),
            samples: wall.len(),
            calls_per_sample: n,
        })
    }
}
