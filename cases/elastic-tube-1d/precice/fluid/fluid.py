"""Elastic tube (DESIGN.md 6), the fluid: quasi-1D incompressible flow in a compliant tube,
implicit Euler, Newton on the cell equations. Written against the preCICE v3 Python API.

    python3 fluid.py [../precice-config.xml] [--time-step DT] [--young-modulus E]

It writes pressure and reads cross-section on its mesh of N + 1 nodes on the x axis; a time
step below the window subcycles (the cross-section is read at the end of each step).
"""
import argparse
import math
import os
import time

# a 202 x 202 solve gains nothing from BLAS threads, and on a busy machine their spinning
# made a step take a second (measured: 148 s for 100 steps with the default threads)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import precice

LENGTH, CELLS = 10.0, 100
NEWTON_TOLERANCE, NEWTON_MAX = 1e-10, 100


def inlet_velocity(t):
    return 10.0 + 3.0 * math.sin(10.0 * math.pi * t)


def residual(x, u0, p0, a0, a, dx, dt, u_in, c2):
    """R(x) with x = [u_0, p_0, u_1, p_1, ...] (DESIGN.md 6)."""
    u, p = x[0::2], x[1::2]
    n = len(a) - 1
    s = dx / dt
    r = np.empty_like(x)
    i = np.arange(1, n)
    a_minus = a[i - 1] + a[i]
    a_plus = a[i] + a[i + 1]
    r[2 * i] = ((u0[i] * a0[i] - u[i] * a[i]) * s
                - 0.25 * a_plus * (u[i] * u[i + 1] + u[i] * u[i])
                + 0.25 * a_minus * (u[i - 1] * u[i] + u[i - 1] * u[i - 1])
                + 0.25 * (a_minus * p[i - 1] + (a[i + 1] - a[i - 1]) * p[i] - a_plus * p[i + 1]))
    r[2 * i + 1] = (a0[i] - a[i]) * s + 0.25 * (a_minus * u[i - 1] + (a[i - 1] - a[i + 1]) * u[i] - a_plus * u[i + 1])
    r[0] = u_in - u[0]
    r[1] = -p[0] + 2.0 * p[1] - p[2]
    r[2 * n] = -u[n] + 2.0 * u[n - 1] - u[n - 2]
    s_out = math.sqrt(c2 - p0[n] / 2.0)
    d_out = (u[n] - u0[n]) / 4.0
    r[2 * n + 1] = -p[n] + p0[n] + 2.0 * d_out * (2.0 * s_out - d_out)
    return r


def jacobian(x, p0, a, dx, dt, u0, c2):
    u = x[0::2]
    n = len(a) - 1
    s = dx / dt
    J = np.zeros((2 * n + 2, 2 * n + 2))
    i = np.arange(1, n)
    a_minus = a[i - 1] + a[i]
    a_plus = a[i] + a[i + 1]
    m, c = 2 * i, 2 * i + 1
    J[m, 2 * (i - 1)] = 0.25 * a_minus * (u[i] + 2.0 * u[i - 1])
    J[m, 2 * i] = -a[i] * s - 0.25 * a_plus * (u[i + 1] + 2.0 * u[i]) + 0.25 * a_minus * u[i - 1]
    J[m, 2 * (i + 1)] = -0.25 * a_plus * u[i]
    J[m, 2 * (i - 1) + 1] = 0.25 * a_minus
    J[m, 2 * i + 1] = 0.25 * (a[i + 1] - a[i - 1])
    J[m, 2 * (i + 1) + 1] = -0.25 * a_plus
    J[c, 2 * (i - 1)] = 0.25 * a_minus
    J[c, 2 * i] = 0.25 * (a[i - 1] - a[i + 1])
    J[c, 2 * (i + 1)] = -0.25 * a_plus
    J[0, 0] = -1.0
    J[1, 1], J[1, 3], J[1, 5] = -1.0, 2.0, -1.0
    J[2 * n, 2 * n], J[2 * n, 2 * n - 2], J[2 * n, 2 * n - 4] = -1.0, 2.0, -1.0
    J[2 * n + 1, 2 * n + 1] = -1.0
    s_out = math.sqrt(c2 - p0[n] / 2.0)
    d_out = (u[n] - u0[n]) / 4.0
    J[2 * n + 1, 2 * n] = s_out - d_out
    return J


def step(u0, p0, a0, a, dt, t_end, c2):
    """One implicit-Euler step: Newton until |R| / |x| < tolerance (at least one update)."""
    dx = LENGTH / CELLS
    x = np.empty(2 * (CELLS + 1))
    x[0::2], x[1::2] = u0, p0
    u_in = inlet_velocity(t_end)
    for k in range(NEWTON_MAX + 1):
        r = residual(x, u0, p0, a0, a, dx, dt, u_in, c2)
        rel = np.linalg.norm(r) / max(np.linalg.norm(x), 1e-300)
        if not math.isfinite(rel):
            raise RuntimeError(f"Newton produced a non-finite value in iteration {k}")
        if k > 0 and rel < NEWTON_TOLERANCE:
            return x[0::2].copy(), x[1::2].copy(), k
        if k == NEWTON_MAX:
            raise RuntimeError(f"Newton did not converge in {k} iterations (relative residual {rel:e})")
        x += np.linalg.solve(jacobian(x, p0, a, dx, dt, u0, c2), -r)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("config", nargs="?", default="../precice-config.xml")
    parser.add_argument("--time-step", type=float, default=None, help="fluid step, s (default: the window)")
    parser.add_argument("--young-modulus", type=float, default=10000.0)
    parser.add_argument("--series", default=None, metavar="CSV", help="write t and the inlet pressure of every window")
    parser.add_argument("--alone", type=float, default=None, metavar="WINDOW",
                        help="no coupling: advance with the rest cross-section and this window (cost alone)")
    args, _ = parser.parse_known_args()
    r0 = 1.0 / math.sqrt(math.pi)
    c2 = args.young_modulus / (2.0 * r0)
    u = np.full(CELLS + 1, inlet_velocity(0.0))
    p = np.zeros(CELLS + 1)
    a = np.full(CELLS + 1, math.pi * r0 * r0)
    if args.alone is not None:
        return alone(args.alone, u, p, a, c2)

    participant = precice.Participant("fluid", args.config, 0, 1)
    mesh = "fluid-nodes"
    positions = np.column_stack([np.linspace(0.0, LENGTH, CELLS + 1), np.zeros(CELLS + 1)])
    ids = participant.set_mesh_vertices(mesh, positions)
    participant.set_mesh_edges(mesh, np.column_stack([ids[:-1], ids[1:]]))
    participant.initialize()
    t = 0.0
    saved = None
    newton = steps = 0
    series = []
    while participant.is_coupling_ongoing():
        if participant.requires_writing_checkpoint():
            saved = (u.copy(), p.copy(), a.copy(), t, steps)
        if participant.requires_reading_checkpoint():
            u, p, a, t, steps = (v.copy() if isinstance(v, np.ndarray) else v for v in saved)
        dt = participant.get_max_time_step_size()
        if args.time_step is not None:
            dt = min(dt, args.time_step)
        a_new = participant.read_data(mesh, "cross-section", ids, dt)
        u, p, k = step(u, p, a, a_new, dt, t + dt, c2)
        newton += k
        a = a_new
        participant.write_data(mesh, "pressure", ids, p)
        participant.advance(dt)
        t += dt
        steps += 1
        if participant.is_time_window_complete():
            series.append((t, p[0]))
    participant.finalize()
    if args.series:
        with open(args.series, "w") as f:
            f.write("time_s,inlet_pressure_pa\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in series))
    print(f"fluid: t = {t:.6f} s, {steps} steps, {newton} Newton iterations, inlet pressure {p[0]:.6e}")


def alone(window, u, p, a, c2):
    """The same steps without the coupler: the fluid's own cost per advance, for the benchmark."""
    steps = int(round(1.0 / window))
    started = time.perf_counter()
    for n in range(steps):
        u, p, _ = step(u, p, a, a, window, (n + 1) * window, c2)
    seconds = time.perf_counter() - started
    print(f"fluid alone: {steps} steps in {seconds:.4f} s, {1e6 * seconds / steps:.1f} us per step")


if __name__ == "__main__":
    main()
