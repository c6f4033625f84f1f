#!/usr/bin/env bash
# Figure of issue 3: CPU load of fogrigd acquiring N 200 Hz units in real time and storing every
# sample of each (one `noise` run records a stream per unit), measured from /proc over a steady
# window, and whether it kept up with zero loss. Each virtual IMU runs in its own process
# (`fogrig sim --speed 1 --free-ports`), so only the daemon's own work is counted. Aim < 2 % of
# one core per unit.
#
# Usage: bench/daemon_load_bench.sh [build dir, default build/release] [window_s, 30] [N list, "1"]
#   e.g. bench/daemon_load_bench.sh build/release 30 "1 4 8 16"
# One line per N: daemon %CPU, %CPU per unit and its ratio to the 2 % aim, the simulators' total
# %CPU, the machine's load average, and the loss check: every unit's lost_samples and crc_errors 0,
# every stream stored without an index gap, the storage queue empty at the end (else "LOSS").
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
window=${2:-30}
counts=${3:-1}
source bench/common.sh  # $tmp, $pids (cleaned up at exit), first_json_line
ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
hz=$(getconf CLK_TCK)

for n in $counts; do
  run_dir="$tmp/n$n"
  mkdir -p "$run_dir"
  sim_pids=()
  units="["
  for i in $(seq 1 "$n"); do
    "$build/app/fogrig" sim --speed 1 --free-ports >"$run_dir/sim$i.out" 2>"$run_dir/sim$i.err" &
    sim_pids+=($!)
    pids+=($!)
  done
  for i in $(seq 1 "$n"); do
    ep=$(first_json_line "$run_dir/sim$i.out")
    device=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["imu"]["device"])' "$ep")
    sep=","
    [[ $i -eq 1 ]] && sep=""
    units+="$sep{\"name\":\"u$i\",\"device\":\"$device\",\"type\":\"space4\"}"
  done
  units+="]"
  cat >"$run_dir/fogrigd.json" <<JSON
{"db": "$run_dir/load.db", "units": $units, "http": {"port": 0}}
JSON
  "$build/app/fogrigd" --config "$run_dir/fogrigd.json" >"$run_dir/daemon.out" 2>&1 &
  daemon_pid=$!
  pids+=($daemon_pid)
  started=$(first_json_line "$run_dir/daemon.out")
  url=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["url"])' "$started")
  duration=$((window + 20))
  curl -sf -X POST "$url/api/v1/runs" -H 'Content-Type: application/json' \
    -d "{\"procedure\":\"noise\",\"params\":{\"duration_s\":$duration}}" >/dev/null

  sleep 5  # past start-up
  d0=$(ticks "$daemon_pid") t0=$(date +%s.%N)
  s0=0
  for p in "${sim_pids[@]}"; do s0=$((s0 + $(ticks "$p"))); done
  sleep "$window"
  d1=$(ticks "$daemon_pid") t1=$(date +%s.%N)
  s1=0
  for p in "${sim_pids[@]}"; do s1=$((s1 + $(ticks "$p"))); done
  load=$(cut -d' ' -f1 /proc/loadavg)
  curl -sf -X POST "$url/api/v1/runs/1/stop" -H 'Content-Type: application/json' -d '{}' >/dev/null
  for _ in $(seq 1 200); do
    st=$(curl -sf "$url/api/v1/runs/1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
    [[ $st == running || $st == paused ]] || break
    sleep 0.1
  done
  rig=$(curl -sf "$url/api/v1/rig")
  streams=$(curl -sf "$url/api/v1/runs/1/streams")
  python3 - "$n" "$d0" "$d1" "$s0" "$s1" "$t0" "$t1" "$hz" "$load" "$rig" "$streams" <<'PY'
import json, sys
n = int(sys.argv[1])
d0, d1, s0, s1 = map(int, sys.argv[2:6])
t0, t1, hz = float(sys.argv[6]), float(sys.argv[7]), int(sys.argv[8])
load, rig, streams = sys.argv[9], json.loads(sys.argv[10]), json.loads(sys.argv[11])["streams"]
wall = t1 - t0
daemon = 100.0 * (d1 - d0) / hz / wall
sims = 100.0 * (s1 - s0) / hz / wall
problems = []
for u in rig["units"]:
    for k in ("lost_samples", "crc_errors", "index_gaps"):
        if u.get(k, 0):
            problems.append(f"{u['name']} {k} {u[k]}")
if len(streams) != n:
    problems.append(f"{len(streams)} streams for {n} units")
for s in streams:
    if s["samples"] != s["last_index"] - s["first_index"] + 1:
        problems.append(f"stream {s['stream']} has index gaps")
if rig["storage"]["queue_depth"] > 0:
    problems.append(f"storage queue {rig['storage']['queue_depth']}")
frames = sum(u.get("frames", 0) for u in rig["units"])
stored = sum(s["samples"] for s in streams)
per_unit = daemon / n
print(f"units {n:2d}: fogrigd {daemon:6.2f} % of a core over {wall:.0f} s = {per_unit:.2f} % per 200 Hz unit "
      f"(aim 2 %: ratio {per_unit / 2:.2f}); {n} simulators {sims:.1f} %; load {load}; "
      f"frames {frames}, stored {stored}; queue high water {rig['storage']['queue_high_water']}; "
      + ("zero loss" if not problems else "LOSS: " + "; ".join(problems)))
PY
  kill "$daemon_pid" 2>/dev/null || true
  wait "$daemon_pid" 2>/dev/null || true
  for p in "${sim_pids[@]}"; do kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
done
