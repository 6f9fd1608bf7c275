//! The identification proven against a plant whose truth is known, and what it buys the control:
//! the rapier plant (its default impulse-joint preset) of `models/scenarios/identify_plant.toml`
//! (platform 15 % heavier, a 0.8 kg payload at (30, -20, 10) mm, limb Coulomb 2.5 N and viscous
//! 9 N s/m) is run on one Fourier excitation (`identify_excite.toml`, limb lengths recorded with
//! 1e-5 m and forces with 0.2 N of noise), identified with the default options
//! (`identify::pipeline`, what `upsps-twin identify` runs), and checked against the truth and
//! against a second, different excitation (`identify_validate.toml`). Then CTC on the identified
//! model, its friction compensated, against CTC on the nominal model on the paper's trajectory.
//!
//! Bounds: platform mass within 1 %, centre of mass within 1 mm, Coulomb within 10 %, viscous
//! within 5 %, validation force residual under 3 % RMS, every key within 4 reported standard
//! deviations; the max tracking error after 1 s at least 5x lower on every axis. `--nocapture`
//! prints the figures (docs/performance.md, "Identification against known plants").

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

#[path = "support/report_study.rs"]
mod report_study;
#[path = "support/twin_cli.rs"]
mod twin_cli;
use report_study::study_from_report;
use twin_cli::{simulate_measured, twin};

use upsps_twin::control::ctc::FrictionCompensation;
use upsps_twin::experiments::compare::{nominal_vs_identified, run_contenders};
use upsps_twin::identify::measured::MeasuredRun;
use upsps_twin::identify::pipeline::{identify, validate, IdentifyOptions};
use upsps_twin::identify::replay::{replay, report, Verdict};
use upsps_twin::identify::Identified as Estimate;
use upsps_twin::plant::imperfections::{Friction, PerLimb};
use upsps_twin::robot::names::AXIS_NAMES;
use upsps_twin::robot::RobotParams;
use upsps_twin::robot::{RobotModel, Variant};
use upsps_twin::run::scenario::{PlantKind, Scenario};

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/scenarios");

/// The truth of identify_plant.toml's [mismatch] and [friction] on the nominal robot.
struct Truth {
    mass: f64,
    com: [f64; 3],
    inertia: [[f64; 3]; 3],
    coulomb: f64,
    viscous: f64,
}

fn truth() -> Truth {
    let s = Scenario::load(&Path::new(SCENARIOS).join("identify_plant.toml")).unwrap();
    let plant = s.mismatch.apply(&RobotParams::default());
    Truth {
        mass: plant.platform.mass,
        com: plant.platform.com,
        inertia: plant.platform.inertia,
        coulomb: s.friction.coulomb[0],
        viscous: s.friction.viscous[0],
    }
}

struct Identified {
    _dir: tempfile::TempDir,
    /// `identified.toml`, the controller's robot file.
    robot: PathBuf,
    estimate: Estimate,
    validation_residual: f64,
    /// The validation run, as measured.
    validation: MeasuredRun,
}

/// The run of `models/scenarios/<base>.toml` with `extra` over it, simulated and read in `dir`.
fn measure_over(dir: &Path, base: &str, extra: &str) -> MeasuredRun {
    let scenario = dir.join(format!("{base}-over.toml"));
    std::fs::write(
        &scenario,
        format!("base = \"{SCENARIOS}/{base}.toml\"\n{extra}"),
    )
    .unwrap();
    simulate_measured(&scenario, &dir.join(format!("{base}-over.mcap")))
}

/// Measure (two runs), identify, validate: once for every test of this file.
fn identified() -> &'static Identified {
    static ONCE: OnceLock<Identified> = OnceLock::new();
    ONCE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let p = |name: &str| dir.path().join(name);
        let mut runs = Vec::new();
        for run in ["identify_excite", "identify_validate"] {
            let scenario = Path::new(SCENARIOS).join(format!("{run}.toml"));
            runs.push(simulate_measured(&scenario, &p(&format!("{run}.mcap"))));
        }
        let nominal = RobotParams::default();
        let opts = IdentifyOptions::default();
        let estimate = identify(&runs[0], &nominal, &opts).unwrap();
        let validation_residual = validate(&estimate, &runs[1], opts.variant).unwrap();
        let validation = runs.pop().unwrap();
        let robot = p("identified.toml");
        std::fs::write(&robot, estimate.robot_toml("identify_excite.mcap")).unwrap();
        Identified {
            _dir: dir,
            robot,
            estimate,
            validation_residual,
            validation,
        }
    })
}

/// The plant's implicit limb friction adds no apparent inertia: with the friction law's secant
/// taken at the step's starting rate instead of its end (docs/rapier.md, Forces) the platform's
/// roll and pitch inertia read 4.6-5.5 % high on this proof, on rapier alone.
#[test]
fn the_rapier_plant_shows_the_identification_its_true_inertia() {
    let t = truth();
    let id = identified();
    let r = id.estimate.report("identify_excite.mcap", None);
    let got = r.platform_inertia_com_kg_m2;
    let rel: Vec<f64> = (0..3).map(|i| got[i][i] / t.inertia[i][i] - 1.0).collect();
    println!("platform inertia about the COM, diagonal: {rel:.4?} relative to the truth");
    for (i, e) in rel.iter().enumerate() {
        assert!(
            e.abs() <= 0.02,
            "inertia [{i}][{i}] {} vs {}",
            got[i][i],
            t.inertia[i][i]
        );
    }
}

#[test]
fn identification_recovers_the_rapier_plant_within_its_bounds() {
    let t = truth();
    let id = identified();
    let r = id
        .estimate
        .report("identify_excite.mcap", Some(id.validation_residual));
    let (mass, com) = (r.platform_mass_kg, r.platform_com_m);
    let (coulomb, viscous) = (r.limb_coulomb_n, r.limb_viscous_ns_per_m);
    let residual = id.validation_residual;
    let com_err = (0..3)
        .map(|i| (com[i] - t.com[i]).abs())
        .fold(0.0, f64::max);
    let rel = |x: f64, truth: f64| (x - truth).abs() / truth;
    let worst = |v: &[f64], truth: f64| v.iter().map(|x| rel(*x, truth)).fold(0.0, f64::max);
    println!(
        "platform mass {mass:.4} kg (truth {:.4}, {:.3} %); COM {:?} m (truth {:?}, worst {:.3} mm); \
         Coulomb {coulomb:?} N (worst {:.2} %); viscous {viscous:?} N s/m (worst {:.2} %); \
         validation residual {:.3} % RMS",
        t.mass,
        100.0 * rel(mass, t.mass),
        com,
        t.com,
        1e3 * com_err,
        100.0 * worst(&coulomb, t.coulomb),
        100.0 * worst(&viscous, t.viscous),
        100.0 * residual
    );
    // The reported uncertainty is honest: every key's truth within 4 standard deviations.
    let d = &r.robot_distribution;
    let truth_of = |key: &str| match key {
        "platform.mass" => t.mass,
        k if k.starts_with("platform.com[") => t.com[k.as_bytes()[13] as usize - 48],
        k if k.starts_with("friction.coulomb") => t.coulomb,
        _ => t.viscous,
    };
    let z: Vec<f64> = (0..d.keys.len())
        .map(|i| (d.mean[i] - truth_of(&d.keys[i])) / d.covariance[i][i].sqrt())
        .collect();
    for (i, key) in d.keys.iter().enumerate() {
        println!(
            "{key}: {:.6} (truth {:.6}, {:.1} std)",
            d.mean[i],
            truth_of(key),
            z[i]
        );
    }
    assert!(
        rel(mass, t.mass) <= 0.01,
        "platform mass {mass} vs {}",
        t.mass
    );
    assert!(com_err <= 1e-3, "centre of mass {com:?} vs {:?}", t.com);
    assert!(worst(&coulomb, t.coulomb) <= 0.10, "Coulomb {coulomb:?}");
    assert!(worst(&viscous, t.viscous) <= 0.05, "viscous {viscous:?}");
    assert!(residual <= 0.03, "validation residual {residual}");
    for (i, key) in d.keys.iter().enumerate() {
        assert!(z[i].abs() <= 4.0, "{key}: {} std from the truth", z[i]);
    }
}

/// max |e| after 1 s per axis of CTC on the nominal and on the identified model.
fn nominal_and_identified(scenario: &Scenario) -> ([f64; 4], [f64; 4]) {
    let id = identified();
    let f = &id.estimate.friction;
    let friction = FrictionCompensation {
        coulomb: f.coulomb,
        viscous: f.viscous,
        coulomb_velocity: id.estimate.coulomb_velocity,
        ..Default::default()
    };
    let contenders = nominal_vs_identified(scenario, &id.robot, Some(friction));
    let out = tempfile::tempdir().unwrap();
    let report = run_contenders(
        &contenders,
        &RobotParams::default(),
        &[PlantKind::Rapier],
        out.path(),
    )
    .unwrap();
    assert!(report.notes.is_empty(), "{:?}", report.notes);
    let max = |label: &str| -> [f64; 4] {
        std::array::from_fn(|i| {
            report
                .rows
                .iter()
                .find(|r| r.controller == label && r.axis == AXIS_NAMES[i])
                .unwrap()
                .max_abs_error_after_1s
                .expect("runs longer than 1 s")
        })
    };
    (max("ctc-nominal"), max("ctc-identified"))
}

#[test]
fn ctc_on_the_identified_model_tracks_at_least_5x_better_on_every_axis() {
    let path = Path::new(SCENARIOS).join("identify_plant.toml");
    let scenario = Scenario::load(&path).unwrap();
    assert!(!scenario.disturbance.enabled && scenario.initial.error == [0.0; 4]);
    let (nominal, ident) = nominal_and_identified(&scenario);
    // The same comparison with the paper's disturbance and initial error, reported beside it.
    let mut disturbed = scenario.clone();
    disturbed.disturbance = Scenario::default().disturbance;
    disturbed.initial = Scenario::default().initial;
    let (nominal_d, ident_d) = nominal_and_identified(&disturbed);
    for i in 0..4 {
        println!(
            "{:<6} max |e| after 1 s: nominal {:.3e}, identified {:.3e} ({:.1}x); \
             with disturbance and e0: {:.3e}, {:.3e} ({:.1}x)",
            AXIS_NAMES[i],
            nominal[i],
            ident[i],
            nominal[i] / ident[i],
            nominal_d[i],
            ident_d[i],
            nominal_d[i] / ident_d[i]
        );
    }
    for i in 0..4 {
        assert!(
            nominal[i] >= 5.0 * ident[i],
            "{}: nominal {:.3e} vs identified {:.3e}",
            AXIS_NAMES[i],
            nominal[i],
            ident[i]
        );
    }
}

/// replay's verdict: the validation run of the unchanged robot is explained by the identified
/// model within its own noise; the same motion with 0.5 kg more payload is not.
#[test]
fn replay_tells_the_unchanged_robot_from_a_heavier_payload() {
    let id = identified();
    let r = id.estimate.report("identify_excite.mcap", None);
    let model = RobotModel::new(&id.estimate.params, Variant::Exact);
    let friction = Friction {
        coulomb: PerLimb(id.estimate.friction.coulomb),
        viscous: PerLimb(id.estimate.friction.viscous),
        coulomb_velocity: id.estimate.coulomb_velocity,
        ..Default::default()
    };
    let verdict = |run: &MeasuredRun| {
        let samples = run.samples(&model).unwrap();
        let series = replay(&model, &samples, Some(&friction), "run").unwrap();
        Verdict::new(&report(&series, "run", true).limbs, &r.noise_std_n)
    };
    let same = verdict(&id.validation);
    println!("unchanged robot: {}", same.line);
    assert!(same.explains, "{}", same.line);

    let dir = tempfile::tempdir().unwrap();
    let heavier = verdict(&measure_over(
        dir.path(),
        "identify_validate",
        "[mismatch]\npayload_mass = 1.3\n",
    ));
    println!("0.5 kg more payload: {}", heavier.line);
    assert!(!heavier.explains, "{}", heavier.line);
    assert!(
        heavier.ratio > 2.0 * same.ratio,
        "{} vs {}",
        heavier.ratio,
        same.ratio
    );
}

/// A study of 200 robots drawn from this rapier identification (`robot_from`), on the rapier
/// plant: the drawn robots follow the report's distribution, and `study report --bound` gives
/// the share of runs within the bound, as counted from the rows, with its 95 % Wilson interval.
#[test]
fn a_study_of_200_robots_drawn_from_the_rapier_identification_reports_its_probability() {
    let id = identified();
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let r = id
        .estimate
        .report("identify_excite.mcap", Some(id.validation_residual));
    std::fs::write(p("report.json"), serde_json::to_string(&r).unwrap()).unwrap();
    let text = study_from_report(dir.path(), "study", 5, "rapier", 200, 2.0);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 200);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let values =
        |name: &str| -> Vec<f64> { rows.iter().map(|r| r[col(name)].parse().unwrap()).collect() };
    // The draws: each key's mean within 4 standard errors of the report's, its spread within
    // 30 % of the reported deviation (the sample deviation of 200 draws varies by 5 %).
    let d = &r.robot_distribution;
    for (i, key) in d.keys.iter().enumerate() {
        let v = values(key);
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let std = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0)).sqrt();
        let s = d.covariance[i][i].sqrt();
        println!(
            "{key}: drawn {mean:.6} +- {std:.3e}, report {:.6} +- {s:.3e}",
            d.mean[i]
        );
        assert!(
            (mean - d.mean[i]).abs() <= 4.0 * s / n.sqrt(),
            "{key} mean {mean}"
        );
        assert!((std / s - 1.0).abs() <= 0.3, "{key} std {std} vs {s}");
    }
    // The probability of max |e| after 1 s under the bound on every axis, counted here.
    let bound = 6e-4;
    let k = (0..rows.len())
        .filter(|&j| {
            AXIS_NAMES.iter().all(|a| {
                let x: f64 = rows[j][col(&format!("{a}_max_abs_error_after_1s"))]
                    .parse()
                    .unwrap();
                x < bound
            })
        })
        .count();
    twin(&[
        "study",
        "report",
        &p("study"),
        "--bound",
        &bound.to_string(),
    ]);
    let md = std::fs::read_to_string(dir.path().join("study/report/report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.starts_with("| rapier | ctc |"))
        .unwrap_or_else(|| panic!("no probability row in\n{md}"));
    println!("{line}");
    // Wilson's 95 % interval, written out here independently of the report's code.
    let (n, ph, z) = (200.0, k as f64 / 200.0, 1.959_963_984_540_054_f64);
    let centre = (ph + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (ph * (1.0 - ph) / n + z * z / (4.0 * n * n)).sqrt();
    let expected = format!(
        "| rapier | ctc | {k} / 200 | {ph:.3} | [{:.3}, {:.3}] |",
        (centre - half).max(0.0),
        (centre + half).min(1.0)
    );
    assert_eq!(line, expected);
}

/// Without the Coulomb term (viscous friction alone) the same proof on the default preset meets
/// every bound too, and finds no Coulomb friction where the plant has none.
#[test]
fn with_viscous_friction_alone_the_rapier_proof_meets_its_bounds() {
    let t = truth();
    let dir = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for run in ["identify_excite", "identify_validate"] {
        runs.push(measure_over(
            dir.path(),
            run,
            "[friction]\ncoulomb = 0.0\nviscous = 9.0\n",
        ));
    }
    let opts = IdentifyOptions::default();
    let estimate = identify(&runs[0], &RobotParams::default(), &opts).unwrap();
    let residual = validate(&estimate, &runs[1], opts.variant).unwrap();
    let r = estimate.report("viscous.mcap", Some(residual));
    let com_err = (0..3)
        .map(|i| (r.platform_com_m[i] - t.com[i]).abs())
        .fold(0.0, f64::max);
    println!(
        "viscous only: mass {:.4} kg, COM {:.3} mm off, viscous {:?}, validation {:.2} %",
        r.platform_mass_kg,
        1e3 * com_err,
        r.limb_viscous_ns_per_m,
        100.0 * residual
    );
    assert!((r.platform_mass_kg / t.mass - 1.0).abs() <= 0.01);
    assert!(com_err <= 1e-3, "COM {:?}", r.platform_com_m);
    for v in r.limb_viscous_ns_per_m {
        assert!(
            (v / t.viscous - 1.0).abs() <= 0.05,
            "{:?}",
            r.limb_viscous_ns_per_m
        );
    }
    for c in r.limb_coulomb_n {
        assert!(
            c < 0.05,
            "Coulomb {:?} where the plant has none",
            r.limb_coulomb_n
        );
    }
    assert!(residual <= 0.03);
}
