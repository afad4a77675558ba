//! Convergence measures on the un-accelerated residual.
