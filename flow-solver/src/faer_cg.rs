//! What kept_factor.rs and multigrid_cg.rs share of faer's conjugate gradients: the
//! parameters (a given initial guess, an absolute tolerance, a cap) and the contiguous columns
//! an operator works on.

use faer::matrix_free::conjugate_gradient::CgParams;
use faer::matrix_free::InitialGuessStatus;
use faer::{MatMut, MatRef};

/// Stop at ||r|| <= `tolerance`, after at most `max_iters`. The guess is always given: faer
/// 0.24.4's "zero initial guess" leaves its residual uninitialised.
pub fn params(tolerance: f64, max_iters: usize) -> CgParams<f64> {
    CgParams {
        initial_guess: InitialGuessStatus::MaybeNonZero,
        abs_tolerance: tolerance,
        rel_tolerance: 0.0,
        max_iters,
        ..Default::default()
    }
}

/// The single contiguous columns faer's CG passes an operator: (input, output) as slices.
pub fn columns<'a>(rhs: MatRef<'a, f64>, out: MatMut<'a, f64>) -> (&'a [f64], &'a mut [f64]) {
    let x = rhs.col(0).try_as_col_major().expect("faer's CG passes contiguous columns").as_slice();
    let y = out.col_mut(0).try_as_col_major_mut().expect("faer's CG passes contiguous columns").as_slice_mut();
    (x, y)
}
