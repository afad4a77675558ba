#!/usr/bin/env bash
# The Python tube under the coupler against the Python fluid's own cost, and the coupler's
# share per coupling iteration (issue 15). Run from the workspace root after .ci/run's setup:
#   bash cases/elastic-tube-1d/precice/bench.sh [runs]
# RTM_COSIM_COUPLER=<binary> runs another coupler (e.g. a baseline build, to alternate with).
# The share is printed twice: the coupler process's CPU time (user + system, getrusage of the
# child) per iteration, which load does not inflate, and the wall-time split of the timing
# records (exchange = waiting beyond the participants' compute, which load does inflate).
# The last line gives the medians over all runs; the target (under 50 us per coupling
# iteration, issue 15) is judged on the median of the timing records' share on a quiet
# machine, and the CPU share (the difference of the median CPU times of the 2 s and 1 s runs
# over their extra iterations) is its load-independent check. Use 5 runs or more: one run's
# CPU difference varied from 49 to 88 us for the same binaries. The very last line is the
# machine's wake-up floor (a pipe ping-pong), which the exchange cannot go below.
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
python="${RTM_COSIM_PYTHON:-$root/.venv-precice/bin/python}"
coupler="${RTM_COSIM_COUPLER:-$root/target/release/coupler}"
runs="${1:-2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp -r "$root/cases/elastic-tube-1d/precice/." "$work/"
# One coupled run of the tube up to max-time $1 s; appends "iterations cpu_seconds" to $work/cpu.
coupled_run() {
  sed "s|<max-time value=\"[^\"]*\" />|<max-time value=\"$1\" />|" \
    "$root/cases/elastic-tube-1d/precice/precice-config.xml" > "$work/precice-config.xml"
  rm -rf "$work/run"
  # the coupler as the child of a Python process, whose RUSAGE_CHILDREN is then its CPU time
  (cd "$work" && "$python" - "$coupler" <<'PY' 2>/dev/null
import resource, subprocess, sys
subprocess.run([sys.argv[1], "run", "precice-config.xml", "--out", "run"], check=True, stdout=subprocess.DEVNULL)
r = resource.getrusage(resource.RUSAGE_CHILDREN)
open("coupler-cpu.txt", "w").write(f"{r.ru_utime + r.ru_stime}\n")
PY
  ) &
  (cd "$work/fluid" && "$python" fluid.py >/dev/null) &
  (cd "$work/solid" && "$python" solid.py >/dev/null) &
  wait
  "$python" - "$work/run/summary.json" "$work/coupler-cpu.txt" "$work/cpu" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
cpu = float(open(sys.argv[2]).read())
t, k = s["timings"], s["total_iterations"]
fluid, solid = t["participant_compute_s"]
coupler = t["mapping_s"] + t["acceleration_s"] + t["convergence_s"] + t["exchange_s"]
share = 1e6 * coupler / k
print(f"coupled: {s['windows']} windows, {k} iterations, {s['wall_time_s']:.3f} s wall; per iteration: "
      f"fluid {1e6 * fluid / k:.1f} us, solid {1e6 * solid / k:.1f} us, coupler {1e6 * coupler / k:.1f} us "
      f"(mapping {1e6 * t['mapping_s'] / k:.1f}, acceleration {1e6 * t['acceleration_s'] / k:.1f}, "
      f"convergence {1e6 * t['convergence_s'] / k:.1f}, exchange {1e6 * t['exchange_s'] / k:.1f}); "
      f"coupler CPU time {1e6 * cpu / k:.1f} us per iteration (start, outputs and plots included)")
open(sys.argv[3], "a").write(f"{k} {cpu}\n")
open(sys.argv[3] + "-all", "a").write(f"{k} {cpu} {share} {1e6 * t['acceleration_s'] / k} {1e6 * t['exchange_s'] / k}\n")
PY
}

rm -f "$work/cpu-all"
for i in $(seq "$runs"); do
  (cd "$work/fluid" && "$python" fluid.py --alone 0.01)
  rm -f "$work/cpu"
  coupled_run 1.0
  coupled_run 2.0
  # what a run's start, its outputs and its plots cost cancels in the difference of two lengths
  "$python" - "$work/cpu" <<'PY'
import sys
(k1, c1), (k2, c2) = [map(float, line.split()) for line in open(sys.argv[1])]
print(f"coupler's share: {1e6 * (c2 - c1) / (k2 - k1):.1f} us CPU per coupling iteration "
      f"(CPU time difference of the 2 s and 1 s runs over their {k2 - k1:.0f} extra iterations)")
PY
done
# medians over the runs: the records' share of every coupled run, the CPU of each length
"$python" - "$work/cpu-all" "$runs" <<'PY'
import statistics, sys
rows = [list(map(float, line.split())) for line in open(sys.argv[1])]
short, long = rows[0::2], rows[1::2]
med = lambda xs: statistics.median(xs)
k1, k2 = med([r[0] for r in short]), med([r[0] for r in long])
cpu = 1e6 * (med([r[1] for r in long]) - med([r[1] for r in short])) / (k2 - k1)
print(f"median of {sys.argv[2]} runs: coupler {med([r[2] for r in rows]):.1f} us per coupling iteration from the "
      f"timing records (acceleration {med([r[3] for r in rows]):.1f}, exchange {med([r[4] for r in rows]):.1f}; "
      f"the target's number), coupler's CPU share {cpu:.1f} us per coupling iteration")
PY
# What this machine's process wake-ups cost, the floor under the exchange: two processes pass a
# byte back and forth over pipes, the answering side working 1 ms first, as the fluid does
# (about 1.2 ms per iteration); an iteration of the tube has four such wake-ups. Measured
# 2026-12-25: 64 us per round trip beyond the work on the machine where the exchange was
# 127-152 us per iteration; compare machines by it.
"$python" - <<'PY'
import os, time
n, work = 2000, 1e-3
r1, w1 = os.pipe()
r2, w2 = os.pipe()
if os.fork() == 0:
    for _ in range(n):
        os.read(r1, 1)
        t = time.perf_counter()
        while time.perf_counter() - t < work:
            pass
        os.write(w2, b"x")
    os._exit(0)
t0 = time.perf_counter()
for _ in range(n):
    os.write(w1, b"x")
    os.read(r2, 1)
beyond = (time.perf_counter() - t0) / n - work
os.wait()
print(f"this machine's wake-up floor: {1e6 * beyond:.1f} us per pipe round trip beyond 1 ms of work (two wake-ups)")
PY
