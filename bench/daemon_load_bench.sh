#!/usr/bin/env bash
# Figure of issue 3: CPU load of fogrigd acquiring one 200 Hz unit in real time and storing every
# sample (a `noise` run), measured from /proc over a steady window. The virtual IMU runs in its
# own process (`fogrig sim --speed 1`), so only the daemon's own work is counted. Aim < 2 % of
# one core. Usage: bench/daemon_load_bench.sh [build dir, default build/release] [window_s, 30]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
window=${2:-30}
tmp=$(mktemp -d)
cleanup() {
  [[ -n ${daemon_pid:-} ]] && kill "$daemon_pid" 2>/dev/null || true
  [[ -n ${sim_pid:-} ]] && kill "$sim_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

mkfifo "$tmp/sim.out" "$tmp/daemon.out"
"$build/app/fogrig" sim --speed 1 >"$tmp/sim.out" 2>"$tmp/sim.err" &
sim_pid=$!
exec 3<"$tmp/sim.out"
read -r endpoints <&3
cat <&3 >/dev/null &  # keep draining
device=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["imu"]["device"])' "$endpoints")

cat >"$tmp/fogrigd.json" <<JSON
{"db": "$tmp/load.db", "imu": {"device": "$device"}, "http": {"port": 0}}
JSON
"$build/app/fogrigd" --config "$tmp/fogrigd.json" >"$tmp/daemon.out" 2>"$tmp/daemon.err" &
daemon_pid=$!
exec 4<"$tmp/daemon.out"
started=""
while read -r line <&4; do  # log lines first (spdlog), then the JSON start-up line
  if [[ $line == \{* ]]; then started=$line; break; fi
done
cat <&4 >/dev/null &
url=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["url"])' "$started")
duration=$((window + 20))
curl -sf -X POST "$url/api/v1/runs" -H 'Content-Type: application/json' \
  -d "{\"procedure\":\"noise\",\"params\":{\"duration_s\":$duration}}" >/dev/null

ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
hz=$(getconf CLK_TCK)
sleep 5  # past start-up
d0=$(ticks "$daemon_pid") s0=$(ticks "$sim_pid") t0=$(date +%s.%N)
sleep "$window"
d1=$(ticks "$daemon_pid") s1=$(ticks "$sim_pid") t1=$(date +%s.%N)
frames=$(curl -sf "$url/api/v1/rig" | python3 -c '
import json, sys
def find(o, key):
    if isinstance(o, dict):
        if key in o and isinstance(o[key], int): return o[key]
        for v in o.values():
            r = find(v, key)
            if r is not None: return r
    return None
print(find(json.load(sys.stdin).get("imu", {}), "frames"))' || echo "?")
python3 - "$d0" "$d1" "$s0" "$s1" "$t0" "$t1" "$hz" "$frames" <<'PY'
import sys
d0, d1, s0, s1 = map(int, sys.argv[1:5])
t0, t1, hz = float(sys.argv[5]), float(sys.argv[6]), int(sys.argv[7])
wall = t1 - t0
daemon = 100.0 * (d1 - d0) / hz / wall
sim = 100.0 * (s1 - s0) / hz / wall
print(f"fogrigd acquiring + storing one 200 Hz unit in real time: {daemon:.2f} % of a core over {wall:.0f} s "
      f"(limit 2 %: ratio {daemon / 2:.2f}); the virtual IMU process: {sim:.2f} %; frames decoded: {sys.argv[8]}")
PY
