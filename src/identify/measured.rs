//! Measured runs: what a real 3UPS-PS measures, the four limb lengths q and actuator forces tau
//! over time, read from an MCAP `sensor_msgs/msg/JointState` channel (the twin's own
//! `/joint_states` or any ROS 2 recording) or a CSV file `t,q0,q1,q2,q3,tau0,tau1,tau2,tau3`
//! (s, m, N), and turned into model samples (t, x, x_dot, x_dd, tau) by the forward kinematics,
//! zero-phase filtering and central differences (docs/identification.md, Inputs).

use std::path::Path;

use nalgebra::Vector4;

use super::measured_mcap::read_mcap;
pub use super::model_samples::Samples;
use super::run_memory;
use super::signal::{central_differences, filtfilt4, uniform};
use super::spectrum::{analyse, SpectralFindings};
use crate::config::memory::available_memory_bytes;
use crate::config::number_text;
use crate::config::numeric_csv::read_numeric_csv;
use crate::export::urdf::home_pose;
use crate::robot::forward_kinematics::forward_kinematics;
use crate::robot::names::JOINT_NAMES;
use crate::robot::RobotModel;

/// The CSV header, exactly.
pub const CSV_HEADER: &str = "t,q0,q1,q2,q3,tau0,tau1,tau2,tau3";

/// Fewest samples a run must keep after the filter's edges are dropped: the identification
/// needs many more rows than the 26 base parameters. The count a file needs is
/// [`MeasuredRun::min_samples`].
pub const MIN_SAMPLES: usize = 50;

/// The sampling periods of a measured run (s): up to 1 MHz, down to 10 Hz (the twin's own
/// control period is at most 0.1 s too); slower cannot resolve the robot's dynamics.
pub const SAMPLE_PERIOD: [f64; 2] = [1e-6, 0.1];

/// Largest |force| a measured run may hold (N): beyond any actuator of a robot this size (the
/// controller's force limit is bounded alike, `run::bounds::MAX_FORCE_LIMIT`).
pub const MAX_MEASURED_FORCE: f64 = crate::run::bounds::MAX_FORCE_LIMIT;

/// A refused input: the file and what is wrong, in one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {msg}")]
pub struct MeasuredError {
    pub file: String,
    pub msg: String,
}

impl MeasuredError {
    pub fn new(file: &str, msg: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            msg: msg.into(),
        }
    }
}

/// The low-pass cutoff of a read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cutoff {
    /// Chosen from the spectra of the run (docs/identification.md, The cutoff).
    Auto,
    /// No filtering (exact data).
    Off,
    /// This cutoff (Hz).
    Hz(f64),
}

/// How to read a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadOptions {
    /// MCAP: the JointState topic; `None` takes `/joint_states`, or the only JointState channel.
    pub topic: Option<String>,
    /// MCAP: the joint names of q0..q3, in order.
    pub joints: [String; 4],
    /// Low-pass cutoff of positions and forces.
    pub cutoff: Cutoff,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            topic: None,
            joints: JOINT_NAMES.map(String::from),
            cutoff: Cutoff::Auto,
        }
    }
}

/// A measured run as read: limb lengths and actuator forces at increasing times.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeasuredRun {
    /// The file, for messages.
    pub source: String,
    /// Times (s) from the first sample, strictly increasing.
    pub t: Vec<f64>,
    pub q: Vec<Vector4<f64>>,
    pub tau: Vec<Vector4<f64>>,
    /// True when each force was held over the following sampling period (zero-order hold, as
    /// the twin records its commands): the force matching the central second difference at
    /// sample k is then the mean of samples k-1 and k.
    pub force_held: bool,
    /// Low-pass cutoff (Hz) of positions and forces, `None`: no filtering.
    pub cutoff_hz: Option<f64>,
    /// Why this cutoff, in one line.
    pub cutoff_reason: String,
    /// The time of the first sample in the file's own time base (ns; an MCAP's log time or
    /// header stamp, a CSV's `t` on the twin's fixed epoch): `t` counts from here, and a replay
    /// keeps it so that it lines up with its run.
    pub start_ns: u64,
    /// The robot the recording names (the twin's own MCAP records it): (name, TOML text).
    pub robot: Option<(String, String)>,
    /// Why the file ended before its end (an unfinished or damaged MCAP): its complete samples
    /// are the run, and this is said as a warning.
    pub truncated: Option<String>,
}

/// Whether `path` starts with the MCAP magic bytes (false when it cannot be read).
pub fn is_mcap_file(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 5];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| &magic == b"\x89MCAP")
}

impl MeasuredRun {
    /// Reads an MCAP (by its magic bytes) or a CSV file.
    pub fn read(path: &Path, opts: &ReadOptions) -> Result<MeasuredRun, MeasuredError> {
        let file = path.display().to_string();
        if let Cutoff::Hz(fc) = opts.cutoff {
            if !(fc.is_finite() && fc > 0.0) {
                return Err(MeasuredError::new(
                    &file,
                    format!("cutoff {fc} Hz is not allowed; must be > 0 (or no filtering)"),
                ));
            }
        }
        let cannot = |e: std::io::Error| MeasuredError::new(&file, format!("cannot read: {e}"));
        // A device or pipe has no end to read to, a directory no run: refused before reading.
        if !std::fs::metadata(path).map_err(cannot)?.is_file() {
            return Err(MeasuredError::new(
                &file,
                "not a regular file (a device, pipe or directory); give a recorded run",
            ));
        }
        let mut run = if is_mcap_file(path) {
            let open = || std::fs::File::open(path).map(std::io::BufReader::new);
            let fits = |n| run_memory::check(n, 0, available_memory_bytes());
            let js = read_mcap(open, opts.topic.as_deref(), &opts.joints, fits)
                .map_err(|m| MeasuredError::new(&file, m.to_string()))?;
            MeasuredRun {
                source: file.clone(),
                t: js.t,
                q: js.q,
                tau: js.tau,
                force_held: js.force_held,
                cutoff_hz: None,
                cutoff_reason: String::new(),
                start_ns: js.start_ns,
                robot: js.robot,
                truncated: js.truncated,
            }
        } else {
            let (rows, size) = run_memory::count_lines(path).map_err(cannot)?;
            run_memory::check(rows, size, available_memory_bytes())
                .map_err(|m| MeasuredError::new(&file, m.to_string()))?;
            let bytes = std::fs::read(path).map_err(cannot)?;
            if std::str::from_utf8(&bytes).is_err() {
                return Err(MeasuredError::new(
                    &file,
                    "is neither MCAP nor UTF-8 CSV text",
                ));
            }
            read_csv_bytes(&bytes, &file)?
        };
        run.resolve(opts.cutoff)?;
        Ok(run)
    }

    /// A run from series already in memory (a robot's own logger, a test): checked like a file,
    /// the cutoff resolved.
    pub fn from_series(
        source: &str,
        t: Vec<f64>,
        q: Vec<Vector4<f64>>,
        tau: Vec<Vector4<f64>>,
        force_held: bool,
        cutoff: Cutoff,
    ) -> Result<MeasuredRun, MeasuredError> {
        let mut run = MeasuredRun {
            source: source.to_string(),
            t,
            q,
            tau,
            force_held,
            ..Default::default()
        };
        run.resolve(cutoff)?;
        Ok(run)
    }

    /// The shared checks, then the cutoff: as given, or chosen from the spectra.
    fn resolve(&mut self, cutoff: Cutoff) -> Result<(), MeasuredError> {
        let run = self;
        // With the cutoff known the count is checked once, as the real one; else the spectra
        // that choose it need MIN_SAMPLES first.
        run.cutoff_hz = match cutoff {
            Cutoff::Hz(fc) => Some(fc),
            _ => None,
        };
        match cutoff {
            Cutoff::Auto => run.check()?,
            _ => run.check_count()?,
        }
        run.check_period()?;
        (run.cutoff_hz, run.cutoff_reason) = match cutoff {
            Cutoff::Off => (None, "no filter (--cutoff 0)".to_string()),
            Cutoff::Hz(fc) => (Some(fc), format!("cutoff {fc} Hz, as given (--cutoff)")),
            Cutoff::Auto => {
                let f = run.spectrum()?;
                (f.cutoff_hz, f.reason)
            }
        };
        run.check_cutoff()?;
        run.check_count()?;
        run.check_forces()
    }

    /// What the spectra of the run say: the cutoff it calls for and its sensor noise
    /// ([`super::spectrum`]), on the uniform grid.
    pub fn spectrum(&self) -> Result<SpectralFindings, MeasuredError> {
        let (grid, _, series) =
            uniform(&self.t, &[&self.q, &self.tau]).map_err(|m| self.err(m.to_string()))?;
        Ok(analyse(&series[0], &series[1], 1.0 / grid.dt))
    }

    /// Shared checks of both readers: enough samples, time strictly increasing, all finite.
    fn check(&self) -> Result<(), MeasuredError> {
        if self.t.len() < MIN_SAMPLES {
            return Err(MeasuredError::new(
                &self.source,
                format!(
                    "has {} samples; at least {MIN_SAMPLES} are needed",
                    self.t.len()
                ),
            ));
        }
        Ok(())
    }

    /// The filter's edge (samples dropped at each end) at sampling rate `fs`: 1/fc seconds,
    /// at least one sample (the central differences need a neighbour).
    fn edge(&self, fs: f64) -> usize {
        self.cutoff_hz
            .map_or(1, |fc| ((fs / fc).ceil() as usize).max(1))
    }

    /// The samples a run at sampling rate `fs` needs: [`MIN_SAMPLES`] kept after the filter's
    /// edges. Stated once, before any work, as the number it really is.
    pub fn min_samples(&self, fs: f64) -> usize {
        // A tiny cutoff makes the edge huge: saturate, never wrap to a small count.
        self.edge(fs).saturating_mul(2).saturating_add(MIN_SAMPLES)
    }

    /// Enough samples for the cutoff, stated as the number the run really needs.
    fn check_count(&self) -> Result<(), MeasuredError> {
        // Two samples at least, to know the sampling rate the count depends on.
        let fs = if self.t.len() >= 2 {
            1.0 / super::signal::median_period(&self.t)
        } else {
            f64::INFINITY
        };
        let need = if fs.is_finite() {
            self.min_samples(fs)
        } else {
            MIN_SAMPLES
        };
        if self.t.len() < need {
            let why = match self.cutoff_hz {
                Some(fc) if fs.is_finite() => format!(
                    "{MIN_SAMPLES} kept after the filter's edges ({} each side at {} Hz cutoff)",
                    self.edge(fs),
                    number_text(fc)
                ),
                _ => format!("{MIN_SAMPLES} kept after one edge sample each side"),
            };
            return Err(MeasuredError::new(
                &self.source,
                format!(
                    "has {} samples; at least {need} are needed ({why})",
                    self.t.len()
                ),
            ));
        }
        Ok(())
    }

    /// Forces that cannot carry an identification, named as what they are (not blamed on the
    /// motion): beyond any actuator, or the same in every sample of a limb.
    fn check_forces(&self) -> Result<(), MeasuredError> {
        for i in 0..4 {
            if let Some(k) = self
                .tau
                .iter()
                .position(|f| f[i].abs() > MAX_MEASURED_FORCE)
            {
                return Err(self.err(format!(
                    "force of limb q{i} is {} N at t = {} s; allowed [-{}, {}] N (a force, not \
                     another quantity, in the force column?)",
                    number_text(self.tau[k][i]),
                    number_text(self.t[k]),
                    number_text(MAX_MEASURED_FORCE),
                    number_text(MAX_MEASURED_FORCE)
                )));
            }
            let first = self.tau[0][i];
            if self.tau.iter().all(|f| f[i] == first) {
                return Err(self.err(format!(
                    "force of limb q{i} is {} N in every sample; a measured force varies with \
                     the motion (is the force column filled?)",
                    number_text(first)
                )));
            }
        }
        Ok(())
    }

    /// The sampling period in [`SAMPLE_PERIOD`]: t is in seconds (a period outside says the
    /// column holds milli- or nanoseconds, or is not time).
    fn check_period(&self) -> Result<(), MeasuredError> {
        let dt = super::signal::median_period(&self.t);
        let [lo, hi] = SAMPLE_PERIOD;
        if !(lo..=hi).contains(&dt) {
            return Err(self.err(format!(
                "sampling period {} s (the median step of t); allowed range [{}, {}] s: t is in \
                 seconds",
                number_text(dt),
                number_text(lo),
                number_text(hi)
            )));
        }
        Ok(())
    }

    /// The cutoff against the sampling rate.
    pub fn check_cutoff(&self) -> Result<(), MeasuredError> {
        if let Some(fc) = self.cutoff_hz {
            let fs = 1.0 / super::signal::median_period(&self.t);
            if fc >= 0.5 * fs {
                return Err(MeasuredError::new(
                    &self.source,
                    format!(
                        "cutoff {fc} Hz is not allowed; must be below half the sampling rate ({} Hz)",
                        0.5 * fs
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Model samples: poses by the forward kinematics of every q (warm-started from the previous
    /// pose; the first from the trajectory start), positions and forces low-passed alike
    /// (zero-phase, [`MeasuredRun::cutoff_hz`]), rates and accelerations by central differences.
    /// The first and last 1/fc seconds (at least one sample) are dropped: there the filter and
    /// the differences see only one side.
    pub fn samples(&self, model: &RobotModel) -> Result<Samples, MeasuredError> {
        let (grid, t, series) =
            uniform(&self.t, &[&self.q, &self.tau]).map_err(|m| self.err(m.to_string()))?;
        let (q, mut tau) = (&series[0], series[1].clone());
        let mut x = Vec::with_capacity(q.len());
        let mut guess = home_pose();
        for (k, qk) in q.iter().enumerate() {
            let xk = forward_kinematics(model, qk, &guess).map_err(|e| {
                self.err(format!(
                    "t = {} s: no pose has the limb lengths {:?} ({e})",
                    t[k],
                    qk.as_slice()
                ))
            })?;
            x.push(xk);
            guess = xk;
        }
        if self.force_held {
            for k in (1..tau.len()).rev() {
                tau[k] = (tau[k] + tau[k - 1]) * 0.5;
            }
        }
        let fs = 1.0 / grid.dt;
        let (x, tau) = match self.cutoff_hz {
            Some(fc) => (filtfilt4(&x, fc, fs), filtfilt4(&tau, fc, fs)),
            None => (x, tau),
        };
        let (xd, xdd) = central_differences(&x, grid.dt);
        let (edge, need) = (self.edge(fs), self.min_samples(fs));
        let n = t.len();
        if n < need {
            return Err(self.err(format!(
                "has {n} samples; with the filter's edges ({edge} each side) at least {need} are \
                 needed"
            )));
        }
        let r = edge..n - edge;
        Ok(Samples {
            t: t[r.clone()].to_vec(),
            x: x[r.clone()].to_vec(),
            xd: xd[r.clone()].to_vec(),
            xdd: xdd[r.clone()].to_vec(),
            tau: tau[r.clone()].to_vec(),
            dt: grid.dt,
            resampled: grid.resampled,
            cutoff_hz: self.cutoff_hz,
            q_measured: q.clone(),
            edge,
        })
    }

    fn err(&self, msg: impl Into<String>) -> MeasuredError {
        MeasuredError::new(&self.source, msg)
    }
}

/// Reads the CSV form; every bad row or field is named with its line number (1-based).
pub fn read_csv(text: &str, file: &str) -> Result<MeasuredRun, MeasuredError> {
    read_csv_bytes(text.as_bytes(), file)
}

fn read_csv_bytes(bytes: &[u8], file: &str) -> Result<MeasuredRun, MeasuredError> {
    let columns: Vec<&str> = CSV_HEADER.split(',').collect();
    // The reader's message names the file already.
    let rows = read_numeric_csv(bytes, file, &columns).map_err(|e| MeasuredError {
        file: file.to_string(),
        msg: e
            .to_string()
            .strip_prefix(&format!("{file}: "))
            .map(str::to_string)
            .unwrap_or_else(|| e.to_string()),
    })?;
    let t0 = rows.first().map_or(0.0, |r| r.values[0]);
    let mut run = MeasuredRun {
        source: file.to_string(),
        t: Vec::with_capacity(rows.len()),
        q: Vec::with_capacity(rows.len()),
        tau: Vec::with_capacity(rows.len()),
        force_held: false,
        cutoff_hz: None,
        cutoff_reason: String::new(),
        start_ns: crate::record::mcap::RUN_EPOCH_NS
            .saturating_add_signed((t0 * 1e9).round() as i64),
        robot: None,
        truncated: None,
    };
    for r in rows {
        let v = &r.values;
        let t = v[0] - t0;
        if let Some(&last) = run.t.last() {
            if t <= last {
                return Err(MeasuredError::new(
                    file,
                    format!(
                        "line {}: t = {} s does not increase (previous {} s); time must increase strictly",
                        r.line,
                        number_text(v[0]),
                        number_text(last + t0)
                    ),
                ));
            }
        }
        run.t.push(t);
        run.q.push(Vector4::new(v[1], v[2], v[3], v[4]));
        run.tau.push(Vector4::new(v[5], v[6], v[7], v[8]));
    }
    Ok(run)
}

/// Writes a run in the CSV form (the inverse of [`read_csv`]).
pub fn write_csv(t: &[f64], q: &[Vector4<f64>], tau: &[Vector4<f64>]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for k in 0..t.len() {
        let (a, b) = (q[k], tau[k]);
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            t[k], a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_run(n: usize) -> String {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let q = vec![Vector4::new(0.313, 0.32, 0.33, 0.31); n];
        // Forces that vary from the second row on (the first row is 60, 1, 2, 3).
        let tau: Vec<Vector4<f64>> = (0..n)
            .map(|k| Vector4::new(60.0, 1.0, 2.0, 3.0) + Vector4::repeat(k as f64 * 1e-3))
            .collect();
        write_csv(&t, &q, &tau)
    }

    fn run_of(text: &str, cutoff_hz: Option<f64>) -> Result<MeasuredRun, MeasuredError> {
        let mut run = read_csv(text, "r.csv")?;
        run.resolve(cutoff_hz.map_or(Cutoff::Off, Cutoff::Hz))?;
        Ok(run)
    }

    #[test]
    fn the_sample_count_needed_is_stated_once_and_is_the_real_one() {
        // 1 kHz with a 20 Hz cutoff: 50 dropped each side, so 150 needed, at 49 rows as at 149.
        for n in [49, 50, 149] {
            let e = run_of(&csv_run(n), Some(20.0)).unwrap_err().to_string();
            assert!(
                e.contains(&format!("has {n} samples; at least 150 are needed")),
                "{e}"
            );
        }
        run_of(&csv_run(150), Some(20.0)).unwrap();
        let e = run_of(&csv_run(51), None).unwrap_err().to_string();
        assert!(e.contains("at least 52 are needed"), "{e}");
    }

    #[test]
    fn degenerate_forces_are_named_not_blamed_on_the_motion() {
        let n = 200;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let q = vec![Vector4::new(0.313, 0.32, 0.33, 0.31); n];
        for (tau, want) in [
            (
                vec![Vector4::zeros(); n],
                "force of limb q0 is 0 N in every sample",
            ),
            (
                (0..n)
                    .map(|k| Vector4::new(1.0, 2.0, 3.0, 1e300) + Vector4::repeat(k as f64))
                    .collect(),
                "force of limb q3 is 1e300 N at t = 0 s",
            ),
        ] {
            let e = run_of(&write_csv(&t, &q, &tau), None)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e}");
        }
    }

    #[test]
    fn csv_round_trips_and_errors_name_the_line() {
        let text = csv_run(60);
        let run = read_csv(&text, "r.csv").unwrap();
        assert_eq!(run.t.len(), 60);
        assert_eq!(run.tau[3][0], 60.003);

        let bad = text.replacen("0.32,", "NaN,", 3);
        let e = read_csv(&bad, "r.csv").unwrap_err().to_string();
        assert!(e.starts_with("r.csv: line 2: column q1"), "{e}");

        let lines: Vec<&str> = text.lines().collect();
        let mut swapped = lines.clone();
        swapped.swap(5, 6);
        let e = read_csv(&swapped.join("\n"), "r.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 7") && e.contains("increase"), "{e}");

        let e = read_csv(&text.replacen("tau3", "tau4", 1), "r.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1: header"), "{e}");

        let e = read_csv(&format!("{}\n1,2\n", CSV_HEADER), "r.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: has 2 fields"), "{e}");
    }
}
