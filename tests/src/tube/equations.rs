//! The discrete quasi-1D tube flow of DESIGN.md section 6: residual and analytic Jacobian of one
//! implicit-Euler step (the cell equations of preCICE's elastic-tube-1d tutorial fluid).
//!
//! Unknowns are interleaved per node, `[u_0, p_0, u_1, p_1, ..., u_N, p_N]`, so the Jacobian is
//! banded. Row `2i` is node i's momentum equation (inlet velocity / outlet velocity extrapolation
//! at the ends), row `2i + 1` its continuity equation (inlet pressure extrapolation /
//! non-reflecting outlet at the ends).

/// Index of u_i in the unknown vector.
pub const fn u_index(i: usize) -> usize {
    2 * i
}

/// Index of p_i in the unknown vector.
pub const fn p_index(i: usize) -> usize {
    2 * i + 1
}

/// Everything one step needs besides the unknowns. Slices have N + 1 entries (one per node).
#[derive(Debug, Clone, Copy)]
pub struct StepData<'a> {
    /// Velocity at the start of the step.
    pub u0: &'a [f64],
    /// Pressure at the start of the step (only p0_N enters, in the outlet condition).
    pub p0: &'a [f64],
    /// Cross-section at the start of the step.
    pub a0: &'a [f64],
    /// Cross-section at the end of the step (the one received from the solid).
    pub a: &'a [f64],
    /// Node spacing.
    pub dx: f64,
    /// Step size.
    pub dt: f64,
    /// Prescribed inlet velocity at the end of the step.
    pub u_inlet: f64,
    /// Squared wave speed c^2 = E / (2 r0) of the non-reflecting outlet.
    pub c2: f64,
}

impl StepData<'_> {
    /// Number of cells N.
    pub fn cells(&self) -> usize {
        self.a.len() - 1
    }

    /// s = sqrt(c^2 - p0_N / 2) and d = (u_N - u0_N) / 4 of the outlet condition
    /// p_N = 2 (c^2 - (s - d)^2). The caller checks that p0_N < 2 c^2.
    fn outlet_terms(&self, u_outlet: f64) -> (f64, f64) {
        let n = self.cells();
        ((self.c2 - self.p0[n] / 2.0).sqrt(), (u_outlet - self.u0[n]) / 4.0)
    }
}

/// Writes R(x) into `r` (length 2 (N + 1)); `x` is the interleaved unknown vector.
pub fn residual(d: &StepData, x: &[f64], r: &mut [f64]) {
    let n = d.cells();
    let u = |i: usize| x[u_index(i)];
    let p = |i: usize| x[p_index(i)];
    let a = d.a;
    let s = d.dx / d.dt;
    for i in 1..n {
        let a_minus = a[i - 1] + a[i];
        let a_plus = a[i] + a[i + 1];
        r[u_index(i)] = (d.u0[i] * d.a0[i] - u(i) * a[i]) * s - 0.25 * a_plus * (u(i) * u(i + 1) + u(i) * u(i))
            + 0.25 * a_minus * (u(i - 1) * u(i) + u(i - 1) * u(i - 1))
            + 0.25 * (a_minus * p(i - 1) + (a[i + 1] - a[i - 1]) * p(i) - a_plus * p(i + 1));
        r[p_index(i)] =
            (d.a0[i] - a[i]) * s + 0.25 * (a_minus * u(i - 1) + (a[i - 1] - a[i + 1]) * u(i) - a_plus * u(i + 1));
    }
    r[u_index(0)] = d.u_inlet - u(0);
    r[p_index(0)] = -p(0) + 2.0 * p(1) - p(2);
    r[u_index(n)] = -u(n) + 2.0 * u(n - 1) - u(n - 2);
    // 2 (c^2 - (s - d)^2) = p0_N + 2 d (2 s - d): the same value without the cancellation of
    // c^2 - (s - d)^2, which loses all digits for a stiff wall (c^2 ~ 1e12).
    let (s_out, d_out) = d.outlet_terms(u(n));
    r[p_index(n)] = -p(n) + d.p0[n] + 2.0 * d_out * (2.0 * s_out - d_out);
}

/// Calls `put(row, col, dR_row/dx_col)` for every structural entry of the Jacobian, always in the
/// same order and with the same (row, col) sequence (entries may be numerically zero), so that a
/// sparsity pattern built from one call fits every later one.
pub fn jacobian(d: &StepData, x: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
    let n = d.cells();
    let u = |i: usize| x[u_index(i)];
    let a = d.a;
    let s = d.dx / d.dt;
    for i in 1..n {
        let a_minus = a[i - 1] + a[i];
        let a_plus = a[i] + a[i + 1];
        let m = u_index(i);
        put(m, u_index(i - 1), 0.25 * a_minus * (u(i) + 2.0 * u(i - 1)));
        put(m, u_index(i), -a[i] * s - 0.25 * a_plus * (u(i + 1) + 2.0 * u(i)) + 0.25 * a_minus * u(i - 1));
        put(m, u_index(i + 1), -0.25 * a_plus * u(i));
        put(m, p_index(i - 1), 0.25 * a_minus);
        put(m, p_index(i), 0.25 * (a[i + 1] - a[i - 1]));
        put(m, p_index(i + 1), -0.25 * a_plus);
        let c = p_index(i);
        put(c, u_index(i - 1), 0.25 * a_minus);
        put(c, u_index(i), 0.25 * (a[i - 1] - a[i + 1]));
        put(c, u_index(i + 1), -0.25 * a_plus);
    }
    put(u_index(0), u_index(0), -1.0);
    put(p_index(0), p_index(0), -1.0);
    put(p_index(0), p_index(1), 2.0);
    put(p_index(0), p_index(2), -1.0);
    put(u_index(n), u_index(n), -1.0);
    put(u_index(n), u_index(n - 1), 2.0);
    put(u_index(n), u_index(n - 2), -1.0);
    put(p_index(n), p_index(n), -1.0);
    let (s_out, d_out) = d.outlet_terms(u(n));
    put(p_index(n), u_index(n), s_out - d_out);
}
