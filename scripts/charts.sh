#!/usr/bin/env bash
# Sets up everything, builds the demos, and regenerates every CSV and chart in docs/ (the
# demos' full runs; docs/charts/ for the headless demos). Prints each demo's summary and
# its wall time, and the total.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The library defaults (OpenMP off: the figures are single-threaded).
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DBULLET_EXT_DEMOS=ON -DBULLET_EXT_OPENMP=OFF >/dev/null
demos=(demo_contact_stiffness demo_tessellation demo_closed_path_2d demo_closed_path_3d demo_normal_sweep
       demo_corner_impact demo_bounce demo_stack demo_pile demo_benchmark_scenes demo_pareto demo_stability)
cmake --build build -j2 --target "${demos[@]}"

out=docs/charts
mkdir -p "$out"
start=$(date +%s)
# run NAME DIR ARGS...: runs build/demos/DIR/NAME ARGS, timed.
run() {
  local name=$1 dir=$2
  shift 2
  local t0=$(date +%s)
  echo "== $name $*"
  "./build/demos/$dir/$name" "$@"
  echo "== $name: $(( $(date +%s) - t0 )) s"
}
run demo_contact_stiffness demo_contact_stiffness --out docs/contact_stiffness.csv --png docs/contact_stiffness.png
run demo_tessellation demo_tessellation --out docs/tessellation_convergence.csv \
    --png docs/tessellation_convergence.png --orientations 48 --repeats 10 --study
run demo_closed_path_2d demo_closed_path --out-dir "$out"
run demo_closed_path_3d demo_closed_path --out-dir "$out"
for d in demo_normal_sweep demo_corner_impact demo_bounce demo_stack demo_pile demo_benchmark_scenes \
         demo_pareto demo_stability; do
  run "$d" "$d" --out-dir "$out"
done
echo "charts: all demos in $(( $(date +%s) - start )) s"
