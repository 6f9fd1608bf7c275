//! The MuJoCo side: validation/bench_mujoco.py run once per bench with the tests' Python, kept
//! alive with the model loaded, and asked for one sample at a time (one request line, one JSON
//! line back), so that its samples interleave with the twin's.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Instant;

use serde::Serialize;

use super::accuracy::Accuracy;
use super::config::{BenchConfig, BenchError};
use super::harness::Sample;
use super::pairs::{interleave, Comparison};

/// Where the MuJoCo side runs.
#[derive(Debug, Clone)]
pub struct MujocoSide {
    /// The tests' virtual environment's python.
    pub python: PathBuf,
    /// validation/bench_mujoco.py
    pub script: PathBuf,
    /// The MJCF generated from the benchmarked robot.
    pub mjcf: PathBuf,
}

/// What one MuJoCo sample calls in its C loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MjCall {
    Inverse,
    StepRk4,
    StepImplicitfast,
}

impl MjCall {
    /// The word of the server's `time` request.
    pub fn as_str(self) -> &'static str {
        match self {
            MjCall::Inverse => "inverse",
            MjCall::StepRk4 => "rk4",
            MjCall::StepImplicitfast => "implicitfast",
        }
    }
}

/// What MuJoCo reports besides the interleaved timings.
#[derive(Debug, Clone, Serialize)]
pub struct MujocoResult {
    pub version: String,
    /// mj_step through mujoco.rollout (wall, median of the bench's sample count), for reference.
    pub rollout_rk4_wall_us: Option<f64>,
    pub rollout_implicitfast_wall_us: Option<f64>,
    pub accuracy_rk4: Accuracy,
    pub accuracy_implicitfast: Accuracy,
}

/// The running server.
pub struct MujocoServer {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    cmd: String,
    pub version: String,
}

fn json_f64(v: &serde_json::Value, path: &[&str]) -> Option<f64> {
    path.iter().try_fold(v, |cur, k| cur.get(k))?.as_f64()
}

fn json_axes(v: &serde_json::Value, path: &[&str]) -> Option<[f64; 4]> {
    let a = path.iter().try_fold(v, |cur, k| cur.get(k))?.as_array()?;
    if a.len() != 4 {
        return None;
    }
    Some(std::array::from_fn(|j| a[j].as_f64().unwrap_or(f64::NAN)))
}

impl MujocoServer {
    /// Starts the server and waits until the model is loaded.
    pub fn start(side: &MujocoSide) -> Result<Self, BenchError> {
        let cmd = format!("{} {}", side.python.display(), side.script.display());
        let mut child = Command::new(&side.python)
            .arg(&side.script)
            .arg("--model")
            .arg(&side.mjcf)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| BenchError::Mujoco {
                cmd: cmd.clone(),
                msg: format!("cannot start: {e}"),
            })?;
        let (stdin, stdout) = (child.stdin.take(), child.stdout.take());
        let mut server = Self {
            child,
            stdin: stdin.expect("piped"),
            stdout: BufReader::new(stdout.expect("piped")),
            cmd,
            version: String::new(),
        };
        let ready = server.read_reply()?;
        server.version = ready
            .get("mujoco")
            .and_then(|s| s.as_str())
            .unwrap_or("?")
            .to_string();
        Ok(server)
    }

    fn err(&self, msg: String) -> BenchError {
        BenchError::Mujoco {
            cmd: self.cmd.clone(),
            msg,
        }
    }

    /// The next reply line; at end of output, the server's exit status and last stderr line.
    fn read_reply(&mut self) -> Result<serde_json::Value, BenchError> {
        let mut line = String::new();
        let n = self
            .stdout
            .read_line(&mut line)
            .map_err(|e| self.err(format!("reading its output: {e}")))?;
        if n == 0 {
            let mut stderr = String::new();
            if let Some(mut e) = self.child.stderr.take() {
                let _ = e.read_to_string(&mut stderr);
            }
            let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
            let last = stderr.trim().lines().last().unwrap_or("").to_string();
            return Err(self.err(format!("exited ({status}): {last}")));
        }
        let v: serde_json::Value = serde_json::from_str(&line)
            .map_err(|e| self.err(format!("reply is not JSON ({e}): {}", line.trim())))?;
        match v.get("error").and_then(|e| e.as_str()) {
            Some(e) => Err(self.err(e.to_string())),
            None => Ok(v),
        }
    }

    /// Sends one request line and reads its reply.
    pub fn request(&mut self, line: &str) -> Result<serde_json::Value, BenchError> {
        writeln!(self.stdin, "{line}")
            .and_then(|_| self.stdin.flush())
            .map_err(|e| self.err(format!("sending `{line}`: {e}")))?;
        self.read_reply()
    }

    /// Pins the server to one CPU; false where it cannot be.
    pub fn pin(&mut self, cpu: usize) -> bool {
        self.request(&format!("pin {cpu}")).is_ok()
    }

    /// One sample of `calls` calls: wall and CPU time per call.
    pub fn sample(&mut self, call: MjCall, calls: usize) -> Result<Sample, BenchError> {
        let v = self.request(&format!("time {} {calls}", call.as_str()))?;
        let get = |k: &str| json_f64(&v, &[k]);
        match (get("wall_s"), get("cpu_s")) {
            (Some(w), Some(c)) => Ok(Sample::per_call(w, c, calls)),
            _ => Err(self.err(format!("`time` reply lacks wall_s or cpu_s: {v}"))),
        }
    }

    /// Warms up (doubling batches until `cfg.warmup_s` has passed) and returns the calls per
    /// sample that fill `cfg.batch_s`.
    pub fn calls_per_sample(
        &mut self,
        call: MjCall,
        cfg: &BenchConfig,
    ) -> Result<usize, BenchError> {
        let (start, mut n, mut per_call_us) = (Instant::now(), 1usize, f64::NAN);
        while start.elapsed().as_secs_f64() < cfg.warmup_s || per_call_us.is_nan() {
            per_call_us = self.sample(call, n)?.wall_us;
            n = (n * 2).min(1 << 20);
        }
        Ok(((cfg.batch_s * 1e6 / per_call_us) as usize).clamp(1, 1 << 20))
    }

    /// `cfg.samples` pairs: a twin sample (of `twin_calls` calls), then a MuJoCo sample of
    /// `call`, after MuJoCo's warm-up (the twin's sampler is warmed up by its harness).
    pub fn compare(
        &mut self,
        cfg: &BenchConfig,
        call: MjCall,
        twin_calls: usize,
        twin: impl FnMut() -> Result<Sample, BenchError>,
    ) -> Result<Comparison, BenchError> {
        let n = self.calls_per_sample(call, cfg)?;
        let pairs = interleave(cfg.samples, twin, || self.sample(call, n))?;
        Ok(Comparison::new(&pairs, twin_calls, n))
    }

    /// Median wall time per mj_step through mujoco.rollout over `samples` samples.
    pub fn rollout_wall_us(&mut self, call: MjCall, calls: usize, samples: usize) -> Option<f64> {
        let mut v = Vec::new();
        for _ in 0..=samples {
            let r = self
                .request(&format!("rollout {} {calls}", call.as_str()))
                .ok()?;
            v.push(json_f64(&r, &["wall_s"])? / calls as f64 * 1e6);
        }
        v.remove(0); // warm-up
        Some(super::harness::median(&mut v))
    }

    /// MuJoCo's RK4 and implicitfast error replaying the forces of the exact trace.
    pub fn accuracy(&mut self, exact_trace: &Path) -> Result<(Accuracy, Accuracy), BenchError> {
        let v = self.request(&format!("accuracy {}", exact_trace.display()))?;
        let one = |k: &str| -> Option<Accuracy> {
            Some(Accuracy::new(
                json_axes(&v, &[k, "max_abs_x"])?,
                json_axes(&v, &[k, "max_abs_xd"])?,
                json_f64(&v, &[k, "max_closure_error"]),
            ))
        };
        match (one("rk4"), one("implicitfast")) {
            (Some(a), Some(b)) => Ok((a, b)),
            _ => Err(self.err(format!("`accuracy` reply lacks a figure: {v}"))),
        }
    }
}

impl Drop for MujocoServer {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "quit").and_then(|_| self.stdin.flush());
        let _ = self.child.wait();
    }
}
