//! The MuJoCo side: runs validation/bench_mujoco.py with the tests' Python and reads its JSON.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Serialize;

use super::{Accuracy, BenchConfig, BenchError, Timing};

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

#[derive(Debug, Clone, Serialize)]
pub struct MujocoResult {
    pub version: String,
    pub mj_inverse: Timing,
    pub mj_step_rk4: Timing,
    pub mj_step_implicitfast: Timing,
    /// mj_step through mujoco.rollout (wall), for reference.
    pub rollout_rk4_wall_us: Option<f64>,
    pub rollout_implicitfast_wall_us: Option<f64>,
    pub accuracy_rk4: Accuracy,
    pub accuracy_implicitfast: Accuracy,
}

fn json_f64(v: &serde_json::Value, path: &[&str]) -> Option<f64> {
    let mut cur = v;
    for k in path {
        cur = cur.get(k)?;
    }
    cur.as_f64()
}

fn json_axes(v: &serde_json::Value, path: &[&str]) -> Option<[f64; 4]> {
    let mut cur = v;
    for k in path {
        cur = cur.get(k)?;
    }
    let a = cur.as_array()?;
    if a.len() != 4 {
        return None;
    }
    Some(std::array::from_fn(|j| a[j].as_f64().unwrap_or(f64::NAN)))
}

impl MujocoSide {
    pub fn run(&self, exact_trace: &Path, cfg: &BenchConfig) -> Result<MujocoResult, BenchError> {
        let mut cmd = Command::new(&self.python);
        cmd.arg(&self.script)
            .arg("--model")
            .arg(&self.mjcf)
            .arg("--exact")
            .arg(exact_trace)
            .arg("--repeats")
            .arg(cfg.mj_repeats.to_string())
            .arg("--calls")
            .arg(cfg.mj_calls.to_string());
        let text = format!("{} {}", self.python.display(), self.script.display());
        let err = |msg: String| BenchError::Mujoco {
            cmd: text.clone(),
            msg,
        };
        let out = cmd
            .output()
            .map_err(|e| err(format!("cannot start: {e}")))?;
        if !out.status.success() {
            let stderr = String::from_utf8_lossy(&out.stderr);
            let last = stderr.trim().lines().last().unwrap_or("").to_string();
            return Err(err(format!("exited with {}: {last}", out.status)));
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .map_err(|e| err(format!("output is not JSON: {e}")))?;
        let missing = |k: &str| err(format!("output lacks `{k}`"));
        let timing = |k: &str| -> Result<Timing, BenchError> {
            Ok(Timing {
                wall_us: json_f64(&v, &[k, "wall_us"]).ok_or_else(|| missing(k))?,
                cpu_us: json_f64(&v, &[k, "cpu_us"]).ok_or_else(|| missing(k))?,
                samples: json_f64(&v, &[k, "samples"]).unwrap_or(0.0) as usize,
                calls_per_sample: json_f64(&v, &[k, "calls_per_sample"]).unwrap_or(0.0) as usize,
            })
        };
        let accuracy = |k: &str| -> Result<Accuracy, BenchError> {
            let p = ["accuracy", k];
            Ok(Accuracy::new(
                json_axes(&v, &[p[0], p[1], "max_abs_x"]).ok_or_else(|| missing(k))?,
                json_axes(&v, &[p[0], p[1], "max_abs_xd"]).ok_or_else(|| missing(k))?,
                json_f64(&v, &[p[0], p[1], "max_closure_error"]),
            ))
        };
        Ok(MujocoResult {
            version: v
                .get("mujoco")
                .and_then(|s| s.as_str())
                .unwrap_or("?")
                .to_string(),
            mj_inverse: timing("mj_inverse")?,
            mj_step_rk4: timing("mj_step_rk4")?,
            mj_step_implicitfast: timing("mj_step_implicitfast")?,
            rollout_rk4_wall_us: json_f64(&v, &["mj_step_rk4", "rollout_wall_us"]),
            rollout_implicitfast_wall_us: json_f64(
                &v,
                &["mj_step_implicitfast", "rollout_wall_us"],
            ),
            accuracy_rk4: accuracy("rk4")?,
            accuracy_implicitfast: accuracy("implicitfast")?,
        })
    }
}
