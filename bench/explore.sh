#!/usr/bin/env bash
# Station-run exploration of the simulated mine: the station (SLAM, planner,
# frontier goals) and one idle robot at SPEED times real time; "explore" is
# started over the API and timed until the mission ends. Per seed: the
# simulated time it took, goals reached, replans, routes sent and refused,
# and the share of the mine's true floor (0.3 m clear of rock, from the
# simulator's true walls) the station's map shows free.
# Usage: bench/explore.sh [OUT=/tmp/canary-explore] [SEEDS="1 2 3"] [SPEED=10]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
out=${1:-/tmp/canary-explore}
seeds=${2:-1 2 3}
speed=${3:-10}
bin=build/bin
mkdir -p "$out"
# The mine's true walls as a map_server image (--record writes them beside a log).
if [ ! -f "$out/truth.walls.yaml" ]; then
  $bin/canary-sim --scenario mine --record "$out/truth.clf" --duration 1 >/dev/null
fi
echo "| seed | result | simulated time | goals | replans | routes sent / refused | floor known free |"
echo "|---|---|---|---|---|---|---|"
for seed in $seeds; do
  dir=$out/seed$seed
  rm -rf "$dir" && mkdir -p "$dir/tokens"
  $bin/canary-station users add bench --role operator --db "$dir/c.db" >/dev/null 2>&1 <<<"bench password 1"
  $bin/canary-station robots add ugv1 --kind ugv --db "$dir/c.db" 2>/dev/null | tail -1 >"$dir/tokens/ugv1.token"
  $bin/canary-station --listen 127.0.0.1:0 --db "$dir/c.db" --port-file "$dir/port" \
    --explore-bounds 0,0,45,31 >"$dir/station.log" 2>&1 &
  station=$!
  for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
  port=$(cat "$dir/port")
  $bin/canary-sim --station "ws://127.0.0.1:$port" --scenario mine --robots ugv1 \
    --token-dir "$dir/tokens" --speed "$speed" --seed "$seed" --start idle >"$dir/sim.log" 2>&1 &
  sim=$!
  base=http://127.0.0.1:$port
  csrf=$(curl -s -c "$dir/cookies" -H 'Content-Type: application/json' \
    -d '{"name":"bench","password":"bench password 1"}' "$base/api/login" | jq -r .csrf_token)
  # The first planning map (from the robot standing still).
  for _ in $(seq 100); do
    [ "$(curl -s -o /dev/null -w '%{http_code}' -b "$dir/cookies" "$base/api/planning/map")" = 200 ] && break
    sleep 0.2
  done
  start=$(date +%s.%N)
  curl -s -b "$dir/cookies" -H "X-CSRF-Token: $csrf" -H 'Content-Type: application/json' \
    -d '{"confirm":true}' "$base/api/robots/ugv1/explore" >/dev/null
  state=planning
  while [[ $state =~ ^(planning|driving|waiting)$ ]]; do
    sleep 1
    mission=$(curl -s -b "$dir/cookies" "$base/api/missions" | jq -c '.missions[0]')
    state=$(jq -r .state <<<"$mission")
    elapsed=$(echo "$(date +%s.%N) - $start" | bc)
    printf '\r  seed %s: %s, %.0f s, %s goals   ' "$seed" "$state" "$elapsed" \
      "$(jq -r .goals_reached <<<"$mission")" >&2
    if (( $(echo "$elapsed > 900" | bc) )); then state=timeout; fi
  done
  echo >&2
  wall=$(echo "$(date +%s.%N) - $start" | bc)
  curl -s -b "$dir/cookies" "$base/api/maps/occupancy.pgm" -o "$dir/map.pgm"
  curl -s -b "$dir/cookies" "$base/api/maps/occupancy.yaml" -o "$dir/map.yaml"
  curl -s -b "$dir/cookies" "$base/api/commands?limit=1000" -o "$dir/commands.json"
  curl -s -b "$dir/cookies" "$base/api/health" -o "$dir/health.json"
  echo "$mission" >"$dir/mission.json"
  kill $sim $station 2>/dev/null || true
  wait $sim $station 2>/dev/null || true
  python3 - "$out/truth.walls" "$dir/map" "$dir" "$seed" "$wall" "$speed" <<'EOF'
import json, math, sys
truth, mine, d, seed, wall, speed = sys.argv[1:7]
def load(stem):
    y = {}
    for line in open(stem + '.yaml'):
        if ':' in line:
            k, v = line.split(':', 1)
            y[k.strip()] = v.strip()
    raw = open(stem + '.pgm', 'rb').read()
    parts = raw.split(b'\n', 3)
    w, h = map(int, parts[1].split())
    origin = [float(v) for v in y['origin'].strip('[]').split(',')[:2]]
    return float(y['resolution']), origin, w, h, parts[3]
def pixel(m, x, y):
    res, (ox, oy), w, h, px = m
    c = math.floor((x - ox) / res); r = h - 1 - math.floor((y - oy) / res)
    return px[r * w + c] if 0 <= c < w and 0 <= r < h else 205
t, s = load(truth), load(mine)
floor = seen = 0
step = 0.25
x = 0.125
while x < 45:
    y = 0.125
    while y < 31:
        # Floor 0.3 m clear of rock on the true image.
        clear = all(pixel(t, x + dx, y + dy) == 254
                    for dx in (-0.3, 0, 0.3) for dy in (-0.3, 0, 0.3))
        if clear:
            floor += 1
            seen += pixel(s, x, y) == 254
        y += step
    x += step
m = json.load(open(d + '/mission.json'))
cmds = json.load(open(d + '/commands.json'))['commands']
refused = sum(c['state'] in ('rejected', 'failed') for c in cmds)
sim_s = float(wall) * float(speed)
print(f"| {seed} | {m['state']}: {m['message']} | {sim_s:.0f} s ({float(wall):.0f} s at {speed}x) | "
      f"{m['goals_reached']} | {m['replans']} | {len(cmds)} / {refused} | {100 * seen / floor:.1f} % |")
EOF
done
