#!/usr/bin/env bash
# Load: N robots and M dashboards against one station on loopback. Starts
# the station, provisions the robots, logs a viewer in for the dashboards and
# runs canary-load (laser, odometry and gas at realistic rates plus one
# robot-side warning a second per robot; latency of each gas reading from
# Send() on the robot to its frame on every dashboard; every warning must
# reach every dashboard). Robots and dashboards connect from ADDRESSES
# loopback addresses (127.0.0.2 onwards). Reports the station's CPU, peak
# memory and its RSS every 5 s.
# Usage: bench/load.sh [ROBOTS=4] [DURATION=20] [LASER_HZ=20] [BEAMS=361] [ODOM_HZ=50] [GAS_HZ=5] [DASHBOARDS=1] [ADDRESSES=10]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
robots=${1:-4} duration=${2:-20} laser_hz=${3:-20} beams=${4:-361} odom_hz=${5:-50} gas_hz=${6:-5}
dashboards=${7:-1} addresses=${8:-10}
dir=$(mktemp -d)
trap 'kill $station 2>/dev/null || true; rm -rf "$dir"' EXIT
build/bin/canary-station --listen 127.0.0.1:0 --port-file "$dir/port" --db "$dir/c.db" 2>"$dir/station.log" &
station=$!
for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
port=$(cat "$dir/port")
mkdir -p "$dir/tokens"
for i in $(seq "$robots"); do
  build/bin/canary-station robots add "ugv$i" --kind ugv --db "$dir/c.db" >"$dir/tokens/ugv$i.token" 2>/dev/null
done
printf 'load viewer password\n' | build/bin/canary-station users add load --role viewer --db "$dir/c.db" 2>/dev/null
curl -s -c "$dir/jar" -H 'Content-Type: application/json' \
  -d '{"name":"load","password":"load viewer password"}' "http://127.0.0.1:$port/api/login" >/dev/null
cookie="canary_session=$(awk '$6 == "canary_session" {print $7}' "$dir/jar")"
# The station's resident memory every 5 s, to see whether it levels off.
( while kill -0 "$station" 2>/dev/null; do
    awk '/VmRSS/ {printf "%d ", $2 / 1024}' "/proc/$station/status" 2>/dev/null >>"$dir/rss"
    sleep 5
  done ) &
sampler=$!
build/bin/canary-load --station "ws://127.0.0.1:$port" --token-dir "$dir/tokens" --cookie "$cookie" \
  --robots "$robots" --duration "$duration" --laser-hz "$laser_hz" --beams "$beams" \
  --odom-hz "$odom_hz" --gas-hz "$gas_hz" --dashboards "$dashboards" --addresses "$addresses" 2>"$dir/bench.log" ||
  load_status=$?
# The station's side is read even when the load failed (that is when its
# counters say most).
cpu=$(awk -v hz="$(getconf CLK_TCK)" '{print ($14 + $15) / hz}' "/proc/$station/stat")
peak_kib=$(awk '/VmHWM/ {print $2}' "/proc/$station/status")
health=$(curl -s -b "$dir/jar" "http://127.0.0.1:$port/api/health")
python3 - "$health" "$cpu" "$duration" "$peak_kib" <<'PY'
import json, sys
h = json.loads(sys.argv[1]); cpu = float(sys.argv[2]); d = float(sys.argv[3]); peak = int(sys.argv[4])
print(f"  station: accepted {h['messages_accepted']} rejected {h['messages_rejected']} "
      f"scans {h['scans_inserted']} shed {h['scans_shed']} dashboard frames dropped {h['dropped_frames']} "
      f"cpu {cpu:.1f} s (~{100*cpu/d:.0f}% of one core over the run) peak RSS {peak/1024:.0f} MiB")
slam = h.get('slam') or {}
print(f"  refused by code {h.get('rejected_by_code', {})}; SLAM: submitted {slam.get('scans_submitted')} "
      f"skipped {slam.get('scans_skipped')} dropped {slam.get('scans_dropped')} updates {slam.get('updates')}; "
      f"upgrades refused {h.get('websocket_upgrades_refused')}; robot frames now {h.get('live_robot_hz')} Hz")
PY
kill "$sampler" 2>/dev/null || true
echo "  station RSS every 5 s (MiB): $(cat "$dir/rss" 2>/dev/null)"
exit "${load_status:-0}"
