//! The speed targets of issues 2, 3, 5 and 8, judged on CPU time.

use super::{BenchReport, RunTiming, Target};

fn run_of<'a>(r: &'a BenchReport, plant: &str, controller: &str) -> Option<&'a RunTiming> {
    r.runs
        .iter()
        .find(|x| x.plant == plant && x.controller == controller)
}

/// The speed targets of issues 2, 3, 5 and 8, judged on CPU time (see the module doc).
pub fn targets(r: &BenchReport) -> Vec<Target> {
    let mut t = Vec::new();
    let mut add = |issue, target: &str, measured: String, met: Option<bool>| {
        t.push(Target {
            issue,
            target: target.into(),
            measured,
            met,
        })
    };
    add(
        2,
        "M, C, G, J evaluation <= 1 us",
        format!("{:.3} us CPU", r.model_eval_cpu_us),
        Some(r.model_eval_cpu_us <= 1.0),
    );
    let scale = 10.0 / r.config.run_duration_s; // quick runs are shorter: scale to 10 s
    match run_of(r, "analytic", "ctc").and_then(|x| x.cpu_ms.zip(x.real_time_factor_cpu)) {
        Some((ms, rtf)) => add(
            2,
            "10-s CTC run on the analytic plant <= 60 ms and >= 150x real time",
            format!("{:.1} ms CPU per 10 s, {rtf:.0}x real time", ms * scale),
            Some(ms * scale <= 60.0 && rtf >= 150.0),
        ),
        None => add(
            2,
            "10-s CTC run on the analytic plant",
            "failed".into(),
            None,
        ),
    }
    let rapier_run = run_of(r, "rapier", "ctc").and_then(|x| x.real_time_factor_cpu);
    add(
        3,
        "10-s CTC run on the rapier plant >= 30x real time",
        rapier_run.map_or("unavailable".into(), |f| format!("{f:.0}x real time (CPU)")),
        rapier_run.map(|f| f >= 30.0),
    );
    let ev = r.ga_tuning_event;
    add(
        5,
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
    let ga_run = run_of(r, "analytic", "ga-ctc").and_then(|x| x.cpu_ms);
    add(
        5,
        "10-s GA-CTC run on the analytic plant <= 1 s",
        ga_run.map_or("unavailable".into(), |ms| {
            format!("{:.0} ms CPU per 10 s", ms * scale)
        }),
        ga_run.map(|ms| ms * scale <= 1000.0),
    );
    let speedup = r.mj_inverse_cpu_us / r.model_eval_cpu_us;
    add(
        8,
        "model evaluation >= 2x faster than mj_inverse",
        format!("{speedup:.1}x"),
        Some(speedup >= 2.0),
    );
    let speedup = r.mj_step_rk4_cpu_us / r.analytic_period_cpu_us;
    let acc_ok = r.analytic_rk4_max_error <= r.mj_rk4_max_error;
    add(
        8,
        "analytic period >= 3x faster than mj_step RK4, at equal or better accuracy",
        format!(
            "{speedup:.1}x; error {:.1e} vs {:.1e}",
            r.analytic_rk4_max_error, r.mj_rk4_max_error
        ),
        Some(speedup >= 3.0 && acc_ok),
    );
    let slowdown = r
        .rapier_period_cpu_us
        .map(|p| p / r.mj_step_implicitfast_cpu_us);
    add(
        8,
        "rapier period <= 5x slower than mj_step implicitfast",
        slowdown.map_or("unavailable".into(), |s| format!("{s:.1}x slower")),
        slowdown.map(|s| s <= 5.0),
    );
    add(
        8,
        "the bench runs in under 2 minutes",
        format!("{:.0} s", r.elapsed_s),
        Some(r.elapsed_s < 120.0),
    );
    t
}
