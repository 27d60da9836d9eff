#!/usr/bin/env bash
# GET /api/alarms/export over real HTTP on a million-alarm history: a real
# canary-station on loopback serving the database canary-alarm-history-bench
# fills (kept in OUT for later runs), each format timed with curl, with the
# size of the download and the station's peak memory (VmHWM) after it.
# Usage: bench/alarm_export.sh [OUT=/tmp/canary-export-bench] [N=1000000]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-export-bench}
n=${2:-1000000}
mkdir -p "$out"
db="$out/history-$n.db"
if [ ! -f "$db" ]; then
  echo "filling $db with $n alarms (about 80 s per million)..." >&2
  build/bin/canary-alarm-history-bench "$n" "$db" >"$out/fill-$n.txt"
fi
echo "bench password" | build/bin/canary-station users add bench --role viewer \
  --db "$db" >/dev/null 2>&1 || true
rm -f "$out/port"
build/bin/canary-station --listen 127.0.0.1:0 --port-file "$out/port" --db "$db" \
  >"$out/station.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true' EXIT
for _ in $(seq 200); do [ -s "$out/port" ] && break; sleep 0.1; done
port=$(cat "$out/port")
base="http://127.0.0.1:$port"
curl -sf -c "$out/cookies" -H 'Content-Type: application/json' -H "Origin: $base" \
  -d '{"name":"bench","password":"bench password"}' "$base/api/login" >/dev/null
echo "| query | alarms | download | wall time | station peak RSS after |"
echo "|---|---|---|---|---|"
for q in "format=csv" "format=geojson" "format=kml" "format=cap&gas=H2S" \
  "format=csv&gas=H2S&robot=ugv3"; do
  total=$(curl -sf -b "$out/cookies" "$base/api/alarms?limit=1&${q#*&}" |
    jq -r '.total' 2>/dev/null || echo "?")
  [ "$q" = "${q#*&}" ] && total=$(curl -sf -b "$out/cookies" "$base/api/alarms?limit=1" | jq -r '.total')
  read -r t bytes < <(curl -sf -b "$out/cookies" -o "$out/export.out" \
    -w '%{time_total} %{size_download}\n' "$base/api/alarms/export?$q")
  hwm=$(awk '/VmHWM/ {print $2 " " $3}' "/proc/$pid/status")
  printf '| `%s` | %s | %s MB | %s s | %s |\n' "$q" "$total" \
    "$(awk -v b="$bytes" 'BEGIN {printf "%.1f", b / 1e6}')" "$t" "$hwm"
done
