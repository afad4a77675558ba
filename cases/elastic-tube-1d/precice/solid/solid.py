"""Elastic tube (DESIGN.md 6), the solid: independent rings, a = a0 ((p0 - 2 c^2)/(p - 2 c^2))^2
with c^2 = E / (2 r0). Written against the preCICE v3 Python API; it initializes the
cross-section (a = 1).

    python3 solid.py [../precice-config.xml] [--young-modulus E] [--fault KIND --fault-window K]

--fault makes it misbehave in window K (1-based), for the coupler's fault handling: `die`
(killed by SIGKILL), `hang` (sleeps), `exit` (leaves the time loop and exits 0 without finalize).
"""
import argparse
import math
import os
import signal
import time

import numpy as np
import precice

LENGTH, CELLS = 10.0, 100


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("config", nargs="?", default="../precice-config.xml")
    parser.add_argument("--young-modulus", type=float, default=10000.0)
    parser.add_argument("--fault", choices=["die", "hang", "exit"], default=None)
    parser.add_argument("--fault-window", type=int, default=3)
    args, _ = parser.parse_known_args()
    r0 = 1.0 / math.sqrt(math.pi)
    a0 = math.pi * r0 * r0
    c2 = args.young_modulus / (2.0 * r0)

    participant = precice.Participant("solid", args.config, 0, 1)
    mesh = "solid-nodes"
    positions = np.column_stack([np.linspace(0.0, LENGTH, CELLS + 1), np.zeros(CELLS + 1)])
    ids = participant.set_mesh_vertices(mesh, positions)
    a = np.full(CELLS + 1, a0)
    if participant.requires_initial_data():
        participant.write_data(mesh, "cross-section", ids, a)
    participant.initialize()
    window = 1
    while participant.is_coupling_ongoing():
        if window == args.fault_window and args.fault == "die":
            os.kill(os.getpid(), signal.SIGKILL)
        if window == args.fault_window and args.fault == "hang":
            time.sleep(3600)
        if window == args.fault_window and args.fault == "exit":
            print("solid: leaving the time loop early")
            return
        dt = participant.get_max_time_step_size()
        p = participant.read_data(mesh, "pressure", ids, dt)
        limit = 2.0 * c2
        if np.any(p >= limit):
            raise RuntimeError(f"pressure {p.max()} is not below 2 c^2 = {limit}")
        a = a0 * ((0.0 - limit) / (p - limit)) ** 2
        participant.write_data(mesh, "cross-section", ids, a)
        participant.advance(dt)
        if participant.is_time_window_complete():
            window += 1
    participant.finalize()
    print(f"solid: {window - 1} windows, max cross-section {a.max():.6f}")


if __name__ == "__main__":
    main()
