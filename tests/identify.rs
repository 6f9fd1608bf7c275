//! Identification against the analytic plant, where the truth is known exactly: a payload
//! mismatch and per-limb friction are recovered from the forces and limb lengths alone, without
//! noise tightly and with noise within the standard deviations the fit reports.

use nalgebra::Vector4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use upsps_twin::identify::measured::MeasuredRun;
use upsps_twin::identify::pipeline::{identify, validate, IdentifyOptions};
use upsps_twin::plant::analytic::{AnalyticConfig, AnalyticPlant};
use upsps_twin::plant::imperfections::{Disturbance, Friction, Mismatch, PerLimb};
use upsps_twin::plant::Plant;
use upsps_twin::robot::dynamics::{evaluate, inverse_dynamics};
use upsps_twin::robot::{ModelData, RobotModel, RobotParams, State, Variant};

const DT: f64 = 1e-3;

/// A sum of sines about a tilted, yawed pose (clear of the yaw singularity at phi_z = 0).
fn reference(t: f64, seed_phase: f64) -> [Vector4<f64>; 3] {
    let centre = [0.32, 0.04, 0.03, -0.3];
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
    let mut rng = ChaCha8Rng::seed_from_u64(77);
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
    MeasuredRun {
        source: "analytic".into(),
        t,
        q,
        tau,
        force_held: true,
        cutoff_hz: Some(20.0),
        ..Default::default()
    }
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

#[test]
fn payload_and_friction_are_recovered_from_noise_free_data() {
    let (p, f) = truth();
    let run = measure(&p, f, 20.0, 0.0, (0.0, 0.0));
    let id = identify(&run, &RobotParams::default(), &IdentifyOptions::default()).unwrap();
    let r = id.report("analytic", Some(20.0), None);
    assert!(
        (r.platform_mass_kg - p.platform.mass).abs() < 1e-3 * p.platform.mass,
        "{}",
        r.platform_mass_kg
    );
    for j in 0..3 {
        assert!(
            (r.platform_com_m[j] - p.platform.com[j]).abs() < 1e-4,
            "com {:?} vs {:?}",
            r.platform_com_m,
            p.platform.com
        );
    }
    for i in 0..4 {
        assert!(
            (r.limb_coulomb_n[i] - f.coulomb[i]).abs() < 0.02 * f.coulomb[i],
            "{:?}",
            r.limb_coulomb_n
        );
        assert!(
            (r.limb_viscous_ns_per_m[i] - f.viscous[i]).abs() < 0.02 * f.viscous[i],
            "{:?}",
            r.limb_viscous_ns_per_m
        );
        assert!(r.limb_offset_n[i].abs() < 0.05, "{:?}", r.limb_offset_n);
    }
    // Only the weakly excited leg spin inertia may need the projection, never the platform.
    assert!(
        r.consistency_projection
            .iter()
            .all(|n| n.starts_with("leg_")),
        "{:?}",
        r.consistency_projection
    );
    id.params.validate("identified").unwrap();
    // Another motion of the same robot is predicted as well as the one fitted.
    let other = measure(&p, f, 8.0, 1.0, (0.0, 0.0));
    let v = validate(&id, &other, Variant::Exact).unwrap();
    assert!(v < 1e-2, "validation residual {v}");
}

#[test]
fn with_noise_the_estimates_lie_within_their_reported_deviations() {
    // 1 um on the limb lengths (an encoder), 0.5 N on the forces (a load cell).
    let (p, f) = truth();
    let run = measure(&p, f, 20.0, 0.0, (1e-6, 0.5));
    let id = identify(&run, &RobotParams::default(), &IdentifyOptions::default()).unwrap();
    let r = id.report("analytic", Some(20.0), None);
    let d = &r.robot_distribution;
    let truth_of = |key: &str| -> f64 {
        match key {
            "platform.mass" => p.platform.mass,
            k if k.starts_with("platform.com[") => p.platform.com[k.as_bytes()[13] as usize - 48],
            k if k.starts_with("friction.coulomb[") => f.coulomb[k.as_bytes()[17] as usize - 48],
            k if k.starts_with("friction.viscous[") => f.viscous[k.as_bytes()[17] as usize - 48],
            k => panic!("unexpected key {k}"),
        }
    };
    // The stated bound (docs/identification.md): within 4 standard deviations plus the
    // noise-free bias (0.1 % of the value), and the deviations small enough to mean something.
    for (i, key) in d.keys.iter().enumerate() {
        let std = d.covariance[i][i].sqrt();
        let t = truth_of(key);
        let err = (d.mean[i] - t).abs();
        assert!(
            err <= 4.0 * std + 1e-3 * t.abs() + 1e-6,
            "{key}: {} vs {t} (std {std})",
            d.mean[i]
        );
        let limit = match key.as_str() {
            "platform.mass" => 0.02 * t,
            k if k.starts_with("platform.com") => 1e-3,
            k if k.starts_with("friction.coulomb") => 0.1 * t,
            _ => 0.2 * t,
        };
        assert!(std < limit, "{key}: std {std} above {limit}");
    }
    // The residual after the 20 Hz filter: at least the load cell's 0.5 N in that band.
    assert!(
        r.noise_std_n.iter().all(|s| *s > 0.05 && *s < 2.0),
        "{:?}",
        r.noise_std_n
    );
    // Validation measures what the fit reports: the written-out model on its own run gives
    // the report's residual, and on another noisy run of the same plant about the same.
    let own = validate(&id, &run, Variant::Exact).unwrap();
    assert!(
        (own - r.rms_rel_residual).abs() < 1e-9 * r.rms_rel_residual,
        "{own} vs {}",
        r.rms_rel_residual
    );
    let other = measure(&p, f, 8.0, 1.0, (1e-6, 0.5));
    let v = validate(&id, &other, Variant::Exact).unwrap();
    assert!(
        v < 1.5 * r.rms_rel_residual && v > 0.5 * r.rms_rel_residual,
        "validation residual {v}, fit's own {}",
        r.rms_rel_residual
    );
}

#[test]
fn with_limb_length_noise_a_cutoff_matched_to_the_excitation_holds_the_inertial_bounds() {
    // 1e-5 m on the limb lengths: at 20 Hz the twice-differentiated noise spoils the fit; a
    // cutoff at about twice the excitation's top harmonic keeps it (docs/performance.md).
    let (p, f) = truth();
    let fc = 10.0;
    let mut run = measure(&p, f, 20.0, 0.0, (1e-5, 0.2));
    run.cutoff_hz = Some(fc);
    let id = identify(&run, &RobotParams::default(), &IdentifyOptions::default()).unwrap();
    let r = id.report("analytic", Some(fc), None);
    let m = p.platform.mass;
    assert!(
        (r.platform_mass_kg - m).abs() < 0.01 * m,
        "mass {}",
        r.platform_mass_kg
    );
    for j in 0..3 {
        assert!(
            (r.platform_com_m[j] - p.platform.com[j]).abs() < 1e-3,
            "com {:?} vs {:?}",
            r.platform_com_m,
            p.platform.com
        );
    }
    let mut other = measure(&p, f, 8.0, 1.0, (1e-5, 0.2));
    other.cutoff_hz = Some(fc);
    let v = validate(&id, &other, Variant::Exact).unwrap();
    assert!(
        v < 0.03 && v < 1.5 * r.rms_rel_residual,
        "validation residual {v}, fit's own {}",
        r.rms_rel_residual
    );
}
