#!/usr/bin/env bash
# End-to-end ingest: the real station and simulator on loopback. N robots at
# SPEED times real time for DURATION simulated seconds; reports how many robot
# messages per second the station accepted and whether it kept up.
# Usage: bench/station_ingest.sh [ROBOTS=8] [SPEED=20] [DURATION=60]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
robots=${1:-8} speed=${2:-20} duration=${3:-60}
dir=$(mktemp -d)
trap 'kill $station 2>/dev/null || true; rm -rf "$dir"' EXIT
build/bin/canary-station --listen 127.0.0.1:0 --port-file "$dir/port" --db "$dir/c.db" 2>"$dir/station.log" &
station=$!
for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
port=$(cat "$dir/port")
ids=$(seq -s, -f "ugv%g" 1 "$robots")
mkdir -p "$dir/tokens"
for id in ${ids//,/ }; do
  build/bin/canary-station robots add "$id" --kind ugv --db "$dir/c.db" >"$dir/tokens/$id.token" 2>/dev/null
done
printf 'ingest viewer password\n' | build/bin/canary-station users add ingest --role viewer --db "$dir/c.db" 2>/dev/null
curl -s -c "$dir/jar" -H 'Content-Type: application/json' \
  -d '{"name":"ingest","password":"ingest viewer password"}' "http://127.0.0.1:$port/api/login" >/dev/null
start=$(date +%s.%N)
build/bin/canary-sim --station "ws://127.0.0.1:$port" --robots "$ids" --token-dir "$dir/tokens" --speed "$speed" \
  --duration "$duration" --seed 1 2>"$dir/sim.log"
end=$(date +%s.%N)
health=$(curl -s -b "$dir/jar" "http://127.0.0.1:$port/api/health")
cpu=$(awk -v hz="$(getconf CLK_TCK)" '{print ($14 + $15) / hz}' "/proc/$station/stat")
python3 - "$health" "$start" "$end" "$robots" "$speed" "$duration" "$cpu" <<'PY'
import json, sys
h = json.loads(sys.argv[1]); start, end = float(sys.argv[2]), float(sys.argv[3])
robots, speed, duration, cpu = int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]), float(sys.argv[7])
wall = end - start
print(f"robots={robots} speed=x{speed:g} sim={duration:g}s wall={wall:.1f}s "
      f"accepted={h['messages_accepted']} rejected={h['messages_rejected']} "
      f"rate={h['messages_accepted']/wall:.0f} msg/s scans={h['scans_inserted']} shed={h['scans_shed']} "
      f"station_cpu={cpu:.1f}s ({100*cpu/wall:.0f}% of one core) alarms={h['alarms_total']}")
PY
