//! Heap allocations of one rapier-plant step (the project's rule: none in a plant step).
//! The plant's own code allocates nothing; rapier 0.36's pipeline allocates a few small
//! buffers every step (its modified-object lists, the active-interaction selection and the
//! solver's stage-sync cursors), which a caller cannot avoid. This test pins that count, so a
//! regression in the plant (or a rapier upgrade) shows.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use upsps_twin::robot::RobotParams;
use upsps_twin::runner::{build_controller, build_plant};
use upsps_twin::scenario::{PlantKind, Scenario};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Rapier 0.36.1's own allocations per step of this mechanism (measured with a backtrace per
/// allocation: ModifiedObjects::push_unchecked for bodies and joints, select_active_interactions,
/// StageSync::new, flush_modified_joints).
const RAPIER_ALLOCATIONS_PER_STEP: usize = 6;

#[test]
fn a_plant_step_allocates_only_what_rapier_does() {
    // Default scenario: friction (with its per-step motor update) and disturbance on.
    // Closed loop with CTC (which allocates nothing either), so the plant stays in its strokes.
    let mut s = Scenario::default();
    s.plant.kind = PlantKind::Rapier;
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
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 20..20 + steps {
        step(k);
    }
    let per_step = (ALLOCATIONS.load(Ordering::Relaxed) - before) as f64 / steps as f64;
    eprintln!("heap allocations per rapier-plant step: {per_step}");
    assert!(
        per_step <= RAPIER_ALLOCATIONS_PER_STEP as f64,
        "{per_step} allocations per step (rapier itself makes {RAPIER_ALLOCATIONS_PER_STEP})"
    );
}
