"""Misuses of the preCICE API that must raise the errors preCICE users know.

    python3 misuse.py CONFIG CASE

Cases that need no coupler: write-before-initialize, unknown-data, vertex-out-of-range,
unknown-participant. Case advance-past-end plays the solid of a coupled run to its end, then
calls advance once more. Prints `raised: <message>` and exits 0 when the call raised, exits 1
when it did not.
"""
import sys

import numpy as np
import precice


def expect_error(call):
    try:
        call()
    except RuntimeError as e:
        print(f"raised: {e}")
        return True
    print("no error")
    return False


def main():
    config, case = sys.argv[1], sys.argv[2]
    if case == "unknown-participant":
        ok = expect_error(lambda: precice.Participant("Fluid", config, 0, 1))
        sys.exit(0 if ok else 1)
    name = "fluid" if case == "write-before-initialize" else "solid"
    participant = precice.Participant(name, config, 0, 1)
    mesh = f"{name}-nodes"
    ids = participant.set_mesh_vertices(mesh, np.column_stack([np.linspace(0, 10, 101), np.zeros(101)]))
    if case == "write-before-initialize":
        # the fluid's pressure is not initialized data: it may only be written after initialize
        ok = expect_error(lambda: participant.write_data(mesh, "pressure", ids, np.zeros(101)))
    elif case == "unknown-data":
        ok = expect_error(lambda: participant.read_data(mesh, "velocity", ids, 0.01))
    elif case == "vertex-out-of-range":
        ok = expect_error(lambda: participant.write_data(mesh, "cross-section", [0, 101], [1.0, 1.0]))
    elif case == "advance-past-end":
        participant.write_data(mesh, "cross-section", ids, np.ones(101))
        participant.initialize()
        while participant.is_coupling_ongoing():
            dt = participant.get_max_time_step_size()
            p = participant.read_data(mesh, "pressure", ids, dt)
            participant.write_data(mesh, "cross-section", ids, np.ones(101) + 0.0 * p)
            participant.advance(dt)
        ok = expect_error(lambda: participant.advance(0.01))
        participant.finalize()
    else:
        raise SystemExit(f"unknown case {case}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
