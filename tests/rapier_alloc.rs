//! Heap allocations of one rapier-plant step (the project's rule: none in a plant step).
//! The plant's own code allocates nothing; rapier 0.36's pipeline allocates a few small
//! buffers every step (its modified-object lists, the active-interaction selection and the
//! solver's stage-sync cursors), which a caller cannot avoid. These tests pin those counts, so
//! a regression in the plant (or a rapier upgrade) shows.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

use upsps_twin::plant::rapier::RapierSettings;
use upsps_twin::robot::RobotParams;
use upsps_twin::run::build::{build_controller, build_plant};
use upsps_twin::run::scenario::{PlantKind, Scenario};

/// Rapier 0.36.1's own allocations per step of this mechanism with impulse joints (measured
/// with a backtrace per allocation: ModifiedObjects::push_unchecked for bodies and joints,
/// select_active_interactions, StageSync::new, flush_modified_joints).
const RAPIER_ALLOCATIONS_PER_STEP: usize = 6;

/// With the tree as multibodies rapier also allocates in its multibody code (per multibody
/// and sub-step: solver-velocity vectors, Jacobian and mass-matrix workspaces).
const RAPIER_MULTIBODY_ALLOCATIONS_PER_STEP: usize = 55;

/// Allocations per closed-loop period (CTC + plant step + the recorder's queries), default
/// scenario with friction (and its per-step motor update) and disturbance on.
fn allocations_per_step(settings: RapierSettings) -> f64 {
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
    s.rapier = settings;
    let params = RobotParams::default();
    let mut plant = build_plant(&s, &params).unwrap();
    let mut ctc = build_controller(&s, &params).unwrap();
    let tr = s.septic();
    let mut step = |k: usize| {
        let t = k as f64 * s.control_period;
        let out = ctc.compute(t, &tr.eval(t), &plant.state()).unwrap();
        plant.step(&out.tau).unwrap();
        std::hint::black_box(plant.link_poses());
        std::hint::black_box(plant.telemetry());
    };
    for k in 0..20 {
        step(k);
    }
    let steps = 200;
    let before = allocations();
    for k in 20..20 + steps {
        step(k);
    }
    (allocations() - before) as f64 / steps as f64
}

#[test]
fn a_plant_step_allocates_only_what_rapier_does() {
    let per_step = allocations_per_step(RapierSettings::default());
    eprintln!("heap allocations per rapier-plant step: {per_step}");
    assert!(
        per_step <= RAPIER_ALLOCATIONS_PER_STEP as f64,
        "{per_step} allocations per step (rapier itself makes {RAPIER_ALLOCATIONS_PER_STEP})"
    );
}

#[test]
fn the_multibody_preset_allocates_what_its_docs_say() {
    let per_step = allocations_per_step(RapierSettings::multibody());
    eprintln!("heap allocations per rapier-plant step, multibody: {per_step}");
    assert!(
        per_step <= RAPIER_MULTIBODY_ALLOCATIONS_PER_STEP as f64,
        "{per_step} allocations per step (rapier's multibody code makes {RAPIER_MULTIBODY_ALLOCATIONS_PER_STEP})"
    );
    assert!(
        per_step > RAPIER_ALLOCATIONS_PER_STEP as f64,
        "{per_step}: the multibody no longer allocates more than the impulse joints; update RapierSettings::multibody's docs"
    );
}

#[test]
fn a_plant_event_costs_rapier_one_allocation_in_its_step() {
    // The platform's new mass properties are combined before the run; rapier boxes them.
    let text = "[plant]\nkind = \"rapier\"\n[[event]]\ntime = 0.03\npayload_mass = 1.0\n\
                payload_position = [0.03, -0.02, 0.01]\n";
    let s = Scenario::from_toml_str(text, "events.toml").unwrap();
    let params = RobotParams::default();
    let mut plant = build_plant(&s, &params).unwrap();
    let mut ctc = build_controller(&s, &params).unwrap();
    let tr = s.septic();
    let per_step: Vec<usize> = (0..60)
        .map(|k| {
            let t = k as f64 * s.control_period;
            let out = ctc.compute(t, &tr.eval(t), &plant.state()).unwrap();
            let before = allocations();
            plant.step(&out.tau).unwrap();
            allocations() - before
        })
        .collect();
    let usual = per_step[40];
    eprintln!(
        "allocations per rapier step around the event (step 30): {:?}",
        &per_step[25..35]
    );
    assert!(per_step[20..60]
        .iter()
        .enumerate()
        .all(|(i, &n)| i == 10 || n == usual));
    assert_eq!(per_step[30], usual + 1, "{per_step:?}");
}
