#!/usr/bin/env bash
# Kernel DM+V on voxels (canary-gasmap --3d) on a synthetic hall with known
# truth: methane from a floor feeder at (8, 4) pooling under a 4 m roof,
# densest at 3.5 m, read at random places and heights 0.3-3.9 m as a UAV
# would (value 0.05 + 2 exp(-d^2 / 4) exp(-(3.5 - z)^2) %vol, noise 0.02).
# One row per reading count, as in docs/BENCHMARKS.md.
# Usage: bench/gasmap3d.sh [OUT=/tmp/canary-gasmap3d-bench]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-gasmap3d-bench}
mkdir -p "$out"
for n in 1000 4000 16000; do
  awk -v n="$n" 'BEGIN {
    srand(1);
    print "# x y z value (%vol)";
    for (i = 0; i < n; i++) {
      x = 12 * rand(); y = 12 * rand(); z = 0.3 + 3.6 * rand();
      # Box-Muller noise.
      u = rand(); if (u < 1e-12) u = 1e-12;
      noise = 0.02 * sqrt(-2 * log(u)) * cos(6.283185307 * rand());
      d2 = (x - 8) ^ 2 + (y - 4) ^ 2;
      v = 0.05 + 2 * exp(-d2 / 4) * exp(-(3.5 - z) ^ 2) + noise;
      if (v < 0) v = 0;
      printf "%.3f %.3f %.3f %.4f\n", x, y, z, v;
    }
  }' >"$out/pool-$n.txt"
  echo "== $n readings" >&2
  build/bin/canary-gasmap "$out/pool-$n.txt" --columns xyzv --3d \
    --sigma-z 0.5 --sigmas 0.5,1,2 --truth 8,4,3.5 --unit %vol \
    --out "$out/pool-$n" --quiet
  jq -r --arg n "$n" '"| \($n) | \(.kernel_width_m) m | \(.nlpd.blocks.nlpd_normalised | . * 100 | round / 100) | (\(.suspected_sources[0].x_m), \(.suspected_sources[0].y_m), \(.suspected_sources[0].z_m)) | \(.suspected_sources[0].distance_to_nearest_true_source_m | . * 100 | round / 100) m | \(.voxels | join(" × ")) | \(.wall_time_s | . * 10 | round / 10) s |"' \
    "$out/pool-$n/summary.json"
done
