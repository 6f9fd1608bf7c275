//! The Fourier trajectory kind through the scenario file: round trip, validation, and runs of
//! both plants on it. The series' own derivatives and rest at the ends are unit tests of
//! `src/trajectory/fourier.rs`.

use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::recorder::NullRecorder;
use upsps_twin::run::scenario::{FourierConfig, PlantKind, Scenario, TrajectoryKind};
use upsps_twin::trajectory::Trajectory;

const FOURIER: &str = r#"
name = "fourier-test"
duration = 6.0

[trajectory]
kind = "fourier"
duration = 6.0

[trajectory.fourier]
centre = [0.318, 0.0, 0.0, -5.0]
base_frequency = 0.25
harmonics = 3
ramp = 1.0
a = [[0.004, -0.002, 0.001], [3.0, -1.0, 0.5], [-2.0, 1.5, 0.5], [2.0, 1.0, -1.0]]
b = [[0.002, 0.001, -0.001], [1.0, 2.0, -0.5], [2.0, -1.0, 1.0], [-1.5, 0.5, 1.0]]
"#;

fn fourier() -> Scenario {
    Scenario::from_toml_str(FOURIER, "fourier.toml").unwrap()
}

fn refusal(text: &str) -> String {
    Scenario::from_toml_str(text, "f.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn a_fourier_scenario_round_trips_and_starts_on_its_centre() {
    let s = fourier();
    assert_eq!(s.trajectory.kind, TrajectoryKind::Fourier);
    let Trajectory::Fourier(f) = s.trajectory() else {
        panic!("kind = \"fourier\" gives a Fourier trajectory");
    };
    assert_eq!(f.harmonics, 3);
    assert!((f.centre[3] - (-5f64).to_radians()).abs() < 1e-15);
    assert!((f.a[1][0] - 3f64.to_radians()).abs() < 1e-15);
    // Written and read back: the same scenario; the SI series converts back to the same table
    // (up to the degree conversions' rounding).
    let back = Scenario::from_toml_str(&s.to_toml(), "back.toml").unwrap();
    assert_eq!(back, s);
    let table = s.trajectory.fourier.as_ref().unwrap();
    let again = FourierConfig::from_fourier(&f);
    assert_eq!(again.harmonics, table.harmonics);
    for i in 0..4 {
        for l in 0..3 {
            assert!((again.a[i][l] - table.a[i][l]).abs() < 1e-12);
            assert!((again.b[i][l] - table.b[i][l]).abs() < 1e-12);
        }
    }
    // The run starts at rest on the centre, off it only by the stated initial error.
    let x0 = s.initial_state();
    assert!((x0.x[0] - (0.318 - s.initial.error[0])).abs() < 1e-15);
    assert_eq!(x0.xd, nalgebra::Vector4::from(s.initial.velocity));
}

#[test]
fn a_septic_scenario_writes_no_fourier_keys() {
    // The septic default writes as it did before the Fourier kind existed.
    let text = Scenario::default().to_toml();
    assert!(
        !text.contains("kind = \"septic\"") && !text.contains("fourier"),
        "{text}"
    );
    assert_eq!(
        Scenario::default().trajectory(),
        Scenario::default().septic().into()
    );
}

#[test]
fn fourier_keys_are_validated_with_key_and_range() {
    let cases = [
        (
            "harmonics = 3",
            "harmonics = 11",
            "trajectory.fourier.harmonics",
            "[1, 10]",
        ),
        (
            "base_frequency = 0.25",
            "base_frequency = 4.0",
            "base_frequency",
            "10 Hz",
        ),
        (
            "base_frequency = 0.25",
            "base_frequency = -1.0",
            "base_frequency",
            "(0, ",
        ),
        (
            "ramp = 1.0",
            "ramp = 3.5",
            "trajectory.fourier.ramp",
            "(0, 3]",
        ),
        (
            "[0.004, -0.002, 0.001]",
            "[0.004, -0.002]",
            "trajectory.fourier.a[0]",
            "harmonics = 3",
        ),
        (
            "[3.0, -1.0, 0.5]",
            "[3.0, -1.0, 5000.0]",
            "trajectory.fourier.a[1][2]",
            "[-1000, 1000]",
        ),
        (
            "centre = [0.318,",
            "centre = [nan,",
            "trajectory.fourier.centre",
            "finite",
        ),
    ];
    for (from, to, key, range) in cases {
        let text = FOURIER.replacen(from, to, 1);
        assert_ne!(text, FOURIER, "{from}");
        let e = refusal(&text);
        assert!(e.contains(key) && e.contains(range), "{to}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let e = refusal(&FOURIER.replacen("kind = \"fourier\"", "", 1));
    assert!(
        e.contains("trajectory.fourier") && e.contains("septic"),
        "{e}"
    );
    let e = refusal("[trajectory]\nkind = \"fourier\"\n");
    assert!(e.contains("[trajectory.fourier]"), "{e}");
    let e = refusal("[trajectory]\nkind = \"cosine\"\n");
    assert!(e.contains("cosine"), "{e}");
}

#[test]
fn ctc_follows_a_fourier_trajectory_on_both_plants() {
    let mut s = fourier();
    s.friction.enabled = false;
    s.disturbance.enabled = false;
    for plant in [PlantKind::Analytic, PlantKind::Rapier] {
        s.plant.kind = plant;
        let r = run_scenario(&s, &RobotParams::default(), &mut NullRecorder).unwrap();
        assert!(r.completed(), "{plant:?}: {:?}", r.error());
        assert_eq!(r.steps, 6000);
        // The error decays from e0 = 1e-3 (Eq. 44): after the first second it is far below.
        for i in 0..4 {
            let e = r.axes.get(i).max_abs_error_after_1s;
            assert!(e < 1e-4, "{plant:?} axis {i}: {e}");
        }
    }
}
