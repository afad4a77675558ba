//! Heap allocations of the flow solver's advances on the reference (cases/sandwich/reference.toml:
//! 50 x 8 box, fabric columns with the Robin interface, the core at rest), counted per thread by
//! the alloc-counter allocator. Issue 11: the columns' Newton iterations reuse their
//! buffers (geometry, column solve, Jacobian, LU); what is left is per substep and bounded here
//! (see the test's comment).

use flow_solver::{FlowSolver, Setup};
use std::path::PathBuf;

// the allocation count of this test's thread (alloc-counter)
#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml")
}

/// Allocations per substep of the reference's windows `from..to` (0.01 s each), after the
/// windows before `from` as the warm-up (not recording the Newton log: it allocates).
fn allocations_per_substep(from: usize, to: usize) -> f64 {
    let setup = Setup::from_scene(&reference(), "flow").expect("reference scene loads");
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    assert!(solver.column_newton().is_some(), "the reference's columns solve by Newton");
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    for w in 1..from {
        solver.advance_to(w as f64 * 0.01, &rest).expect("warm-up advance");
    }
    let substeps0 = solver.state().substeps;
    let start = alloc_counter::allocations();
    for w in from..to {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let count = alloc_counter::allocations() - start;
    let substeps = solver.state().substeps - substeps0;
    println!(
        "windows {from}..{to}: {count} allocations in {substeps} substeps, {:.1} per substep",
        count as f64 / substeps as f64
    );
    count as f64 / substeps as f64
}

#[test]
fn advances_on_the_reference_allocate_a_bounded_amount_per_substep() {
    // Through the stroke's end and into the injection (the front moving, the fabric loaded).
    let per_substep = allocations_per_substep(20, 120);
    // Measured 57.7 per substep (commit of this test; 466 before the buffers were reused,
    // with 1.6 Newton iterations per substep). What is left is per substep, not per Newton
    // iteration: the trial's outputs (roles, pressures, permeability, face fluxes, inflows:
    // step.rs / fluxes.rs `finish`), the air pockets (pockets.rs `Pockets::find`, twice per
    // substep, one Vec per pocket), the commit's work vectors (solver.rs `commit`: pore and air
    // volumes, overfull lists), the interpolated
    // interface (`advance_to`) and `check_reference`'s flood fill. Merged with the gates and
    // the cross-diffusion correction (issue 13) it measured 79.5: `Model::openings` built its
    // three Vecs in every Newton iteration (newton.rs), the cross-flux its stencils per
    // iteration. 68.5 since the Newton reuses the openings' buffers and skips the cross-flux
    // on meshes without skewed faces (the box). 44.4 since the Newton's LU factorizes only the
    // coupled rows in buffers it keeps (sparse_lu.rs `CoupledLu`; faer's numeric LU of the
    // whole pattern allocated in every factorization). The bound leaves 5 %.
    assert!(per_substep < 47.0, "{per_substep:.1} allocations per substep (measured 44.4)");
}
