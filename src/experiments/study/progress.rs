//! Progress of a study: a bar on a terminal; elsewhere (CI logs) a line at every tenth.

use std::sync::atomic::{AtomicU64, Ordering};

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    done: AtomicU64,
    total: u64,
    start: std::time::Instant,
}

impl Progress {
    pub fn new(on: bool, total: u64) -> Self {
        use std::io::IsTerminal;
        let bar = (on && std::io::stderr().is_terminal()).then(|| {
            let pb = indicatif::ProgressBar::new(total);
            pb.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}",
                )
                .expect("a valid template"),
            );
            pb
        });
        Self {
            bar,
            done: AtomicU64::new(0),
            total: if on { total } else { 0 },
            start: std::time::Instant::now(),
        }
    }

    pub fn inc(&self) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        match &self.bar {
            Some(b) => b.inc(1),
            None if self.total > 0
                && (n * 10 / self.total != (n - 1) * 10 / self.total || n == self.total) =>
            {
                let rate = n as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                let eta = self.total.saturating_sub(n) as f64 / rate;
                eprintln!(
                    "study: {n}/{} runs done, {rate:.1} runs/s, ETA {eta:.0} s",
                    self.total
                );
            }
            None => {}
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
