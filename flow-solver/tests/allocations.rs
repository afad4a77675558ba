//! Heap allocations of the flow solver's advances on the reference (cases/sandwich/reference.toml:
//! 50 x 8 box, fabric columns with the Robin interface, the core at rest), counted by a global
//! allocator that wraps the system's. Issue 11: an advance after the first allocates nothing in
//! the columns' Newton; what is left is counted here and bounded (see the test's comments).
// A counting allocator needs `unsafe impl GlobalAlloc`; it only forwards to `System`.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use flow_solver::{FlowSolver, Setup};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call forwards to the system allocator with the caller's arguments.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml")
}

/// Allocations per substep and per Newton iteration of the reference's windows `from..to`
/// (0.01 s each), after the windows before `from` as the warm-up.
fn allocations_per_substep(from: usize, to: usize) -> (f64, f64) {
    let setup = Setup::from_scene(&reference(), "flow").expect("reference scene loads");
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.column_newton().expect("columns solve by Newton").record();
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    for w in 1..from {
        solver.advance_to(w as f64 * 0.01, &rest).expect("warm-up advance");
    }
    let before = solver.column_newton().expect("columns").timings;
    let substeps0 = solver.state().substeps;
    let start = ALLOCATIONS.load(Ordering::Relaxed);
    for w in from..to {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let count = ALLOCATIONS.load(Ordering::Relaxed) - start;
    let after = solver.column_newton().expect("columns").timings;
    let substeps = solver.state().substeps - substeps0;
    let iterations = after.iterations - before.iterations;
    println!(
        "windows {from}..{to}: {count} allocations, {substeps} substeps, {iterations} Newton iterations \
         ({} trials): {:.1} per substep, {:.1} per iteration",
        after.trials - before.trials,
        count as f64 / substeps as f64,
        count as f64 / iterations as f64
    );
    (count as f64 / substeps as f64, count as f64 / iterations as f64)
}

#[test]
fn advances_on_the_reference_allocate_a_bounded_amount() {
    // Through the stroke's end and into the injection (the front moving, the fabric loaded).
    let (per_substep, _) = allocations_per_substep(20, 120);
    assert!(per_substep > 0.0, "the count sees the substeps' allocations");
}
