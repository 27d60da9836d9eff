#!/usr/bin/env bash
# SLAM on every real log in ../shared/datasets/slam and on simulated logs with
# ground truth; one row per run, as in docs/BENCHMARKS.md. Each run's map,
# trajectory and summary stay in OUT/<name>/ (map.png is the map to look at).
# Usage: bench/slam.sh [OUT=/tmp/canary-slam-bench] [PARTICLES=30] [extra canary-slam args...]
# (KILLIAN_PARTICLES=80 for MIT Killian.)
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-slam-bench}
particles=${2:-30}
shift $(($# < 2 ? $# : 2))
data=../shared/datasets/slam
mkdir -p "$out"

# name log real-duration-s [scoring args...]. The rebuilt Radish logs carry
# scan indices for timestamps: their durations are the published ones (Hess
# et al. 2016, Table V); their reference trajectories (corrected_ref, a
# GMapping-like result, not ground truth) key on the same indices.
run() {
  local name=$1 log=$2 duration=$3
  shift 3
  echo "== $name" >&2
  build/bin/canary-slam "$log" --out "$out/$name" --particles "$particles" \
    --log-duration "$duration" --quiet "$@" "${extra[@]}" >/dev/null
}
extra=("$@")

run intel "$data/intel/intel.x1smsm.clf" 2691 --ground-truth "$data/intel/intel.corrected_ref.txt"
run aces "$data/aces/aces.x1smsm.clf" 1366 --ground-truth "$data/aces/aces.corrected_ref.txt"
run fr079 "$data/fr079/fr079.x1smsm.clf" 1061 --ground-truth "$data/fr079/fr079.corrected_ref.txt"
# Killian's loops run 300 m and more before they close; 30 particles do not
# keep enough headings to close them, 80 do (docs/BENCHMARKS.md).
run mit-killian "$data/mit-killian/mit-killian.x1smsm.clf" 7678 \
  --particles "${KILLIAN_PARTICLES:-80}"
# Real timestamps; its reference keys on scan indices, so it is scored
# through the proxy relations (built from the same reference, IPC stamps).
run mit-csail "$data/mit-csail/mit-csail.flaser.clf" 424 \
  --relations "$data/mit-csail/proxy/mit-csail.pseudo_consecutive.relations" \
  --relations "$data/mit-csail/proxy/mit-csail.pseudo_k10.relations"

# Simulated missions with exact ground truth.
for scenario in mine drift; do
  sim="$out/sim-$scenario"
  if [ ! -s "$sim.clf" ]; then
    build/bin/canary-sim --record "$sim.clf" --scenario "$scenario" --seed 1 >&2
  fi
  dur=$(tail -1 "$sim.truth.txt" | awk '{print $1}')
  run "sim-$scenario" "$sim.clf" "$dur" --relations "$sim.local.relations" \
    --relations "$sim.loops.relations"
done

python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
print("| log | particles | scans → processed | wall s | × real time | peak RSS MB | relations: translation m (mean ± std) / rotation ° |")
print("|---|---|---|---|---|---|---|")
for name in ["intel", "aces", "fr079", "mit-killian", "mit-csail", "sim-mine", "sim-drift"]:
    p = os.path.join(out, name, "summary.json")
    if not os.path.exists(p):
        continue
    s = json.load(open(p))
    rel = []
    for key, r in (s.get("relations") or {}).items():
        t, a = r["translation_m"], r["rotation_deg"]
        rel.append(f"{key} ({r['relations']}, {r['unmatched']} unmatched): "
                   f"{t['mean']:.3f} ± {t['std']:.3f} / {a['mean']:.2f} ± {a['std']:.2f}")
    rtf = s["real_time_factor"]
    print(f"| {name} | {s['particles']} | {s['laser_scans']} → {s['processed_scans']} | {s['wall_time_s']:.1f} | "
          f"{rtf:.1f} | {s['peak_rss_mb']:.0f} | {'; '.join(rel) or '-'} |")
PY
