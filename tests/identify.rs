//! Identification against the analytic plant, where the truth is known exactly: a payload
//! mismatch and per-limb friction are recovered from the forces and limb lengths alone, with
//! the default options (`identify --estimate payload,friction`, the cutoff chosen from the
//! data): without noise to 0.05 % (the estimator is exact when the data are), and with sensor
//! noise inside the intervals the fit reports (coverage over seeds).

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use upsps_twin::identify::measured::{Cutoff, MeasuredRun};
use upsps_twin::identify::pipeline::Report;
use upsps_twin::identify::pipeline::{identify, validate, IdentifyOptions};
use upsps_twin::plant::analytic::{AnalyticConfig, AnalyticPlant};
use upsps_twin::plant::imperfections::{Disturbance, Friction, Mismatch, PerLimb};
use upsps_twin::plant::Plant;
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, State, Variant};

const DT: f64 = 1e-3;

/// A sum of sines about a tilted, yawed pose, far from the yaw singularity at phi_z = 0 (cond(J)
/// under 120, as `excite` designs).
fn reference(t: f64, seed_phase: f64) -> [Vector4<f64>; 3] {
    let centre = [0.32, 0.04, 0.03, -0.45];
    let amp = [0.02, 0.05, 0.05, 0.05];
    let freqs = [0.37, 0.71, 1.13, 1.61];
    let (mut x, mut xd, mut xdd) = (Vector4::zeros(), Vector4::zeros(), Vector4::zeros());
    for j in 0..4 {
        x[j] = centre[j];
        for (h, f) in freqs.iter().enumerate() {
            let w = std::f64::consts::TAU * f * (1.0 + 0.1 * j as f64);
            let ph = seed_phase + 1.7 * h as f64 + 0.9 * j as f64;
            let a = amp[j] / (1.0 + h as f64);
            x[j] += a * (w * t + ph).sin();
            xd[j] += a * w * (w * t + ph).cos();
            xdd[j] -= a * w * w * (w * t + ph).sin();
        }
    }
    [x, xd, xdd]
}

/// Runs the truth plant under a computed-torque law on the nominal model; returns the run as a
/// robot would measure it (limb lengths, commanded forces held over each period), with noise.
fn measure(
    truth: &RobotParams,
    friction: Friction,
    secs: f64,
    phase: f64,
    noise: (f64, f64),
    seed: u64,
) -> MeasuredRun {
    let nominal = RobotModel::new(&RobotParams::default(), Variant::Exact);
    let [x0, xd0, _] = reference(0.0, phase);
    let mut plant = AnalyticPlant::new(AnalyticConfig {
        model: RobotModel::new(truth, Variant::Exact),
        friction,
        disturbance: Disturbance::none(),
        initial: State { x: x0, xd: xd0 },
        dt: DT,
        substeps: 1,
    })
    .unwrap();
    let mut data = ModelData::new();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
    let steps = (secs / DT) as usize;
    let (mut t, mut q, mut tau) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..steps {
        let tk = k as f64 * DT;
        let s = plant.state();
        let [xr, xdr, xddr] = reference(tk, phase);
        let a = xddr + (xr - s.x) * 400.0 + (xdr - s.xd) * 40.0;
        evaluate(&nominal, &mut data, &s.x, &s.xd);
        let f = inverse_dynamics(&data, &a, &Vector4::zeros()).unwrap();
        t.push(tk);
        q.push(data.q + Vector4::from_fn(|_, _| noise.0 * n()));
        tau.push(f + Vector4::from_fn(|_, _| noise.1 * n()));
        plant.step(&f).unwrap();
    }
    MeasuredRun::from_series("analytic", t, q, tau, true, Cutoff::Auto).unwrap()
}

fn truth() -> (RobotParams, Friction) {
    let mismatch = Mismatch {
        payload_mass: 1.0,
        payload_position: [0.03, -0.02, 0.05],
        ..Default::default()
    };
    let friction = Friction {
        coulomb: PerLimb([1.0, 1.5, 2.0, 0.8]),
        viscous: PerLimb([5.0, 4.0, 6.0, 3.0]),
        passive_viscous: 0.0,
        ..Default::default()
    };
    (mismatch.apply(&RobotParams::default()), friction)
}

fn truth_of(key: &str, p: &RobotParams, f: &Friction) -> f64 {
    let idx = |k: &str| k.as_bytes()[k.len() - 2] as usize - 48;
    match key {
        "platform.mass" => p.platform.mass,
        k if k.starts_with("platform.com[") => p.platform.com[idx(k)],
        k if k.starts_with("friction.coulomb[") => f.coulomb[idx(k)],
        k if k.starts_with("friction.viscous[") => f.viscous[idx(k)],
        k => panic!("unexpected key {k}"),
    }
}

fn identified(run: &MeasuredRun) -> (upsps_twin::identify::Identified, Report) {
    let id = identify(run, &RobotParams::default(), &IdentifyOptions::default()).unwrap();
    let r = id.report("analytic", None);
    (id, r)
}

#[test]
fn payload_and_friction_are_recovered_exactly_from_noise_free_data() {
    let (p, f) = truth();
    let run = measure(&p, f, 20.0, 0.0, (0.0, 0.0), 1);
    assert_eq!(run.cutoff_hz, None, "{}", run.cutoff_reason);
    let (id, r) = identified(&run);
    let m = p.platform.mass;
    let mass_err = (r.platform_mass_kg - m).abs() / m;
    let com_err = (0..3)
        .map(|j| (r.platform_com_m[j] - p.platform.com[j]).abs())
        .fold(0.0, f64::max);
    println!(
        "noise-free: mass {:.4} % off, COM {:.4} mm off, Coulomb {:?}, viscous {:?}",
        100.0 * mass_err,
        1e3 * com_err,
        r.limb_coulomb_n,
        r.limb_viscous_ns_per_m
    );
    assert!(mass_err < 5e-4, "mass {} vs {m}", r.platform_mass_kg);
    assert!(
        com_err < 5e-5,
        "com {:?} vs {:?}",
        r.platform_com_m,
        p.platform.com
    );
    for i in 0..4 {
        let c = (r.limb_coulomb_n[i] - f.coulomb[i]).abs() / f.coulomb[i];
        let v = (r.limb_viscous_ns_per_m[i] - f.viscous[i]).abs() / f.viscous[i];
        assert!(c < 0.01, "Coulomb {:?}", r.limb_coulomb_n);
        assert!(v < 0.01, "viscous {:?}", r.limb_viscous_ns_per_m);
    }
    assert!(r.limb_offset_n.is_none(), "no offsets unless asked for");
    assert!(!r.constrained && r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.estimate, "payload,friction");
    assert!(
        r.base_parameters.iter().all(|b| b.data_share > 0.999),
        "{:?}",
        r.base_parameters
    );
    id.params.validate("identified").unwrap();
    let other = measure(&p, f, 8.0, 1.0, (0.0, 0.0), 2);
    let v = validate(&id, &other, Variant::Exact).unwrap();
    assert!(v < 1e-3, "validation residual {v}");
}

/// Over 20 seeds of sensor noise (1e-5 m on the limb lengths, 0.2 N on the forces): the truth
/// inside the reported 95 % interval for at least 90 % of the seeds on every key of
/// `robot_distribution`, and the payload's deviations informative.
#[test]
fn with_sensor_noise_the_reported_intervals_cover_the_truth() {
    let (p, f) = truth();
    let seeds = 20;
    let mut inside: Vec<usize> = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    let mut bias: Vec<f64> = Vec::new();
    let mut spread: Vec<f64> = Vec::new();
    for seed in 0..seeds {
        let run = measure(&p, f, 20.0, 0.0, (1e-5, 0.2), 100 + seed);
        let (id, r) = identified(&run);
        let d = &r.robot_distribution;
        if keys.is_empty() {
            keys = d.keys.clone();
            inside = vec![0; keys.len()];
            bias = vec![0.0; keys.len()];
            spread = vec![0.0; keys.len()];
            println!("{}", run.cutoff_reason);
        }
        for (i, key) in d.keys.iter().enumerate() {
            let std = d.covariance[i][i].sqrt();
            let t = truth_of(key, &p, &f);
            bias[i] += (d.mean[i] - t) / seeds as f64;
            spread[i] += std / seeds as f64;
            if (d.mean[i] - t).abs() <= 1.96 * std {
                inside[i] += 1;
            }
            // Informative where a payload matters: mass within 1 %, COM within 1 mm.
            let (limit, what) = match key.as_str() {
                "platform.mass" => (0.01 * t, "1 %"),
                k if k.starts_with("platform.com") => (1e-3, "1 mm"),
                _ => continue,
            };
            assert!(std < limit, "seed {seed}: {key}: std {std} above {what}");
            assert!(
                (d.mean[i] - t).abs() < limit,
                "seed {seed}: {key}: {} vs truth {t}, more than {what}",
                d.mean[i]
            );
        }
        if seed == 0 {
            // Reported, not bounded here: the force residual on another run carries the
            // regressor's own noise (the proofs bound it on the designed excitations).
            let other = measure(&p, f, 8.0, 1.0, (1e-5, 0.2), 999);
            let v = validate(&id, &other, Variant::Exact).unwrap();
            println!("validation residual {:.2} %", 100.0 * v);
        }
    }
    for (i, key) in keys.iter().enumerate() {
        println!(
            "{key}: truth inside the 95 % interval for {}/{seeds} seeds, mean error {:+.2e}, mean \
             std {:.2e}",
            inside[i], bias[i], spread[i]
        );
    }
    for (i, key) in keys.iter().enumerate() {
        assert!(
            inside[i] * 10 >= 9 * seeds as usize,
            "{key}: truth inside the 95 % interval for only {}/{seeds} seeds",
            inside[i]
        );
    }
}
