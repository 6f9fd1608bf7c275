//! When an estimate settles: the time after `t0` from which it stays within a relative
//! tolerance of a value (e.g. the mass estimate within 2 % of the truth after a payload
//! change), followed sample by sample with nothing stored.

/// Follows one scalar series from `t0` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settling {
    t0: f64,
    target: f64,
    tolerance: f64,
    /// Start of the current run of samples within the band.
    inside_since: Option<f64>,
}

impl Settling {
    /// Within `tolerance` x |target| of `target`, from time `t0` on.
    pub fn new(t0: f64, target: f64, tolerance: f64) -> Self {
        Self {
            t0,
            target,
            tolerance,
            inside_since: None,
        }
    }

    /// The value at time t (samples in time order; those before t0 are ignored).
    pub fn push(&mut self, t: f64, value: f64) {
        if t < self.t0 {
            return;
        }
        let inside = (value - self.target).abs() <= self.tolerance * self.target.abs();
        match (inside, self.inside_since) {
            (true, None) => self.inside_since = Some(t),
            (false, _) => self.inside_since = None,
            (true, Some(_)) => {}
        }
    }

    /// Time after t0 from which every sample so far was within the band; `None` when the
    /// latest sample is outside it (or there was none).
    pub fn time(&self) -> Option<f64> {
        self.inside_since.map(|t| t - self.t0)
    }
}

/// [`Settling`] over a whole series of (t, value).
pub fn settling_time(
    series: impl IntoIterator<Item = (f64, f64)>,
    t0: f64,
    target: f64,
    tolerance: f64,
) -> Option<f64> {
    let mut s = Settling::new(t0, target, tolerance);
    for (t, v) in series {
        s.push(t, v);
    }
    s.time()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settling_time_is_the_last_entry_into_the_band() {
        let series = [
            (0.0, 0.0),
            (1.0, 9.9),
            (2.0, 10.5),
            (3.0, 10.1),
            (4.0, 9.85),
            (5.0, 10.0),
        ];
        // 2 % of 10: 9.8..10.2. After t0 = 0.5: in at 1, out at 2, in from 3 on.
        assert_eq!(settling_time(series, 0.5, 10.0, 0.02), Some(2.5));
        // Samples before t0 do not count, in or out.
        assert_eq!(settling_time(series, 2.5, 10.0, 0.02), Some(0.5));
        // Outside at the end: not settled.
        assert_eq!(
            settling_time(series[..5].iter().copied(), 0.0, 10.0, 0.01),
            None
        );
        assert_eq!(settling_time([], 0.0, 10.0, 0.02), None);
        // A 1 % band: only the last sample.
        assert_eq!(settling_time(series, 0.0, 10.0, 0.01), Some(5.0));
    }
}
