#!/usr/bin/env bash
# The demonstrator's benchmark (issue 14): the quarter model at its default resolution
# (demonstrator.toml: preform 8 mm quads x 4 layers, core.msh tet10 at 6 mm, 0.02 s windows),
# one coupled run with the CPU time of the coupler and its participants (GNU time counts the
# children the coupler waits for), then the summary's wall time, iterations and time shares.
#   bash cases/sandwich-3d/bench.sh [OUT_DIR]     (from the workspace root, after a release build)
set -euo pipefail
out=${1:-runs/demonstrator-bench}
rm -rf "$out"
/usr/bin/time -v ./target/release/coupler run cases/sandwich-3d/demonstrator.toml --out "$out" 2> "$out.time" || { cat "$out.time"; exit 1; }
grep -E "User time|System time|Elapsed|Maximum resident" "$out.time"
python3 - "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t = s["timings"]
parts = dict(zip(["core", "flow"], t["participant_compute_s"]))  # the scene's order: core first
coupler = t["mapping_s"] + t["acceleration_s"] + t["convergence_s"]
wall = s["wall_time_s"]
print(f"wall {wall:.1f} s, windows {s['windows']}, mean iterations {s['mean_iterations']:.3f} (max {s['max_iterations']})")
for name, v in [*parts.items(), ("coupler (mapping + acceleration + convergence)", coupler), ("exchange", t["exchange_s"])]:
    print(f"  {name}: {v:.2f} s ({100 * v / wall:.1f} % of wall)")
for k in ["fill_time_s", "vents_0_fill_time_s", "max_pressure_pa", "core_max_interface_displacement_m", "mass_balance_relative_error"]:
    print(f"  {k}: {s.get(k)}")
PY
