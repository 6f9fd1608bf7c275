//! The speed targets, judged on CPU time; the ratios to MuJoCo on the median of the
//! interleaved pair ratios. docs/performance.md ("Targets") says where each comes from.

use super::report::*;

const ANALYTIC: &str = "analytic model";
const RAPIER: &str = "rapier plant";
const GA: &str = "GA-CTC";
const IDENTIFY: &str = "identification";
const ESTIMATOR: &str = "online estimator";
const MUJOCO: &str = "vs MuJoCo";

fn ratio_words(r: Option<f64>) -> String {
    r.map_or("unavailable".into(), |r| format!("{r:.1}x"))
}

/// The targets of the twin on its own: model, whole runs, GA.
fn own_targets(r: &BenchReport, add: &mut impl FnMut(&str, &str, String, Option<bool>)) {
    add(
        ANALYTIC,
        "M, C, G, J evaluation <= 1 us",
        format!("{:.3} us CPU", r.model_eval_cpu_us),
        Some(r.model_eval_cpu_us <= 1.0),
    );
    let scale = 10.0 / r.config.run_duration_s; // quick runs are shorter: scale to 10 s
    let run = r.run_of("analytic", "ctc");
    add(
        ANALYTIC,
        "10-s CTC run on the analytic plant <= 60 ms and >= 150x real time",
        run.and_then(|x| x.cpu_ms.zip(x.real_time_factor_cpu))
            .map_or("failed".into(), |(ms, rtf)| {
                format!("{:.1} ms CPU per 10 s, {rtf:.0}x real time", ms * scale)
            }),
        run.and_then(|x| x.cpu_ms.zip(x.real_time_factor_cpu))
            .map(|(ms, rtf)| ms * scale <= 60.0 && rtf >= 150.0),
    );
    let rapier_run = r
        .run_of("rapier", "ctc")
        .and_then(|x| x.real_time_factor_cpu);
    add(
        RAPIER,
        "10-s CTC run on the rapier plant >= 30x real time",
        rapier_run.map_or("unavailable".into(), |f| format!("{f:.0}x real time (CPU)")),
        rapier_run.map(|f| f >= 30.0),
    );
    let ev = r.ga_tuning_event;
    add(
        GA,
        "one GA tuning event (4 axes) <= 0.5 ms",
        ev.map_or("unavailable".into(), |e| {
            format!(
                "{:.0} us CPU ({:.0} wall) = {:.1} % of the {} ms tuning period",
                e.cpu_us,
                e.wall_us,
                100.0 * e.period_fraction_cpu,
                e.tuning_period_ms
            )
        }),
        ev.map(|e| e.cpu_us <= 500.0),
    );
    let ga_run = r.run_of("analytic", "ga-ctc").and_then(|x| x.cpu_ms);
    add(
        GA,
        "10-s GA-CTC run on the analytic plant <= 1 s",
        ga_run.map_or("unavailable".into(), |ms| {
            format!("{:.0} ms CPU per 10 s", ms * scale)
        }),
        ga_run.map(|ms| ms * scale <= 1000.0),
    );
    add(
        IDENTIFY,
        "identify of 20 s at 1 kHz <= 1 s",
        format!(
            "{:.0} ms CPU ({:.0} wall)",
            r.identify_cpu_ms, r.identify_ms
        ),
        Some(r.identify_cpu_ms <= 1000.0),
    );
    add(
        ESTIMATOR,
        "one update <= 5 us",
        format!("{:.1} us CPU", r.estimator_update_cpu_us),
        Some(r.estimator_update_cpu_us <= 5.0),
    );
}

/// The targets against MuJoCo and the bench's own duration.
fn mujoco_targets(r: &BenchReport, add: &mut impl FnMut(&str, &str, String, Option<bool>)) {
    let model = r.ratio_cpu(MODEL_VS_INVERSE).map(|p| p.median);
    add(
        MUJOCO,
        "model evaluation >= 2x faster than mj_inverse",
        ratio_words(model),
        model.map(|s| s >= 2.0),
    );
    let analytic = r.ratio_cpu(ANALYTIC_VS_RK4).map(|p| p.median);
    let acc_ok = r.analytic_rk4_max_error <= r.mj_rk4_max_error;
    add(
        MUJOCO,
        "analytic period >= 3x faster than mj_step RK4, at equal or better accuracy",
        format!(
            "{}; error {:.1e} vs {:.1e}",
            ratio_words(analytic),
            r.analytic_rk4_max_error,
            r.mj_rk4_max_error
        ),
        analytic.map(|s| s >= 3.0 && acc_ok),
    );
    let slowdown = r.ratio_cpu(RAPIER_VS_IMPLICITFAST).map(|p| 1.0 / p.median);
    add(
        MUJOCO,
        "rapier period <= 5x slower than mj_step implicitfast",
        slowdown.map_or("unavailable".into(), |s| format!("{s:.1}x slower")),
        slowdown.map(|s| s <= 5.0),
    );
    add(
        MUJOCO,
        "the bench runs in under 2 minutes",
        format!("{:.0} s", r.elapsed_s),
        Some(r.elapsed_s < 120.0),
    );
}

/// Every target, in the order of the printed list.
pub fn targets(r: &BenchReport) -> Vec<Target> {
    let mut t = Vec::new();
    let mut add = |area: &str, target: &str, measured: String, met: Option<bool>| {
        t.push(Target {
            area: area.into(),
            target: target.into(),
            measured,
            met,
        })
    };
    own_targets(r, &mut add);
    mujoco_targets(r, &mut add);
    t
}
