#!/usr/bin/env bash
# The station's 3D and visual maps in a simulated mission: a station with a
# fresh database, canary-sim with a ground robot (stereo camera) and a UAV in
# the mine for DURATION simulated seconds at SPEED, then /api/health's
# site3d and vision counters, the voxel count and a relocalisation of the
# ground robot, as JSON lines.
# Usage: bench/site3d.sh [DURATION=150] [SPEED=5] [STEREO_PERIOD=1.5] [SEED=3]
set -euo pipefail
cd "$(dirname "$0")/.."
CANARY_BUILD_BENCH=ON scripts/build >&2
duration=${1:-150}
speed=${2:-5}
period=${3:-1.5}
seed=${4:-3}
dir=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$dir"' EXIT
bin=build/bin
db=$dir/canary.db
mkdir -p "$dir/tokens"
$bin/canary-station users add bench --role operator --db "$db" <<<"bench-password-1" >/dev/null
$bin/canary-station robots add ugv1 --kind ugv --db "$db" >"$dir/tokens/ugv1.token"
$bin/canary-station robots add uav1 --kind uav --db "$db" >"$dir/tokens/uav1.token"
$bin/canary-station --listen 127.0.0.1:0 --db "$db" --port-file "$dir/port" >"$dir/station.log" 2>&1 &
for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
port=$(cat "$dir/port")
$bin/canary-sim --station "ws://127.0.0.1:$port" --scenario mine --robots ugv1,uav1 \
  --token-dir "$dir/tokens" --duration "$duration" --speed "$speed" --seed "$seed" \
  --stereo-period "$period" >"$dir/sim.log" 2>&1
python3 - "$port" <<'PY'
import http.cookiejar, json, sys, urllib.request
base = f'http://127.0.0.1:{sys.argv[1]}'
opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
def call(method, path, body=None, csrf=None):
    req = urllib.request.Request(base + path, method=method,
                                 data=None if body is None else json.dumps(body).encode())
    req.add_header('Content-Type', 'application/json')
    if csrf: req.add_header('X-CSRF-Token', csrf)
    try:
        with opener.open(req, timeout=60) as r: return r.status, json.loads(r.read() or b'null')
    except urllib.error.HTTPError as e: return e.code, json.loads(e.read() or b'null')
_, s = call('POST', '/api/login', {'name': 'bench', 'password': 'bench-password-1'})
health = call('GET', '/api/health')[1]
print(json.dumps({'site3d': health['site3d']}))
print(json.dumps({'vision': health['vision']}))
voxels = call('GET', '/api/map3d/voxels')[1]
print(json.dumps({'voxels': voxels['count'], 'resolution_m': voxels['resolution_m']}))
print(json.dumps({'relocalize': call('POST', '/api/robots/ugv1/relocalize', {}, s['csrf_token'])}))
PY
