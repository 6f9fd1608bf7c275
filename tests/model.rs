//! Checks of the analytic model (docs/model.md, Checks): Jacobian, forward kinematics,
//! M, C, G, the power balance, and the two variants.

use nalgebra::Vector4;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use upsps_twin::robot::checks::check_pose;
use upsps_twin::robot::dynamics::{
    evaluate, forward_dynamics, inverse_dynamics, kinetic_energy, potential_energy,
};
use upsps_twin::robot::forward_kinematics::forward_kinematics;
use upsps_twin::robot::kinematics::{inverse_kinematics, limb_accelerations, update_kinematics};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, Variant};

fn model(variant: Variant) -> RobotModel {
    RobotModel::new(&RobotParams::default(), variant)
}

/// A random pose in the paper's workspace, away from the yaw singularity at phi = 0.
fn random_pose(rng: &mut ChaCha8Rng) -> Vector4<f64> {
    random_pose_below(rng, 1e4)
}

fn random_pose_below(rng: &mut ChaCha8Rng, max_cond: f64) -> Vector4<f64> {
    let d = std::f64::consts::PI / 180.0;
    loop {
        let x = Vector4::new(
            rng.random_range(0.30..0.34),
            rng.random_range(-12.0..12.0) * d,
            rng.random_range(-12.0..12.0) * d,
            rng.random_range(-15.0..15.0) * d,
        );
        // Keep to well-conditioned poses: |tilt| or |yaw| of a few degrees.
        let m = model(Variant::Exact);
        let mut data = ModelData::new();
        update_kinematics(&m, &mut data, &x, &Vector4::zeros());
        if let Ok(c) = check_pose(&m, &data) {
            if c < max_cond {
                return x;
            }
        }
    }
}

fn random_rate(rng: &mut ChaCha8Rng, scale: f64) -> Vector4<f64> {
    Vector4::from_fn(|i, _| rng.random_range(-1.0..1.0) * if i == 0 { 0.1 * scale } else { scale })
}

#[test]
fn jacobian_matches_finite_differences_of_the_inverse_kinematics() {
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let x = random_pose(&mut rng);
        update_kinematics(&m, &mut data, &x, &Vector4::zeros());
        let h = 1e-6;
        let mut fd = nalgebra::Matrix4::zeros();
        for k in 0..4 {
            let mut dx = Vector4::zeros();
            dx[k] = h;
            let col =
                (inverse_kinematics(&m, &(x + dx)) - inverse_kinematics(&m, &(x - dx))) / (2.0 * h);
            fd.set_column(k, &col);
        }
        let rel = (fd - data.jac).amax() / data.jac.amax();
        worst = worst.max(rel);
    }
    assert!(
        worst < 1e-8,
        "max relative error of J vs finite differences: {worst:e}"
    );
}

#[test]
fn limb_velocities_and_accelerations_match_differentiated_inverse_kinematics() {
    // q_dot = J x_dot (Eq. 7) and q_dd = J x_dd + J_dot x_dot (Eq. 19), along x(t) = x0 + v t + a t^2 / 2.
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..50 {
        let x0 = random_pose(&mut rng);
        let v = random_rate(&mut rng, 0.5);
        let a = random_rate(&mut rng, 2.0);
        let q = |t: f64| inverse_kinematics(&m, &(x0 + v * t + a * (0.5 * t * t)));
        let h = 1e-4;
        let qd_fd = (q(h) - q(-h)) / (2.0 * h);
        let qdd_fd = (q(h) - q(0.0) * 2.0 + q(-h)) / (h * h);
        update_kinematics(&m, &mut data, &x0, &v);
        assert!(
            (data.qd - qd_fd).amax() < 1e-7 * qd_fd.amax().max(1e-3),
            "qd {} vs {qd_fd}",
            data.qd
        );
        let qdd = limb_accelerations(&data, &a);
        assert!(
            (qdd - qdd_fd).amax() < 1e-5 * qdd_fd.amax().max(1e-2),
            "qdd {qdd} vs {qdd_fd}"
        );
    }
}

#[test]
fn forward_kinematics_inverts_the_inverse_kinematics() {
    let m = model(Variant::Exact);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let d = std::f64::consts::PI / 180.0;
    let mut worst = 0.0f64;
    for _ in 0..100 {
        // Near the yaw fold (cond(J) ~ 1e4) two FK branches lie within a degree of each other.
        let x = random_pose_below(&mut rng, 1e3);
        let q = inverse_kinematics(&m, &x);
        // Start half a degree / millimetre away, as from the previous control period (far guesses
        // may land on the mirror solution across the yaw singularity: FK is not unique).
        let guess = x + Vector4::new(5e-4, 0.5 * d, -0.5 * d, 0.5 * d);
        let xs = forward_kinematics(&m, &q, &guess).expect("converges");
        worst = worst.max((xs - x).amax());
    }
    assert!(worst < 1e-10, "FK(IK(x)) - x = {worst:e}");
}

#[test]
fn forward_kinematics_reports_what_it_cannot_do() {
    let m = model(Variant::Exact);
    let x = Vector4::new(0.313, 0.05, 0.05, -0.1);
    let mut q = inverse_kinematics(&m, &x);
    q[1] = 0.45; // leg 1 past its stroke, unreachable together with the others
    let err = forward_kinematics(&m, &q, &x).unwrap_err().to_string();
    assert!(
        err.contains("stroke") || err.contains("converge") || err.contains("singular"),
        "{err}"
    );
}

#[test]
fn inverse_dynamics_with_a_rank_deficient_jacobian_says_so_without_a_made_up_limit() {
    let m = model(Variant::Exact);
    let mut d = ModelData::new();
    evaluate(
        &m,
        &mut d,
        &Vector4::new(0.313, 0.05, 0.05, -0.1),
        &Vector4::zeros(),
    );
    // Two equal rows: limb 3 moves exactly as limb 2, and J^T has no inverse.
    let row = d.jac.row(2).into_owned();
    d.jac.set_row(3, &row);
    let msg = inverse_dynamics(&d, &Vector4::zeros(), &Vector4::zeros())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("singular") && !msg.contains("limit"), "{msg}");
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_c_vanishes_at_rest() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for variant in [Variant::Exact, Variant::Paper] {
        let m = model(variant);
        let mut data = ModelData::new();
        for _ in 0..200 {
            let x = random_pose(&mut rng);
            evaluate(&m, &mut data, &x, &random_rate(&mut rng, 1.0));
            let mm = data.mass;
            assert!(
                (mm - mm.transpose()).amax() < 1e-14 * mm.amax(),
                "M not symmetric"
            );
            let eig = mm.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "M not positive definite: {eig}");
            evaluate(&m, &mut data, &x, &Vector4::zeros());
            assert!(data.coriolis.amax() < 1e-15, "C at rest: {}", data.coriolis);
        }
    }
}

#[test]
fn gravity_term_is_the_gradient_of_the_potential_energy() {
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100 {
        let x = random_pose(&mut rng);
        let v = |x: &Vector4<f64>, data: &mut ModelData| {
            update_kinematics(&m, data, x, &Vector4::zeros());
            potential_energy(&m, data)
        };
        let h = 1e-6;
        let grad = Vector4::from_fn(|k, _| {
            let mut dx = Vector4::zeros();
            dx[k] = h;
            (v(&(x + dx), &mut data) - v(&(x - dx), &mut data)) / (2.0 * h)
        });
        evaluate(&m, &mut data, &x, &Vector4::zeros());
        assert!(
            (grad - data.gravity).amax() < 1e-7 * data.gravity.amax(),
            "G {} vs dV/dx {grad}",
            data.gravity
        );
    }
}

#[test]
fn mass_matrix_is_the_hessian_of_the_kinetic_energy_in_the_rates() {
    // T = 1/2 x_dot^T M x_dot, with T computed body by body from the velocity Jacobians: the
    // polarisation identity checks M is what the kinematics implies (Eq. 28).
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let x = random_pose(&mut rng);
    let (a, b) = (random_rate(&mut rng, 1.0), random_rate(&mut rng, 1.0));
    let t = |v: &Vector4<f64>, data: &mut ModelData| {
        evaluate(&m, data, &x, v);
        kinetic_energy(data)
    };
    let ab = t(&(a + b), &mut data) - t(&a, &mut data) - t(&b, &mut data);
    evaluate(&m, &mut data, &x, &a);
    let want = a.dot(&(data.mass * b));
    assert!(
        (ab - want).abs() < 1e-12 * want.abs().max(1.0),
        "{ab} vs {want}"
    );
}

/// Integrates the frictionless, undisturbed forward dynamics under varying forces with RK4 and
/// compares the change of kinetic + potential energy with the work tau . q_dot.
#[test]
fn power_balance_along_a_forward_simulation() {
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let x0 = Vector4::new(0.313, 0.02, 0.03, -0.17);
    let zero = Vector4::zeros();
    evaluate(&m, &mut data, &x0, &zero);
    // Forces: gravity compensation plus a few newtons of sinusoids.
    let tau_hold = inverse_dynamics(&data, &zero, &zero).unwrap();
    let tau = |t: f64| {
        tau_hold
            + Vector4::new(
                3.0 * (7.0 * t).sin(),
                2.0 * (5.0 * t).cos(),
                -2.0 * (3.0 * t).sin(),
                1.5 * (11.0 * t).sin(),
            )
    };
    let acc = |t: f64, x: &Vector4<f64>, v: &Vector4<f64>, data: &mut ModelData| {
        evaluate(&m, data, x, v);
        forward_dynamics(data, &tau(t), &zero).unwrap()
    };
    let energy_power = |t: f64, x: &Vector4<f64>, v: &Vector4<f64>, data: &mut ModelData| {
        evaluate(&m, data, x, v);
        (
            kinetic_energy(data) + potential_energy(&m, data),
            tau(t).dot(&data.qd),
        )
    };
    let h = 1e-4;
    let (mut x, mut v) = (x0, zero);
    let (e0, mut p_prev) = energy_power(0.0, &x, &v, &mut data);
    let (mut work, mut abs_work, mut worst) = (0.0, 0.0, 0.0f64);
    let mut e_prev = e0;
    for k in 0..5000 {
        let t = k as f64 * h;
        let a1 = acc(t, &x, &v, &mut data);
        let (x2, v2) = (x + v * (0.5 * h), v + a1 * (0.5 * h));
        let a2 = acc(t + 0.5 * h, &x2, &v2, &mut data);
        let (x3, v3) = (x + v2 * (0.5 * h), v + a2 * (0.5 * h));
        let a3 = acc(t + 0.5 * h, &x3, &v3, &mut data);
        let (x4, v4) = (x + v3 * h, v + a3 * h);
        let a4 = acc(t + h, &x4, &v4, &mut data);
        // Simpson's rule for the work over the step, with the midpoint power.
        let (_, p_mid) = energy_power(
            t + 0.5 * h,
            &(x + v * (0.5 * h) + a1 * (h * h / 8.0)),
            &(v + (a1 + a2 + a3 + a4) * (h / 8.0)),
            &mut data,
        );
        x += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        let (e, p) = energy_power(t + h, &x, &v, &mut data);
        let dw = h / 6.0 * (p_prev + 4.0 * p_mid + p);
        work += dw;
        abs_work += dw.abs();
        // Instantaneous check: dE/dt over this step against the mean power.
        let residual = ((e - e_prev) - dw).abs() / dw.abs().max(1e-12);
        if dw.abs() > 1e-6 * h {
            worst = worst.max(residual);
        }
        e_prev = e;
        p_prev = p;
    }
    let total = ((e_prev - e0) - work).abs() / abs_work;
    assert!(v.amax() > 0.05, "the robot moved ({v})");
    assert!(
        total < 1e-6,
        "energy balance over 0.5 s: relative residual {total:e}"
    );
    assert!(
        worst < 1e-3,
        "per-step dE/dt vs tau . q_dot: worst relative residual {worst:e}"
    );
}

#[test]
fn variants_agree_at_small_angles_and_rates_and_differ_at_10_degrees() {
    let exact = model(Variant::Exact);
    let paper = model(Variant::Paper);
    let (mut de, mut dp) = (ModelData::new(), ModelData::new());
    let rel_diff = |x: Vector4<f64>,
                    xd: Vector4<f64>,
                    xdd: Vector4<f64>,
                    de: &mut ModelData,
                    dp: &mut ModelData| {
        evaluate(&exact, de, &x, &xd);
        evaluate(&paper, dp, &x, &xd);
        let te = inverse_dynamics(de, &xdd, &Vector4::zeros()).unwrap();
        let tp = inverse_dynamics(dp, &xdd, &Vector4::zeros()).unwrap();
        (te - tp).amax() / te.amax()
    };
    let small = rel_diff(
        Vector4::new(0.313, 1e-3, 1e-3, 2e-3),
        Vector4::new(1e-4, 1e-4, 1e-4, 1e-4),
        Vector4::new(1e-3, 1e-2, -1e-2, 1e-2),
        &mut de,
        &mut dp,
    );
    let d = std::f64::consts::PI / 180.0;
    let large = rel_diff(
        Vector4::new(0.317, 10.0 * d, 10.0 * d, -10.0 * d),
        Vector4::new(0.002, 0.05, 0.05, 0.05),
        Vector4::new(0.01, 0.5, -0.5, 0.5),
        &mut de,
        &mut dp,
    );
    eprintln!("variant difference: small {small:e}, large {large:e}");
    assert!(small < 1e-3, "variants differ at small angles: {small:e}");
    assert!(
        large > 1e-2,
        "variants do not differ measurably at 10 deg: {large:e}"
    );
}

#[test]
fn condition_number_matches_the_documented_values_along_the_paper_trajectory() {
    // docs/model.md, Geometry: cond(J) = 217 at the start [0.313, 0, 0, -10 deg], ~2.65e3 at
    // the end [0.323, 10, 10, 0 deg], ~7e20 at phi = 0.
    let m = model(Variant::Exact);
    let mut data = ModelData::new();
    let cond = |x: Vector4<f64>, data: &mut ModelData| {
        update_kinematics(&m, data, &x, &Vector4::zeros());
        upsps_twin::robot::checks::condition_number(&data.jac)
    };
    let paper = upsps_twin::trajectory::Septic::paper();
    let c0 = cond(paper.start, &mut data);
    let c1 = cond(paper.end, &mut data);
    assert!((c0 - 217.0).abs() < 1.0, "{c0}");
    assert!((c1 - 2.65e3).abs() < 20.0, "{c1}");
    update_kinematics(
        &m,
        &mut data,
        &Vector4::new(0.313, 0.0, 0.0, 0.0),
        &Vector4::zeros(),
    );
    let err = check_pose(&m, &data).unwrap_err().to_string();
    assert!(err.contains("singular"), "{err}");
}

#[test]
fn condition_number_agrees_with_an_svd_up_to_near_singular_matrices() {
    use nalgebra::Matrix4;
    use upsps_twin::robot::checks::condition_number;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let random = |rng: &mut ChaCha8Rng| Matrix4::<f64>::from_fn(|_, _| rng.random_range(-1.0..1.0));
    let mut worst: f64 = 0.0;
    for k in 0..300 {
        // U diag(s) V^T with random orthogonal U, V and singular values spanning 10^0..10^12.
        let (u, v) = (random(&mut rng).qr().q(), random(&mut rng).qr().q());
        let decades = 12.0 * (k as f64 / 299.0);
        let s = Vector4::new(1.0, rng.random_range(0.1..1.0), 0.3, 10f64.powf(-decades));
        let a = u * Matrix4::from_diagonal(&s) * v.transpose();
        let exact = s.max() / s.min();
        let c = condition_number(&a);
        // Forming `a` perturbs its smallest singular value by ~eps |a|, i.e. cond by ~eps cond
        // relative: measure the error in those units (J^T J methods would reach ~cond of them).
        worst = worst.max((c - exact).abs() / exact / (f64::EPSILON * exact));
        // Against nalgebra's SVD where it is accurate (J^T J-free both).
        if decades < 6.0 {
            let sv = a.singular_values();
            assert!((c - sv.max() / sv.min()).abs() / c < 1e-9, "{c} vs svd");
        }
    }
    eprintln!("condition number up to 1e12, worst relative error / (eps cond): {worst:.1}");
    assert!(worst < 100.0, "{worst:e}");
    // Structurally singular and non-finite matrices.
    let mut sing = random(&mut rng);
    let col = sing.column(0) * 2.0;
    sing.set_column(3, &col);
    assert!(condition_number(&sing) > 1e14);
    assert_eq!(condition_number(&Matrix4::zeros()), f64::INFINITY);
    let mut bad = Matrix4::identity();
    bad[(2, 1)] = f64::NAN;
    assert_eq!(condition_number(&bad), f64::INFINITY);
}
