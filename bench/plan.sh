#!/usr/bin/env bash
# The ellipse-waypoint planner against grid A* on maps Canary's SLAM makes
# of the real logs and of two simulated sites (the mine and the tank farm,
# logs recorded by canary-sim): canary-slam maps each log (30 particles,
# seed 1), then
# canary-plan-bench plans PAIRS random start/goal pairs on the map both
# ways. One table row per map, as in docs/BENCHMARKS.md.
# Usage: bench/plan.sh [OUT=/tmp/canary-plan-bench] [PAIRS=300]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-plan-bench}
pairs=${2:-300}
data=../shared/datasets/slam
mkdir -p "$out"
echo "| map | waypoints | pairs with a grid path | ellipse success | ellipse time median / p95 | grid A* time median / p95 | length / grid A* median / p95 | min clearance | below radius |"
echo "|---|---|---|---|---|---|---|---|---|"
for name in intel aces fr079 mit-csail sim-mine sim-plant; do
  if [[ $name == sim-* ]]; then
    # A simulated site: the simulator drives its route once and writes the log.
    log=$out/$name/$name.clf
    if [ ! -f "$log" ]; then
      mkdir -p "$out/$name"
      build/bin/canary-sim --scenario "${name#sim-}" --seed 1 --record "$log" >/dev/null
    fi
  else
    log=$(ls "$data/$name"/*.clf | head -1)
  fi
  if [ ! -f "$out/$name/map.yaml" ]; then
    echo "== mapping $name" >&2
    build/bin/canary-slam "$log" --out "$out/$name" --particles 30 --seed 1 \
      --quiet >/dev/null
  fi
  build/bin/canary-plan-bench "$out/$name/map.yaml" "$pairs" 1 2>>"$out/plan.log"
done
