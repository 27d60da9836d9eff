#!/usr/bin/env bash
# Gas sensor calibration against the truth: for ROBOTS simulated robots and
# SEEDS seeds, every cell's rig session (canary-sim --calibration-rig) is
# fitted with canary-calibrate (Nernst for CH4, linear for the amperometric
# H2S, O2 and CO cells) and the fit compared with the cell's true transfer:
# sensitivity (or Nernst slope) and zero (or E0) errors, the fit's RMS
# residual, and t90 from the recorded step against the true tau ln 10.
# Prints a table per gas (median and worst over the cells).
# Usage: bench/calibration.sh [ROBOTS=4] [SEEDS=3]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
robots_n=${1:-4}
seeds=${2:-3}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
bin=build/bin
robots=$(seq -s, -f "ugv%g" 1 "$robots_n")
for seed in $(seq 1 "$seeds"); do
  mkdir -p "$dir/$seed"
  $bin/canary-sim --calibration-rig "$dir/$seed" --robots "$robots" --seed "$seed" >/dev/null
  for f in "$dir/$seed"/*.rig.csv; do
    base=${f%.rig.csv}
    gas=${base##*gas-}
    case $gas in
      CH4) model=(--model nernst --signal-unit mV --unit %vol) ;;
      O2) model=(--model linear --signal-unit uA --unit %vol) ;;
      *) model=(--model linear --signal-unit uA --unit ppm) ;;
    esac
    $bin/canary-calibrate fit --csv "$f" "${model[@]}" --step-csv "$base.step.csv" \
      --step-time 90 --json "$base.fit.json" >/dev/null
  done
done
python3 - "$dir" <<'PY'
import glob, json, statistics, sys
rows = {}
for fit_path in sorted(glob.glob(sys.argv[1] + '/*/*.fit.json')):
    base = fit_path[:-len('.fit.json')]
    gas = base.split('gas-')[-1]
    fit = json.load(open(fit_path))
    truth = json.load(open(base + '.truth.json'))
    m = fit['model']
    if truth['kind'] == 'nernst':
        # Both slopes at the truth's reference temperature (the slope goes
        # with the absolute temperature).
        slope = m['slope_mv_per_decade'] * (truth['reference_temperature_c'] + 273.15) / (
            m['reference_temperature_c'] + 273.15)
        span = abs(slope - truth['slope_mv_per_decade'])
        span_rel = 100 * span / truth['slope_mv_per_decade']
        zero = abs(m['e0_mv'] - truth['e0_mv'])
    else:
        span_rel = 100 * abs(m['sensitivity'] - truth['sensitivity']) / truth['sensitivity']
        zero = abs(m['zero_signal'] - truth['zero_signal'])
    r = rows.setdefault(gas, {'span': [], 'zero': [], 'rms': [], 't90': [], 'unit': m['unit'],
                              'signal_unit': m['signal_unit'], 'kind': truth['kind'],
                              'true_t90': truth['t90_s']})
    r['span'].append(span_rel)
    r['zero'].append(zero)
    r['rms'].append(fit['rms_residual'])
    r['t90'].append(fit['t90_s'] - truth['t90_s'])
print('| gas | model | cells | span error % (median / worst) | zero error (median / worst) | fit RMS (median) | t90 true | t90 error s (median / worst) |')
print('|---|---|---|---|---|---|---|---|')
for gas, r in sorted(rows.items()):
    med = statistics.median
    worst = lambda v: max(v, key=abs)
    print(f"| {gas} | {r['kind']} | {len(r['span'])} | {med(r['span']):.2f} / {max(r['span']):.2f} "
          f"| {med(r['zero']):.3f} / {max(r['zero']):.3f} {r['signal_unit'] if r['kind'] != 'nernst' else 'mV (E0)'} "
          f"| {med(r['rms']):.3g} {r['unit']} | {r['true_t90']:.1f} s "
          f"| {med(r['t90']):+.2f} / {worst(r['t90']):+.2f} |")
PY
