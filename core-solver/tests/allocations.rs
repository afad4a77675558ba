//! Heap allocations of the core's coupling iterations on the reference (cases/sandwich/
//! reference.toml: 100 x 10 quad8, a pressure per interface vertex, the condensed compliance),
//! counted per thread by the alloc-counter allocator. Issue 11: an iteration is one dense
//! product into buffers the participant keeps.

mod common;

use core_solver::participant::PRESSURE;
use core_solver::CoreParticipant;
use protocol::{FieldSet, Participant, TimeWindow};
use std::path::PathBuf;

// the allocation count of this test's thread (alloc-counter)
#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml")
}

fn window(index: u64, iteration: u32) -> TimeWindow {
    TimeWindow { index, start: 0.01 * index as f64, size: 0.01, iteration }
}

/// Allocations counted while `f` runs.
fn counted<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let start = alloc_counter::allocations();
    let value = f();
    (value, alloc_counter::allocations() - start)
}

#[test]
fn coupling_iterations_on_the_reference_allocate_only_the_returned_message() {
    let dir = common::scratch("allocations");
    let mut core = CoreParticipant::from_scene(&reference(), "core", &dir.join("run")).expect("reference core builds");
    let coords = core.interface().meshes[0].coords.clone();
    // A pressure rising along the strip and from window to window, as the injection's does.
    let pressure = |w: u64, k: u32| -> FieldSet {
        let values =
            coords.chunks(2).map(|x| 1.0e5 + 5.0e3 * (w as f64 + 0.5 * k as f64) * (1.0 - 5.0 * x[0])).collect();
        FieldSet::new().with(PRESSURE, values)
    };
    // Window 0 writes the first VTU file (output time 0) and sizes the buffers.
    let (mut in_advances, mut in_windows, mut advances) = (0, 0, 0);
    for w in 0..21 {
        let reads: Vec<FieldSet> = (0..3).map(|k| pressure(w, k)).collect();
        let ((), window_work) = counted(|| core.save_checkpoint());
        let mut per_window = window_work;
        for (k, read) in reads.iter().enumerate() {
            if k > 0 {
                let ((), n) = counted(|| core.restore_checkpoint());
                per_window += n;
            }
            let (written, n) = counted(|| core.advance(&window(w, k as u32 + 1), read).expect("advances"));
            drop(written);
            if w > 0 {
                in_advances += n;
                advances += 1;
            }
        }
        let (metrics, n) = counted(|| core.accept_window(&window(w, 3)).expect("accepts"));
        drop(metrics);
        if w > 0 {
            in_windows += per_window + n;
        }
    }
    let per_advance = in_advances as f64 / advances as f64;
    println!("{per_advance} allocations per advance, {} per window outside them", in_windows as f64 / 20.0);
    // The returned message is protocol's FieldSet: its list of fields, the field's name and its
    // values are 3 allocations; everything else reuses the participant's buffers (measured 3.0;
    // by reading the code of 5d349d3, 5 there: the forces, the product and the state's copy of
    // it, less the values the message took over).
    assert!(per_advance <= 3.0, "{per_advance} allocations per advance");
}
