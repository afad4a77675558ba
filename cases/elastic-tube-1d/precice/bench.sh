#!/usr/bin/env bash
# The Python tube under the coupler against the Python fluid's own cost, and the coupler's
# share per coupling iteration (issue 15). Run from the workspace root after .ci/run's setup:
#   bash cases/elastic-tube-1d/precice/bench.sh [runs]
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
python="${RTM_COSIM_PYTHON:-$root/.venv-precice/bin/python}"
coupler="$root/target/release/coupler"
runs="${1:-2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp -r "$root/cases/elastic-tube-1d/precice/." "$work/"
for i in $(seq "$runs"); do
  (cd "$work/fluid" && "$python" fluid.py --alone 0.01)
  rm -rf "$work/run"
  (cd "$work" && "$coupler" run precice-config.xml --out run 2>/dev/null) &
  (cd "$work/fluid" && "$python" fluid.py >/dev/null) &
  (cd "$work/solid" && "$python" solid.py >/dev/null) &
  wait
  "$python" - "$work/run/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t, k = s["timings"], s["total_iterations"]
fluid, solid = t["participant_compute_s"]
coupler = t["mapping_s"] + t["acceleration_s"] + t["convergence_s"] + t["exchange_s"]
print(f"coupled: {s['windows']} windows, {k} iterations, {s['wall_time_s']:.3f} s wall; per iteration: "
      f"fluid {1e6 * fluid / k:.1f} us, solid {1e6 * solid / k:.1f} us, coupler {1e6 * coupler / k:.1f} us "
      f"(mapping {1e6 * t['mapping_s'] / k:.1f}, acceleration {1e6 * t['acceleration_s'] / k:.1f}, "
      f"convergence {1e6 * t['convergence_s'] / k:.1f}, exchange {1e6 * t['exchange_s'] / k:.1f})")
PY
done
