#!/usr/bin/env bash
# The filter's spread over seeds on a simulated mission with exact ground
# truth: one seed's loop-closure figure can be luck (on the drift loop seed 1
# gave 0.15 m where seed 5 gave 2.4 m with the same code), so options are
# compared over several. Prints one line per seed (with the absolute
# trajectory error against the truth, as bench/ate.py) and the median, mean
# and worst loop-pair error and ATE RMSE.
# Usage: bench/slam_seeds.sh [OUT=/tmp/canary-slam-seeds] [SCENARIO=drift]
#                            [SEEDS=7] [extra canary-slam args...]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-slam-seeds}
scenario=${2:-drift}
seeds=${3:-7}
shift $(($# < 3 ? $# : 3))
mkdir -p "$out"
sim="$out/sim-$scenario"
if [ ! -s "$sim.clf" ]; then
  build/bin/canary-sim --record "$sim.clf" --scenario "$scenario" --seed 1 >&2
fi
for seed in $(seq 1 "$seeds"); do
  echo "== $scenario seed $seed" >&2
  build/bin/canary-slam "$sim.clf" --out "$out/$scenario-$seed" --seed "$seed" \
    --quiet --relations "$sim.local.relations" \
    --relations "$sim.loops.relations" "$@" >/dev/null
done
python3 - "$out" "$scenario" "$seeds" <<'PY'
import json, math, statistics, sys
out, scenario, seeds = sys.argv[1], sys.argv[2], int(sys.argv[3])
def poses(path):
    return {round(float(f[0]) * 1e6): (float(f[1]), float(f[2]))
            for f in (l.split() for l in open(path)) if len(f) >= 4}
truth = poses(f"{out}/sim-{scenario}.truth.txt")
loops, local, ates = [], [], []
for seed in range(1, seeds + 1):
    s = json.load(open(f"{out}/{scenario}-{seed}/summary.json"))
    r = s["relations"]
    lp = r[f"sim-{scenario}.loops.relations"]["translation_m"]["mean"]
    lc = r[f"sim-{scenario}.local.relations"]["translation_m"]["mean"]
    ours = poses(f"{out}/{scenario}-{seed}/trajectory.txt")
    e = [math.hypot(x - truth[t][0], y - truth[t][1])
         for t, (x, y) in ours.items() if t in truth]
    ate = math.sqrt(sum(v * v for v in e) / len(e))
    loops.append(lp)
    local.append(lc)
    ates.append(ate)
    print(f"seed {seed}: local {lc:.3f} m, loops {lp:.3f} m, "
          f"ATE rmse {ate:.3f} m (max {max(e):.3f} m)")
print(f"{scenario}, {seeds} seeds: loop pairs median {statistics.median(loops):.3f} m, "
      f"mean {statistics.mean(loops):.3f} m, worst {max(loops):.3f} m; "
      f"local pairs median {statistics.median(local):.3f} m; "
      f"ATE rmse median {statistics.median(ates):.3f} m, worst {max(ates):.3f} m")
PY
