//! Random damage to a valid run's MCAP (bit flips, truncations, inserted bytes, huge length
//! fields) never panics `inspect`'s reader, and what it allocates stays bounded by the file
//! (the record limit of `upsps_twin::record::integrity::allocation_limit`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::OnceLock;

use proptest::prelude::*;

use upsps_twin::record::inspect::read_run;
use upsps_twin::record::integrity::{allocation_limit, Integrity};
use upsps_twin::record::{McapRecorder, RunInfo};
use upsps_twin::run::build::run_scenario;
use upsps_twin::run::scenario::Scenario;

/// Counts this thread's live heap bytes and their peak (other tests run on other threads).
struct Peak;

thread_local! {
    static LIVE: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
}

fn grow(n: usize) {
    LIVE.with(|l| {
        let now = l.get() + n;
        l.set(now);
        PEAK.with(|p| p.set(p.get().max(now)));
    });
}

fn shrink(n: usize) {
    LIVE.with(|l| l.set(l.get().saturating_sub(n)));
}

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        grow(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        shrink(l.size());
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        grow(n);
        shrink(l.size());
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// Bytes allocated at the peak of `f` above what was live before it.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let out = f();
    (out, PEAK.with(Cell::get) - base)
}

/// A short default run's file, made once.
fn valid() -> &'static [u8] {
    static FILE: OnceLock<Vec<u8>> = OnceLock::new();
    FILE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let scenario = Scenario {
            duration: 0.3,
            ..Scenario::default()
        };
        let robot = Default::default();
        let mut rec = McapRecorder::create(&path, RunInfo::new(&scenario, &robot)).unwrap();
        let s = run_scenario(&scenario, &robot, &mut rec).unwrap();
        assert!(s.completed());
        drop(rec);
        std::fs::read(&path).unwrap()
    })
}

#[derive(Debug, Clone)]
enum Damage {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    /// Eight bytes at a position set to a huge little-endian length.
    HugeLength(usize, u64),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => (any::<usize>(), 0..8u8).prop_map(|(p, b)| Damage::Flip(p, b)),
        1 => any::<usize>().prop_map(Damage::Truncate),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(p, b)| Damage::Insert(p, b)),
        2 => (any::<usize>(), prop_oneof![Just(u64::MAX), Just(1u64 << 40), 1u64 << 20..1u64 << 32])
            .prop_map(|(p, v)| Damage::HugeLength(p, v)),
    ]
}

fn apply(bytes: &mut Vec<u8>, d: &Damage) {
    let n = bytes.len();
    match d {
        Damage::Flip(p, b) => bytes[p % n] ^= 1 << b,
        Damage::Truncate(p) => bytes.truncate(p % n),
        Damage::Insert(p, ins) => {
            let at = p % (n + 1);
            bytes.splice(at..at, ins.iter().copied());
        }
        Damage::HugeLength(p, v) if n >= 8 => {
            let at = p % (n - 7);
            bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
        }
        Damage::HugeLength(..) => {}
    }
}

/// Every case is drawn from this seed: the same cases on every run.
const SEED: u64 = 2;

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    #[test]
    fn damaged_files_are_reported_within_bounded_memory(ds in proptest::collection::vec(damage(), 1..4)) {
        let mut bytes = valid().to_vec();
        for d in &ds {
            apply(&mut bytes, d);
        }
        let len = bytes.len();
        let (r, peak) = peak_of(|| read_run(&bytes));
        // The decoded chunk, the reader's buffers and the report: a few times the limit at most.
        let bound = 3 * allocation_limit(len) + 4 * len;
        prop_assert!(peak <= bound, "{peak} bytes allocated for a {len}-byte file (bound {bound})");
        if r.finalised {
            prop_assert!(r.truncated.is_none());
        } else {
            prop_assert!(r.truncated.is_some(), "{:?}", r.integrity);
        }
    }
}

/// The reader is not simply lenient: the damage of a fixed stream is almost always seen, the
/// valid file is intact, and a flipped byte inside a chunk is named as that chunk.
#[test]
fn damage_is_seen_and_placed() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let (r, peak) = peak_of(|| read_run(valid()));
    assert_eq!(r.integrity, Integrity::Intact);
    assert!(
        peak > valid().len(),
        "the allocation count sees nothing: {peak}"
    );
    let mut runner = TestRunner::deterministic();
    let strategy = proptest::collection::vec(damage(), 1..4);
    let mut seen = 0;
    for _ in 0..200 {
        let mut bytes = valid().to_vec();
        for d in strategy.new_tree(&mut runner).unwrap().current() {
            apply(&mut bytes, &d);
        }
        seen += usize::from(read_run(&bytes).integrity != Integrity::Intact);
    }
    assert!(seen >= 190, "only {seen} of 200 damaged files reported");

    let mut bytes = valid().to_vec();
    bytes[3000] ^= 0x10; // inside the first chunk: 8-byte magic, 33-byte header, then chunk 0
    match read_run(&bytes).integrity {
        Integrity::Damaged(why) => {
            assert!(why.to_string().starts_with("chunk 0 at offset 41"), "{why}")
        }
        other => panic!("{other:?}"),
    }
}
