//! Evaluation allocates nothing, one row or a batch at a time (counted by a global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads may allocate while the test runs (seen once on
    // a loaded machine), and those allocations are not the engine's.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn evaluation_does_not_allocate() {
    let engines = [
        afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL,
        afrl_fuzzy::controllers::TERRAIN_CONTROLLER_FLL,
        include_str!("fixtures/hand.fll"),
        include_str!("fixtures/features.fll"),
    ];
    for fll in engines {
        let mut engine = afrl_fuzzy::engine_from_fll(fll).unwrap();
        let ni = engine.model().inputs.len();
        let mut out = vec![0.0; engine.model().outputs.len()];
        let inputs: Vec<Vec<f64>> = (0..64).map(|k| (0..ni).map(|i| ((k * 7 + i * 3) % 23) as f64 / 11.0 - 1.0).collect()).collect();
        let mut batch = engine.new_batch(64);
        for (r, row) in inputs.iter().enumerate() {
            for (i, &x) in row.iter().enumerate() {
                batch.input_mut(i)[r] = x;
            }
        }
        let before = allocations();
        for row in &inputs {
            engine.evaluate(row, &mut out);
        }
        engine.process_batch(&mut batch);
        let after = allocations();
        assert_eq!(after, before, "{} allocations while evaluating {}", after - before, engine.model().name);
    }
}
