//! The online estimator and the adaptive controller (docs/online.md), in closed loop on the
//! analytic plant: the payload found from what a robot measures, CTC on the online model
//! against CTC on the nominal one, no cost without a mismatch, a motionless robot, and no
//! allocation per update.

use upsps_twin::control::ctc::Ctc;
use upsps_twin::control::Controller;
use upsps_twin::record::series::SeriesRecorder;
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_estimator, build_plant, run_scenario};
use upsps_twin::run::estimator::settling::settling_time;
use upsps_twin::run::outcome::Summary;
use upsps_twin::run::scenario::Scenario;
use upsps_twin::run::sensor::Sensor;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

/// The mismatched payload case: a 20 % heavier platform with a 1 kg payload off centre, sensor
/// noise on (limb lengths 1e-5 m, forces 0.2 N), the paper move shifted away from the yaw
/// singularity (phi_z from -25 to -15 deg), no disturbance.
const PAYLOAD: &str = include_str!("../models/scenarios/online_payload.toml");

const ONLINE: &str = "[controller]\nmodel = \"online\"\n";
const NO_MISMATCH: (&str, &str) = (
    "platform_mass_scale = 1.2\npayload_mass = 1.0",
    "platform_mass_scale = 1.0\npayload_mass = 0.0",
);

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, "s.toml").unwrap()
}

fn run(text: &str) -> (Summary, SeriesRecorder) {
    let s = scenario(text);
    let mut rec = SeriesRecorder::with_capacity(s.steps() + 1);
    let summary = run_scenario(&s, &RobotParams::default(), &mut rec).unwrap();
    assert!(summary.completed(), "{:?}", summary.error());
    (summary, rec)
}

fn max_after_1s(s: &Summary) -> [f64; 4] {
    std::array::from_fn(|i| s.axes.get(i).max_abs_error_after_1s.unwrap())
}

/// The plant's platform: mass and centre of mass.
fn truth(text: &str) -> (f64, [f64; 3]) {
    let p = scenario(text).mismatch.apply(&RobotParams::default());
    (p.platform.mass, p.platform.com)
}

#[test]
fn the_online_estimate_finds_the_payload_well_before_the_end() {
    let text = format!("{PAYLOAD}{ONLINE}[estimator]\n");
    let (summary, rec) = run(&text);
    let (mass, com) = truth(&text);
    let est = |s: &upsps_twin::record::series::SeriesSample| s.estimate.unwrap();
    let t_mass = settling_time(
        rec.samples.iter().map(|s| (s.t, est(s).mass)),
        0.0,
        mass,
        0.02,
    );
    // The centre of mass within 2 mm: the largest error of the axes `axes`, against a 2 mm
    // band about 0 (shifted to 1 for a relative band).
    let within_2mm = |axes: std::ops::Range<usize>| {
        let err = move |s: &upsps_twin::record::series::SeriesSample| {
            axes.clone()
                .map(|i| (est(s).com[i] - com[i]).abs())
                .fold(0.0, f64::max)
        };
        settling_time(
            rec.samples.iter().map(|s| (s.t, 1.0 + err(s))),
            0.0,
            1.0,
            2e-3,
        )
    };
    let (t_xy, t_com) = (within_2mm(0..2), within_2mm(0..3));
    println!(
        "mass {mass} kg within 2 % after {t_mass:?} s; COM {com:?} within 2 mm after {t_xy:?} s \
         (x, y), {t_com:?} s (x, y, z)"
    );
    // Measured: the mass after 0.12 s of the 10 s run (the estimator starts after 0.11 s); the
    // centre of mass in the plane as soon, and its height, which only a tilt shows, after
    // 5.1 s, half-way through the move.
    assert!(t_mass.is_some_and(|t| t < 1.0), "{t_mass:?}");
    assert!(t_xy.is_some_and(|t| t < 1.0), "{t_xy:?}");
    assert!(t_com.is_some_and(|t| t < 6.5), "{t_com:?}");
    // The summary holds the final estimate, and it was handed on.
    let e = summary.estimate.unwrap();
    assert!((e.mass / mass - 1.0).abs() < 0.005, "{}", e.mass);
    assert!(
        e.handed_on && e.started_at.is_some_and(|t| t < 0.5),
        "{e:?}"
    );
    // The truth lies within a few of the reported standard deviations.
    assert!((e.mass - mass).abs() < 5.0 * e.mass_std + 1e-3, "{e:?}");
}

#[test]
fn ctc_on_the_online_model_tracks_better_than_on_the_nominal_one() {
    let (nominal, _) = run(&format!("{PAYLOAD}[estimator]\n"));
    let (online, _) = run(&format!("{PAYLOAD}{ONLINE}[estimator]\n"));
    let (a, b) = (max_after_1s(&nominal), max_after_1s(&online));
    let ratio: Vec<f64> = (0..4).map(|i| a[i] / b[i]).collect();
    println!("max |e| after 1 s: nominal {a:?}, online {b:?}, ratio {ratio:?}");
    // Measured ratios 2.2 (z), 11 (phi_x), 6.2 (phi_y), 4.9 (phi_z); asserted with margin.
    for (i, min) in [1.8, 5.0, 4.0, 3.0].into_iter().enumerate() {
        assert!(ratio[i] > min, "axis {i}: ratio {} <= {min}", ratio[i]);
    }
    assert!(online.max_abs_tau < 1.2 * nominal.max_abs_tau);
}

#[test]
fn without_a_mismatch_the_online_model_costs_nothing() {
    let fixed = PAYLOAD.replace(NO_MISMATCH.0, NO_MISMATCH.1);
    let online = format!("{PAYLOAD}{ONLINE}[estimator]\n").replace(NO_MISMATCH.0, NO_MISMATCH.1);
    let (a, b) = (max_after_1s(&run(&fixed).0), max_after_1s(&run(&online).0));
    println!("max |e| after 1 s: robot file {a:?}, online {b:?}");
    // Measured: z the same, the rotations 3 to 8 times below (the friction it learns and
    // compensates, which the robot file has none of).
    for i in 0..4 {
        assert!(b[i] <= 1.1 * a[i], "axis {i}: {} vs {}", b[i], a[i]);
    }
}

#[test]
fn a_motionless_robot_keeps_the_covariance_bounded_and_the_estimate_consistent() {
    // Eight seconds at one pose: nothing but gravity is excited.
    let text = format!("{PAYLOAD}{ONLINE}[initial]\nerror = [0.0, 0.0, 0.0, 0.0]\n[estimator]\n")
        .replace(
            "end = [0.323, 10.0, 10.0, -15.0]",
            "end = [0.313, 0.0, 0.0, -25.0]",
        )
        .replacen("[trajectory]", "duration = 8.0\n[trajectory]", 1);
    let s = scenario(&text);
    let robot = RobotParams::default();
    let (summary, rec) = run(&text);
    let prior_mass_std = robot.platform.mass;
    let (coulomb_std, viscous_std) = s
        .estimator
        .as_ref()
        .unwrap()
        .friction_std(s.controller.friction_compensation.as_ref());
    for smp in &rec.samples {
        let e = smp.estimate.unwrap();
        assert!(e.mass > 0.0 && e.mass_std <= prior_mass_std, "{e:?}");
        assert!(
            e.coulomb.iter().chain(&e.viscous).all(|v| *v >= 0.0),
            "{e:?}"
        );
        assert!(e.coulomb_std.iter().all(|v| *v <= coulomb_std + 1e-9));
        assert!(e.viscous_std.iter().all(|v| *v <= viscous_std + 1e-9));
        let all = [e.mass, e.mass_std]
            .into_iter()
            .chain(e.com)
            .chain(e.com_std)
            .chain(e.coulomb_std);
        assert!(all.into_iter().all(f64::is_finite), "{e:?}");
    }
    // The mass is seen through gravity alone and is still found; the friction, never excited,
    // falls back towards its prior's spread and stays unused.
    let e = summary.estimate.unwrap();
    let (mass, _) = truth(&text);
    assert!((e.mass / mass - 1.0).abs() < 0.01, "{e:?}");
    assert!(
        e.viscous_std.iter().all(|v| *v > 0.5 * viscous_std),
        "{e:?}"
    );
}

#[test]
fn an_estimator_update_and_the_model_it_hands_on_do_not_allocate() {
    let s = scenario(&format!("{PAYLOAD}{ONLINE}[estimator]\n"));
    let robot = RobotParams::default();
    let mut plant = build_plant(&s, &robot).unwrap();
    let mut est = build_estimator(&s, &robot).unwrap().unwrap();
    let model = upsps_twin::robot::RobotModel::new(&robot, s.controller.variant);
    let mut ctc = Ctc::new(model, s.gains(), None);
    let mut sensor = Sensor::new(&s.sensor, s.seed);
    let traj = s.trajectory();
    let mut tau = nalgebra::Vector4::zeros();
    let (mut before, mut handed) = (0, 0);
    for k in 0..3000 {
        if k == 1000 {
            before = allocations(); // past the start: the estimate is handed on from here
        }
        let t = k as f64 * s.control_period;
        let q = sensor.record_limbs(plant.telemetry()).q;
        if k > 0 {
            if let Some(m) = est.update(t, &q, &tau, &traj.eval(t).xd) {
                ctc.adopt(m);
                handed += 1;
            }
        }
        tau = ctc.compute(t, &traj.eval(t), &plant.state()).unwrap().tau;
        plant.step(&sensor.actuate(&tau)).unwrap();
    }
    let n = allocations() - before;
    assert_eq!(n, 0, "{n} heap allocations in 2000 estimator updates");
    assert!(handed > 2000, "{handed}");
}

#[test]
fn the_page_states_the_truth_the_delay_and_the_start_up() {
    use upsps_twin::run::estimator::causal_filter::{estimator_delay, warm_up_periods};
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/online.md"))
        .unwrap()
        .replace('\n', " ");
    let scenario_text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/online.in/online.toml"
    ))
    .unwrap();
    let (mass, com) = truth(&scenario_text);
    let nominal = RobotParams::default().platform.mass;
    let c = com.map(|v| format!("{:.2}", v * 1e3));
    let off = nalgebra::Vector3::from(com).norm() * 1e3;
    let (dt, cutoff) = (1e-3, 10.0);
    let filter_ms = (estimator_delay(cutoff, dt) - dt) * 1e3;
    for quoted in [
        format!(
            "The robot's platform is {mass:.1} kg with its centre of mass at ({}) mm",
            c.join(", ")
        ),
        format!("the robot file says {nominal:.1} kg"),
        format!(
            "a platform {:.1} kg too light and a centre of mass {off:.1} mm off",
            mass - nominal
        ),
        format!("group delay is {filter_ms:.1} ms"),
        format!("**{:.1} ms**", estimator_delay(cutoff, dt) * 1e3),
        format!("({} ms at 10 Hz)", warm_up_periods(cutoff, dt)),
        format!("(0.5: the mass {:.2} kg/s)", 0.5 * nominal),
    ] {
        assert!(
            page.contains(&quoted),
            "docs/online.md does not say: {quoted}"
        );
    }
}

#[test]
fn on_the_rapier_plant_the_estimate_and_the_online_model_hold_too() {
    let rapier = |t: String| {
        t.replacen(
            "[trajectory]",
            "[plant]\nkind = \"rapier\"\n[trajectory]",
            1,
        )
    };
    let (nominal, _) = run(&rapier(format!("{PAYLOAD}[estimator]\n")));
    let text = rapier(format!("{PAYLOAD}{ONLINE}[estimator]\n"));
    let (online, _) = run(&text);
    let (mass, com) = truth(&text);
    let e = online.estimate.unwrap();
    let com_err = (0..3)
        .map(|i| (e.com[i] - com[i]).abs())
        .fold(0.0, f64::max);
    let (a, b) = (max_after_1s(&nominal), max_after_1s(&online));
    println!(
        "rapier: mass {} vs {mass}, COM error {com_err:e} m; max |e| after 1 s {a:?} vs {b:?}",
        e.mass
    );
    // Measured: mass 0.05 % off, COM 1.0 mm; ratios 2.2, 7.5, 5.2, 4.5.
    assert!(
        (e.mass / mass - 1.0).abs() < 0.02 && com_err < 2e-3,
        "{e:?}"
    );
    for (i, min) in [1.8, 5.0, 3.5, 2.5].into_iter().enumerate() {
        assert!(a[i] / b[i] > min, "axis {i}: {} vs {}", a[i], b[i]);
    }
}

#[test]
fn the_recording_has_the_estimate_channels_only_when_there_is_an_estimator() {
    use upsps_twin::record::inspect::read_run;
    use upsps_twin::record::{McapRecorder, RunInfo};
    let dir = tempfile::tempdir().unwrap();
    let robot = RobotParams::default();
    let short = |t: String| t.replacen("[trajectory]", "duration = 0.3\n[trajectory]", 1);
    for (name, text, with) in [
        (
            "on.mcap",
            short(format!("{PAYLOAD}{ONLINE}[estimator]\n")),
            true,
        ),
        ("off.mcap", short(PAYLOAD.to_string()), false),
    ] {
        let s = scenario(&text);
        let path = dir.path().join(name);
        let mut rec = McapRecorder::create(&path, RunInfo::new(&s, &robot)).unwrap();
        let summary = run_scenario(&s, &robot, &mut rec).unwrap();
        assert!(summary.completed(), "{:?}", summary.error());
        drop(rec);
        let report = read_run(&std::fs::read(&path).unwrap());
        for topic in ["/estimate/parameters", "/estimate/residual"] {
            let n = report.channel(topic).map(|c| c.messages);
            // Every recorded period, the final state included.
            let expected = with.then_some(s.steps() as u64 + 1);
            assert_eq!(n, expected, "{name} {topic}");
        }
        assert_eq!(summary.estimate.is_some(), with);
    }
}
