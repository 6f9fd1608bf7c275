//! The printed table and target lines.

use super::{BenchReport, Timing};

fn us(t: Option<&Timing>) -> String {
    t.map_or("unavailable".into(), |t| {
        format!("{:.3} / {:.3} us", t.wall_us, t.cpu_us)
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

fn ratio(twin: Option<&Timing>, mj: Option<&Timing>) -> String {
    match (twin, mj) {
        (Some(a), Some(b)) => format!(
            "{} ({} wall)",
            speed_word(b.cpu_us / a.cpu_us),
            speed_word(b.wall_us / a.wall_us)
        ),
        _ => String::new(),
    }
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

/// The one table: each figure (wall / CPU), MuJoCo's beside it, the ratio (CPU time; wall in
/// brackets) and the accuracy of each timed plant setting.
pub fn format_table(r: &BenchReport) -> String {
    let t = |k: &str| r.timings.get(k).and_then(|v| v.as_ref());
    let err = |k: &str| {
        r.accuracy.get(k).map_or(String::new(), |a| {
            a.as_ref()
                .map_or("unavailable".into(), |a| format!("{:.1e}", a.max_x))
        })
    };
    let mut rows: Vec<[String; 6]> = vec![[
        "figure".into(),
        "twin (wall / CPU)".into(),
        "MuJoCo (wall / CPU)".into(),
        "twin vs MuJoCo (CPU)".into(),
        "twin error".into(),
        "MuJoCo error".into(),
    ]];
    // (label, twin timing, MuJoCo timing, twin accuracy, MuJoCo accuracy)
    let spec = [
        (
            "1 model M,C,G,J vs mj_inverse",
            "model_eval",
            "mj_inverse",
            "",
            "",
        ),
        (
            "2 analytic period (RK4) vs mj_step RK4",
            "analytic_period",
            "mj_step_rk4",
            "analytic_rk4",
            "mj_rk4",
        ),
        (
            "  analytic period vs mj_step implicitfast",
            "analytic_period",
            "mj_step_implicitfast",
            "analytic_rk4",
            "mj_implicitfast",
        ),
        (
            "  analytic period, default friction + disturbance",
            "analytic_period_imperfect",
            "",
            "",
            "",
        ),
        (
            "3 rapier period vs mj_step implicitfast",
            "rapier_period",
            "mj_step_implicitfast",
            "rapier",
            "mj_implicitfast",
        ),
        (
            "  rapier period, default friction + disturbance",
            "rapier_period_imperfect",
            "",
            "",
            "",
        ),
        (
            "  rapier period, multibody 1x3x2",
            "rapier_multibody_period",
            "mj_step_implicitfast",
            "rapier_multibody",
            "mj_implicitfast",
        ),
        ("4 CTC step", "ctc_step", "", "", ""),
        (
            "  GA-CTC step, amortised per period",
            "ga_ctc_period",
            "",
            "",
            "",
        ),
    ];
    for (label, tw, mj, ea, em) in spec {
        let mj_t = t(mj);
        rows.push([
            label.into(),
            us(t(tw)),
            mj_t.map_or(String::new(), |m| us(Some(m))),
            ratio(t(tw), mj_t),
            err(ea),
            err(em),
        ]);
    }
    rows.push([
        "  GA tuning event (4 axes)".into(),
        r.ga_tuning_event.map_or("unavailable".into(), |e| {
            format!(
                "{:.1} / {:.1} us = {:.1} % of {} ms",
                e.wall_us,
                e.cpu_us,
                100.0 * e.period_fraction_cpu,
                e.tuning_period_ms
            )
        }),
        String::new(),
        String::new(),
        String::new(),
        String::new(),
    ]);
    // A whole run beside the same number of bare mj_step calls (implicitfast, no controller).
    let mj = r.mujoco.mj_step_implicitfast;
    for run in &r.runs {
        let steps = (run.duration_s * 1e3).round();
        let (mj_wall, mj_cpu) = (mj.wall_us * steps * 1e-3, mj.cpu_us * steps * 1e-3);
        let twin = match (run.wall_ms, run.cpu_ms, run.real_time_factor_cpu) {
            (Some(w), Some(c), Some(f)) => format!(
                "{w:.1} / {c:.1} ms: {f:.0}x real time, {:.1} runs/s/core",
                run.runs_per_s_per_core.unwrap_or(f64::NAN)
            ),
            _ => "unavailable".into(),
        };
        rows.push([
            format!(
                "5 {}-s run {} + {}",
                run.duration_s, run.plant, run.controller
            ),
            twin,
            format!("{mj_wall:.1} / {mj_cpu:.1} ms (mj_step only)"),
            run.cpu_ms.map_or(String::new(), |c| speed_word(mj_cpu / c)),
            String::new(),
            String::new(),
        ]);
    }
    aligned(&rows)
}

/// The targets, one line each: "issue N: target -- measured -> met".
pub fn format_targets(r: &BenchReport) -> String {
    r.targets
        .iter()
        .map(|t| {
            let met = match t.met {
                Some(true) => "met",
                Some(false) => "NOT met",
                None => "unavailable",
            };
            format!(
                "issue {}: {} -- {} -> {met}\n",
                t.issue, t.target, t.measured
            )
        })
        .collect()
}
