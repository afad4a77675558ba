//! Anderson acceleration of a fixed-point iteration x = G(x) (window of `depth` differences):
//! x_next = G(x_k) - sum_j gamma_j dG_j, with gamma the least-squares fit of the residual
//! f_k = G(x_k) - x_k by its differences dF_j (Walker and Ni 2011). It accelerates the
//! fixed-stress split, whose slow modes (a line of the solid whose length the supports fix)
//! contract by nearly 1 at small steps (Both et al. 2019 use it for the same reason).

use std::collections::VecDeque;

use faer::linalg::solvers::SolveLstsq;
use faer::Mat;

pub struct Anderson {
    depth: usize,
    last: Option<(Vec<f64>, Vec<f64>)>,
    d_g: VecDeque<Vec<f64>>,
    d_f: VecDeque<Vec<f64>>,
}

impl Anderson {
    pub fn new(depth: usize) -> Anderson {
        Anderson { depth, last: None, d_g: VecDeque::new(), d_f: VecDeque::new() }
    }

    /// The next iterate from the current one `x` and its image `g` = G(x).
    pub fn next(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let f: Vec<f64> = g.iter().zip(x).map(|(a, b)| a - b).collect();
        if let Some((g_last, f_last)) = self.last.take() {
            self.d_g.push_front(g.iter().zip(&g_last).map(|(a, b)| a - b).collect());
            self.d_f.push_front(f.iter().zip(&f_last).map(|(a, b)| a - b).collect());
            // The least-squares fit needs no more differences than unknowns.
            self.d_g.truncate(self.depth.min(f.len()));
            self.d_f.truncate(self.depth.min(f.len()));
        }
        self.last = Some((g.to_vec(), f.clone()));
        let m = self.d_f.len();
        if m == 0 {
            return g.to_vec();
        }
        let n = f.len();
        let a = Mat::<f64>::from_fn(n, m, |i, j| self.d_f[j][i]);
        let gamma = a.col_piv_qr().solve_lstsq(Mat::<f64>::from_fn(n, 1, |i, _| f[i]));
        if (0..m).any(|j| !gamma[(j, 0)].is_finite()) {
            // A degenerate history: restart from the plain iterate.
            self.d_g.clear();
            self.d_f.clear();
            return g.to_vec();
        }
        (0..n).map(|i| g[i] - (0..m).map(|j| gamma[(j, 0)] * self.d_g[j][i]).sum::<f64>()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_linear_iteration_converges_in_a_few_steps() {
        // G(x) = A x + b with contraction 0.999 in one mode: plain iteration needs ~2e4
        // steps for 1e-8; Anderson with depth 3 solves a 2 x 2 linear map exactly after 3.
        let g = |x: &[f64]| vec![0.999 * x[0] + 1.0, 0.5 * x[1] - 0.2 * x[0] + 2.0];
        let exact = [1000.0, 2.0 * (2.0 - 200.0)];
        let mut acc = Anderson::new(3);
        let mut x = vec![0.0, 0.0];
        for _ in 0..6 {
            let gx = g(&x);
            x = acc.next(&x, &gx);
        }
        assert!((x[0] - exact[0]).abs() < 1e-8 * 1000.0 && (x[1] - exact[1]).abs() < 1e-8 * 1000.0, "{x:?}");
    }
}
