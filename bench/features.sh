#!/usr/bin/env bash
# Local features: Canary's SURF and U-SURF against OpenCV 4.6's SIFT, ORB and
# AKAZE on the Oxford affine sequences (graf: viewpoint, boat: zoom and
# rotation), image 1 against 2..6 with the given homographies
# (mapping/evaluation/feature_repeatability.h), every detector keeping its
# 2000 strongest points per image so that density does not decide; then
# the time per image on one thread (median and minimum of RUNS, after one
# warm-up run) at each detector's defaults.
# Usage: bench/features.sh [eval|time|all] [RUNS=30]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
what=${1:-all}
runs=${2:-30}
data=../shared/datasets/vision
bin=build/bin/canary-features
if [[ $what == eval || $what == all ]]; then
  for seq in graf boat; do
    echo "### $seq (native size, 2000 strongest points per detector)"
    "$bin" evaluate "$data/oxford/$seq" --max 2000
    echo
  done
fi
if [[ $what == time || $what == all ]]; then
  echo "### time per image, one thread, defaults"
  "$bin" time "$data/oxford/graf/img1.ppm" --size 640x480 --runs "$runs"
  "$bin" time "$data/oxford/boat/img1.pgm" --size 640x480 --runs "$runs" \
    | tail -n +3
  "$bin" time "$data/euroc_v1_01/lcd_pairs/left_img_0.png" --size native \
    --runs "$runs" | tail -n +3
fi
