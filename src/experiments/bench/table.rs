//! The printed table and target lines.

use super::harness::Timing;
use super::pairs::PairRatio;
use super::report::*;

/// Wall / CPU time per call, in ms from 10 ms up (an identification), else in us.
fn us(t: Option<&Timing>) -> String {
    t.map_or("unavailable".into(), |t| {
        if t.cpu_us >= 1e4 {
            format!("{:.1} / {:.1} ms", 1e-3 * t.wall_us, 1e-3 * t.cpu_us)
        } else {
            format!("{:.3} / {:.3} us", t.wall_us, t.cpu_us)
        }
    })
}

/// "3.2x faster" or "1.5x slower" for MuJoCo's time over the twin's.
fn speed_word(mj_over_twin: f64) -> String {
    if mj_over_twin >= 1.0 {
        format!("{mj_over_twin:.1}x faster")
    } else {
        format!("{:.1}x slower", 1.0 / mj_over_twin)
    }
}

/// The interquartile range in the same words as the median: "[3.1, 3.3]".
fn spread(r: &PairRatio) -> String {
    let (lo, hi) = if r.median >= 1.0 {
        (r.q1, r.q3)
    } else {
        (1.0 / r.q3, 1.0 / r.q1)
    };
    format!("[{lo:.2}, {hi:.2}]")
}

/// The CPU pair ratio with its interquartile range, and the wall pair ratio.
fn ratio(cpu: &PairRatio, wall: &PairRatio) -> String {
    format!(
        "{} {} ({} wall)",
        speed_word(cpu.median),
        spread(cpu),
        speed_word(wall.median)
    )
}

fn aligned(rows: &[[String; 6]]) -> String {
    let widths: Vec<usize> = (0..6)
        .map(|c| rows.iter().map(|r| r[c].len()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for (k, r) in rows.iter().enumerate() {
        let cells: Vec<String> = r
            .iter()
            .zip(&widths)
            .map(|(s, w)| format!("{s:<w$}"))
            .collect();
        out += cells.join("  ").trim_end();
        out += "\n";
        if k == 0 {
            out += &"-".repeat(widths.iter().sum::<usize>() + 10);
            out += "\n";
        }
    }
    out
}

/// (label, comparison key) of the rows timed against MuJoCo.
const COMPARED: [(&str, &str, &str, &str); 5] = [
    ("1 model M,C,G,J vs mj_inverse", MODEL_VS_INVERSE, "", ""),
    (
        "2 analytic period (RK4) vs mj_step RK4",
        ANALYTIC_VS_RK4,
        "analytic_rk4",
        "mj_rk4",
    ),
    (
        "  analytic period vs mj_step implicitfast",
        ANALYTIC_VS_IMPLICITFAST,
        "analytic_rk4",
        "mj_implicitfast",
    ),
    (
        "3 rapier period vs mj_step implicitfast",
        RAPIER_VS_IMPLICITFAST,
        "rapier",
        "mj_implicitfast",
    ),
    (
        "  rapier period, multibody 1x3x2",
        MULTIBODY_VS_IMPLICITFAST,
        "rapier_multibody",
        "mj_implicitfast",
    ),
];

/// (label, timing key) of the twin's rows without a MuJoCo counterpart.
const OWN: [(&str, &str); 6] = [
    (
        "  analytic period, default friction + disturbance",
        "analytic_period_imperfect",
    ),
    (
        "  rapier period, default friction + disturbance",
        "rapier_period_imperfect",
    ),
    ("4 CTC step", "ctc_step"),
    ("  GA-CTC step, amortised per period", "ga_ctc_period"),
    ("  online estimator update", "estimator_update"),
    ("  identify, 20 s at 1 kHz", "identify"),
];

fn row(cells: [&str; 6]) -> [String; 6] {
    cells.map(str::to_string)
}

fn compared_rows(r: &BenchReport, rows: &mut Vec<[String; 6]>) {
    let err = |k: &str| {
        r.accuracy.get(k).map_or(String::new(), |a| {
            a.as_ref()
                .map_or("unavailable".into(), |a| format!("{:.1e}", a.max_x))
        })
    };
    for (label, key, ea, em) in COMPARED {
        let c = r.comparison(key);
        rows.push([
            label.into(),
            us(c.map(|c| &c.twin)),
            c.map_or(String::new(), |c| us(Some(&c.mujoco))),
            c.map_or(String::new(), |c| ratio(&c.ratio_cpu, &c.ratio_wall)),
            err(ea),
            err(em),
        ]);
    }
}

fn run_rows(r: &BenchReport, rows: &mut Vec<[String; 6]>) {
    for run in &r.runs {
        let twin = match (run.wall_ms, run.cpu_ms, run.real_time_factor_cpu) {
            (Some(w), Some(c), Some(f)) => format!(
                "{w:.1} / {c:.1} ms: {f:.0}x real time, {:.1} runs/s/core",
                run.runs_per_s_per_core.unwrap_or(f64::NAN)
            ),
            _ => "unavailable".into(),
        };
        let mj = match (run.mj_wall_ms, run.mj_cpu_ms) {
            (Some(w), Some(c)) => format!("{w:.1} / {c:.1} ms ({} mj_step)", run.mj_steps),
            _ => String::new(),
        };
        let label = format!(
            "5 {}-s run {} + {}",
            run.duration_s, run.plant, run.controller
        );
        let ratio = match (&run.ratio_cpu, &run.ratio_wall) {
            (Some(c), Some(w)) => ratio(c, w),
            _ => String::new(),
        };
        rows.push([label, twin, mj, ratio, String::new(), String::new()]);
    }
}

/// The one table: each figure (wall / CPU), MuJoCo's beside it, the ratio (the median of the
/// interleaved pairs' CPU-time ratios with their interquartile range; wall in brackets) and the
/// accuracy of each timed plant setting.
pub fn format_table(r: &BenchReport) -> String {
    let mut rows = vec![row([
        "figure",
        "twin (wall / CPU)",
        "MuJoCo (wall / CPU)",
        "twin vs MuJoCo (CPU, median of pairs [IQR])",
        "twin error",
        "MuJoCo error",
    ])];
    compared_rows(r, &mut rows);
    for (label, key) in OWN {
        rows.push([
            label.into(),
            us(r.timing(key)),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
        ]);
    }
    let tuning = r.ga_tuning_event.map_or("unavailable".into(), |e| {
        format!(
            "{:.1} / {:.1} us = {:.1} % of {} ms",
            e.wall_us,
            e.cpu_us,
            100.0 * e.period_fraction_cpu,
            e.tuning_period_ms
        )
    });
    rows.push(row(["  GA tuning event (4 axes)", &tuning, "", "", "", ""]));
    run_rows(r, &mut rows);
    aligned(&rows)
}

/// The targets, one line each: "area: target -- measured -> met".
pub fn format_targets(r: &BenchReport) -> String {
    r.targets
        .iter()
        .map(|t| {
            let met = match t.met {
                Some(true) => "met",
                Some(false) => "NOT met",
                None => "unavailable",
            };
            format!("{}: {} -- {} -> {met}\n", t.area, t.target, t.measured)
        })
        .collect()
}
