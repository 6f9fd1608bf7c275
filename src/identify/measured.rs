//! Measured runs: what a real 3UPS-PS measures, the four limb lengths q and actuator forces tau
//! over time, read from an MCAP `sensor_msgs/msg/JointState` channel (the twin's own
//! `/joint_states` or any ROS 2 recording) or a CSV file `t,q0,q1,q2,q3,tau0,tau1,tau2,tau3`
//! (s, m, N), and turned into model samples (t, x, x_dot, x_dd, tau) by the forward kinematics,
//! zero-phase filtering and central differences (docs/identification.md, Inputs).

use std::path::Path;

use nalgebra::Vector4;

use super::measured_mcap::read_mcap;
use super::signal::{central_differences, filtfilt4, uniform};
use super::spectrum::{analyse, SpectralFindings};
use crate::export::urdf::home_pose;
use crate::robot::forward_kinematics::forward_kinematics;
use crate::robot::names::JOINT_NAMES;
use crate::robot::RobotModel;

/// The CSV header, exactly.
pub const CSV_HEADER: &str = "t,q0,q1,q2,q3,tau0,tau1,tau2,tau3";

/// Fewest samples a run must have: the filter's edges and the differences need some, and the
/// identification needs many more rows than the 26 base parameters.
pub const MIN_SAMPLES: usize = 50;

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
#[derive(Debug, Clone, PartialEq)]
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
}

/// Model samples along a run: (t, x, x_dot, x_dd, tau), equal lengths.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    pub t: Vec<f64>,
    pub x: Vec<Vector4<f64>>,
    pub xd: Vec<Vector4<f64>>,
    pub xdd: Vec<Vector4<f64>>,
    pub tau: Vec<Vector4<f64>>,
    /// Sampling period after resampling (s), and whether resampling was needed.
    pub dt: f64,
    pub resampled: bool,
    /// The low-pass cutoff applied to positions and forces (Hz), if any.
    pub cutoff_hz: Option<f64>,
    /// Rates from positions low-passed at [`SHARP_CUTOFF_FACTOR`] x the cutoff (the same as
    /// `xd` without filtering): the Coulomb columns' sign needs the reversals where they are,
    /// not where the smoothed rate puts them.
    pub xd_sharp: Vec<Vector4<f64>>,
}

/// The cutoff of [`Samples::xd_sharp`] relative to the main cutoff (at most a quarter of the
/// sampling rate).
pub const SHARP_CUTOFF_FACTOR: f64 = 5.0;

impl Samples {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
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
        let bytes = std::fs::read(path)
            .map_err(|e| MeasuredError::new(&file, format!("cannot read: {e}")))?;
        let mut run = if bytes.starts_with(b"\x89MCAP") {
            let js = read_mcap(&bytes, opts.topic.as_deref(), &opts.joints)
                .map_err(|m| MeasuredError::new(&file, m))?;
            MeasuredRun {
                source: file.clone(),
                t: js.t,
                q: js.q,
                tau: js.tau,
                force_held: js.force_held,
                cutoff_hz: None,
                cutoff_reason: String::new(),
            }
        } else {
            let text = std::str::from_utf8(&bytes).map_err(|_| {
                MeasuredError::new(&file, "is neither MCAP nor UTF-8 CSV text".to_string())
            })?;
            read_csv(text, &file)?
        };
        run.check()?;
        (run.cutoff_hz, run.cutoff_reason) = match opts.cutoff {
            Cutoff::Off => (None, "no filter (--cutoff 0)".to_string()),
            Cutoff::Hz(fc) => (Some(fc), format!("cutoff {fc} Hz, as given (--cutoff)")),
            Cutoff::Auto => {
                let f = run.spectrum()?;
                (f.cutoff_hz, f.reason)
            }
        };
        run.check_cutoff()?;
        Ok(run)
    }

    /// What the spectra of the run say: the cutoff it calls for and its sensor noise
    /// ([`super::spectrum`]), on the uniform grid.
    pub fn spectrum(&self) -> Result<SpectralFindings, MeasuredError> {
        let (grid, _, series) = uniform(&self.t, &[&self.q, &self.tau]).map_err(|m| self.err(m))?;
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
        let (grid, t, series) = uniform(&self.t, &[&self.q, &self.tau]).map_err(|m| self.err(m))?;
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
        let sharp = self.cutoff_hz.map(|fc| {
            central_differences(
                &filtfilt4(&x, (SHARP_CUTOFF_FACTOR * fc).min(0.25 * fs), fs),
                grid.dt,
            )
            .0
        });
        let (x, tau) = match self.cutoff_hz {
            Some(fc) => (filtfilt4(&x, fc, fs), filtfilt4(&tau, fc, fs)),
            None => (x, tau),
        };
        let (xd, xdd) = central_differences(&x, grid.dt);
        let xd_sharp = sharp.unwrap_or_else(|| xd.clone());
        let edge = self
            .cutoff_hz
            .map_or(1, |fc| ((fs / fc).ceil() as usize).max(1));
        let n = t.len();
        if n < 2 * edge + MIN_SAMPLES {
            return Err(self.err(format!(
                "has {n} samples; with the filter's edges ({edge} each side) at least {} are needed",
                2 * edge + MIN_SAMPLES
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
            xd_sharp: xd_sharp[r].to_vec(),
        })
    }

    fn err(&self, msg: impl Into<String>) -> MeasuredError {
        MeasuredError::new(&self.source, msg)
    }
}

/// Reads the CSV form; every bad row or field is named with its line number (1-based).
pub fn read_csv(text: &str, file: &str) -> Result<MeasuredRun, MeasuredError> {
    let mut lines = text.lines().enumerate();
    let header = lines
        .next()
        .map(|(_, l)| l.trim().trim_start_matches('\u{feff}'))
        .unwrap_or("");
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols != CSV_HEADER.split(',').collect::<Vec<_>>() {
        return Err(MeasuredError::new(
            file,
            format!("line 1: header is '{header}'; must be '{CSV_HEADER}'"),
        ));
    }
    let names: Vec<&str> = CSV_HEADER.split(',').collect();
    let mut run = MeasuredRun {
        source: file.to_string(),
        t: Vec::new(),
        q: Vec::new(),
        tau: Vec::new(),
        force_held: false,
        cutoff_hz: None,
        cutoff_reason: String::new(),
    };
    let mut t0 = None;
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 9 {
            return Err(MeasuredError::new(
                file,
                format!(
                    "line {n}: has {} fields; must have 9 ({CSV_HEADER})",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0; 9];
        for (j, f) in fields.iter().enumerate() {
            v[j] = match f.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => {
                    return Err(MeasuredError::new(
                        file,
                        format!("line {n}, field {}: '{f}' is not a finite number", names[j]),
                    ))
                }
            };
        }
        let t = v[0] - *t0.get_or_insert(v[0]);
        if let Some(&last) = run.t.last() {
            if t <= last {
                return Err(MeasuredError::new(
                    file,
                    format!(
                        "line {n}: t = {} s does not increase (previous {} s); time must increase strictly",
                        v[0],
                        last + t0.unwrap_or(0.0)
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
        let tau = vec![Vector4::new(60.0, 1.0, 2.0, 3.0); n];
        write_csv(&t, &q, &tau)
    }

    #[test]
    fn csv_round_trips_and_errors_name_the_line() {
        let text = csv_run(60);
        let run = read_csv(&text, "r.csv").unwrap();
        assert_eq!(run.t.len(), 60);
        assert_eq!(run.tau[3][0], 60.0);

        let bad = text.replacen("0.32,", "NaN,", 3);
        let e = read_csv(&bad, "r.csv").unwrap_err().to_string();
        assert!(e.starts_with("r.csv: line 2, field q1"), "{e}");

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
