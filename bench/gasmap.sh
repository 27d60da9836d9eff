#!/usr/bin/env bash
# Kernel DM+V gas maps (canary-gasmap) on the real Spot CO2 readings and on
# the simulated missions' gas readings, whose true sources are known; one
# row per run, as in docs/BENCHMARKS.md. Each run's maps and summary stay in
# OUT/<name>/ (source_mean.png shows the suspected sources).
# Usage: bench/gasmap.sh [OUT=/tmp/canary-gasmap-bench] [SEEDS=5] [extra canary-gasmap args...]
# WALLS=1 gives the simulated runs the scenario's true walls (--walls).
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-gasmap-bench}
seeds=${2:-5}
shift $(($# < 2 ? $# : 2))
extra=("$@")
mkdir -p "$out"
spot=../shared/datasets/gas/spot2_urban_beta2_co2

run() {
  local name=$1
  shift
  echo "== $name" >&2
  build/bin/canary-gasmap "$@" --out "$out/$name" --quiet "${extra[@]}"
}

run spot-co2 "$spot/gas_data_spot2_urban_beta2.txt" --unit ppm \
  --truth-json "$spot/gt_beta2.json" --truth-type gas
for scenario in mine drift; do
  for seed in $(seq 1 "$seeds"); do
    rec="$out/rec-$scenario-$seed"
    mkdir -p "$rec"
    build/bin/canary-sim --record "$rec/$scenario.clf" --scenario "$scenario" \
      --seed "$seed" >/dev/null 2>&1
    for gas in CH4 H2S; do
      [ -f "$rec/$scenario.$gas.gas.txt" ] || continue
      grep -q "\"type\": \"$gas\"" "$rec/$scenario.gas_sources.json" || continue
      unit=$([ "$gas" = CH4 ] && echo %vol || echo ppm)
      walls=()
      [ "${WALLS:-0}" = 1 ] && walls=(--walls "$rec/$scenario.walls.yaml")
      run "$scenario-$gas-$seed" "$rec/$scenario.$gas.gas.txt" --columns xyvt \
        --unit "$unit" --truth-json "$rec/$scenario.gas_sources.json" --truth-type "$gas" \
        "${walls[@]}"
    done
  done
done

python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
print("| run | readings | sigma (CV) | NLPD blocks | NLPD 5%/95% | NLPD first 80/last 20 | "
      "suspected source, mean: distance to the true one | variance: distance | wall |")
print("|---|---|---|---|---|---|---|---|---|")
def dist(spots):
    return " / ".join("%.2f m" % s["distance_to_nearest_true_source_m"] for s in spots) or "none"
for name in sorted(os.listdir(out)):
    p = os.path.join(out, name, "summary.json")
    if not os.path.exists(p):
        continue
    s = json.load(open(p))
    n = s["nlpd"]
    def f(k):
        if k not in n: return "-"
        v = n[k]
        return "%.3f" % v["nlpd_normalised"] + (" ± %.2f" % v["std"] if v.get("std") else "")
    print("| %s | %d | %.3g m | %s | %s | %s | %s | %s | %.1f s |" % (
        name, s["readings"], s["kernel_width_m"], f("blocks"), f("random_5_95"),
        f("first_80_last_20"), dist(s["suspected_sources_mean"]),
        dist(s["suspected_sources_variance"]), s["wall_time_s"]))
PY
