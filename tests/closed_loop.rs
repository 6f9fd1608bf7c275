//! CTC on the analytic plant: with a perfect model the tracking error obeys the
//! closed-loop error equation (44), e_dd + Kd e_dot + Kp e = 0.

use upsps_twin::record::series::SeriesRecorder;
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::scenario::Scenario;

fn ideal_scenario() -> Scenario {
    let mut s = Scenario::default();
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    s.duration = 3.0;
    s
}

/// Eq. (44) for one axis with zero-order hold: u_k = -(Kd e_dot_k + Kp e_k) held over dt.
fn sampled_eq44(kp: f64, kd: f64, e0: f64, dt: f64, n: usize) -> Vec<f64> {
    let (mut e, mut ed) = (e0, 0.0);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(e);
        let u = -(kd * ed + kp * e);
        e += ed * dt + 0.5 * u * dt * dt;
        ed += u * dt;
    }
    out
}

/// Eq. (44) in continuous time: two real roots s1, s2 for the Table III gains.
fn continuous_eq44(kp: f64, kd: f64, e0: f64, t: f64) -> f64 {
    let disc = (kd * kd - 4.0 * kp).sqrt();
    let (s1, s2) = ((-kd + disc) / 2.0, (-kd - disc) / 2.0);
    e0 * (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s2 - s1)
}

#[test]
fn ctc_error_follows_the_closed_loop_error_equation() {
    let scenario = ideal_scenario();
    let mut rec = SeriesRecorder::default();
    let result = run_scenario(&scenario, &RobotParams::default(), &mut rec).unwrap();
    assert!(result.completed(), "{:?}", result.error());
    let n = rec.samples.len();
    let (kp, kd, dt) = (5000.0, 2000.0, scenario.control_period);
    for axis in 0..4 {
        let e0 = scenario.initial.error[axis];
        let sampled = sampled_eq44(kp, kd, e0, dt, n);
        let mut worst_sampled = 0.0f64;
        let mut worst_cont = 0.0f64;
        for (k, p) in rec.samples.iter().enumerate() {
            let (t, e) = (p.t, p.error());
            worst_sampled = worst_sampled.max((e[axis] - sampled[k]).abs());
            worst_cont = worst_cont.max((e[axis] - continuous_eq44(kp, kd, e0, t)).abs());
        }
        // The plant integrates the full nonlinear dynamics with RK4; only the variation of
        // M(x), C, G within one period separates it from the sampled error equation.
        assert!(
            worst_sampled < 1e-5 * e0,
            "axis {axis}: |e - e_eq44,sampled| = {worst_sampled:e}"
        );
        // Zero-order hold shifts the fast mode (Kd dt = 2) but barely the slow one.
        assert!(
            worst_cont < 2e-2 * e0,
            "axis {axis}: |e - e_eq44| = {worst_cont:e}"
        );
    }
    // The slow mode decays as exp(s1 t), s1 = -2.5 1/s: after 3 s, e ~ 5.5e-4 e0.
    let last = rec.samples.last().unwrap().error();
    assert!(
        last.amax() < 1e-3 * 1e-3 && last.amax() > 1e-4 * 1e-3,
        "{last}"
    );
}

#[test]
fn disturbance_and_friction_make_the_error_larger() {
    let ideal = run_scenario(
        &ideal_scenario(),
        &RobotParams::default(),
        &mut SeriesRecorder::default(),
    )
    .unwrap();
    let mut s = ideal_scenario();
    s.friction.enabled = true;
    s.disturbance.enabled = true;
    let real = run_scenario(&s, &RobotParams::default(), &mut SeriesRecorder::default()).unwrap();
    for axis in 0..4 {
        let (a, b) = (ideal.axes.get(axis), real.axes.get(axis));
        // The slow mode of Eq. 44 (time constant 0.4 s) dominates early; compare at the end.
        assert!(
            b.final_abs_error > 10.0 * a.final_abs_error,
            "axis {axis}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn mismatch_reaches_the_plant_only() {
    let mut s = ideal_scenario();
    s.mismatch.platform_mass_scale = 1.2;
    let r = run_scenario(&s, &RobotParams::default(), &mut SeriesRecorder::default()).unwrap();
    let ideal = run_scenario(
        &ideal_scenario(),
        &RobotParams::default(),
        &mut SeriesRecorder::default(),
    )
    .unwrap();
    // A heavier platform than the model: gravity is under-compensated along z.
    let (a, b) = (ideal.axes.z.final_abs_error, r.axes.z.final_abs_error);
    assert!(b > 10.0 * a, "final |e_z|: matched {a:e}, mismatched {b:e}");
}

#[test]
fn same_scenario_same_summary() {
    let a = run_scenario(
        &Scenario::default(),
        &RobotParams::default(),
        &mut SeriesRecorder::default(),
    )
    .unwrap();
    let b = run_scenario(
        &Scenario::default(),
        &RobotParams::default(),
        &mut SeriesRecorder::default(),
    )
    .unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}
