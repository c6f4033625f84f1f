#!/usr/bin/env bash
# Figures of issue 8 (docs/api.md):
#  1. GET /api/v1/runs under wrk while a run acquires in real time: requests/s and latency
#     percentiles (aim ≥ 5000 req/s), with zero acquisition loss — the unit's decoder counters
#     (lost samples, CRC errors, sync losses) stay 0 and the run's stored stream has every sample
#     of its acquisition (last − first + 1, and duration × 200 Hz).
#  2. GET /api/v1/runs/{id}/samples?max_points=1000 on a 10 h run: latency (aim < 50 ms).
# The daemon, the virtual rig and wrk share the machine's cores, as on a small rig PC.
# Usage: [FOGRIG_API_BENCH_DB=FILE] bench/api_bench.sh [build dir, default build/release] [wrk seconds, default 20]
#                           [long run s, default 36000 = 10 h]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
seconds=${2:-20}
long_s=${3:-36000}
fogrig="$build/app/fogrig"
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk >/dev/null; }
dir=$(mktemp -d)
demo_pid=
cleanup() {
  [ -n "$demo_pid" ] && kill "$demo_pid" 2>/dev/null && wait "$demo_pid" 2>/dev/null
  rm -rf "$dir"
}
trap cleanup EXIT
json() { python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }

# A 10 h noise run (7.2 M samples) at full speed: run 1.
# FOGRIG_API_BENCH_DB=FILE: copy that database (its run 1) instead of recording one.
t0=$(date +%s)
if [ -n "${FOGRIG_API_BENCH_DB:-}" ]; then
  sqlite3 "$FOGRIG_API_BENCH_DB" ".backup '$dir/api.db'" 2>/dev/null || cp "$FOGRIG_API_BENCH_DB" "$dir/api.db"
  echo "run 1 from $FOGRIG_API_BENCH_DB"
else
  "$fogrig" demo --procedure noise --param duration_s="$long_s" --speed max --exit --port 0 --db "$dir/api.db" \
    --quiet >"$dir/long.log"
  echo "$long_s s run recorded in $(($(date +%s) - t0)) s"
fi

# Serve that database while run 2 acquires in real time.
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
acquire_s=$((seconds * 2 + 30))
"$fogrig" demo --procedure noise --param duration_s="$acquire_s" --speed 1 --port "$port" --db "$dir/api.db" \
  --token-file "$dir/tokens.json" --quiet >"$dir/demo.log" 2>&1 &
demo_pid=$!
url="http://127.0.0.1:$port"
for _ in $(seq 100); do
  [ -s "$dir/tokens.json" ] && curl -sf "$url/api/v1/health" >/dev/null && break
  sleep 0.2
done
viewer=$(json 'd["viewer"]' <"$dir/tokens.json")
auth="Authorization: Bearer $viewer"
for _ in $(seq 150); do
  st=$(curl -sf -H "$auth" "$url/api/v1/runs/2" | json 'd["status"]' 2>/dev/null || true)
  [ "$st" = running ] && break
  sleep 0.2
done
[ "$st" = running ] || { echo "run 2 did not start (status '$st')"; cat "$dir/demo.log"; exit 1; }
sleep 5  # into the acquisition segment

echo "== GET /api/v1/runs, wrk -t2 -c64 -d${seconds}s, while run 2 acquires 200 Hz in real time"
wrk -t2 -c64 -d"${seconds}s" --latency -H "$auth" "$url/api/v1/runs" | tee "$dir/wrk_runs.txt"
rps=$(awk '/Requests\/sec/ {print $2}' "$dir/wrk_runs.txt")
p99=$(awk '$1 == "99%" {print $2}' "$dir/wrk_runs.txt")
bad=$(awk '/Non-2xx/ {print $NF}' "$dir/wrk_runs.txt")

echo "== GET /api/v1/runs/1/samples (10 h run, g1, max_points=1000), one connection, ${seconds}s"
samples_url="$url/api/v1/runs/1/samples?channel=g1&max_points=1000"
# The first request for run 1 (its summaries were read into the cache at start-up, in the background).
cold=$(curl -sf -o "$dir/samples.json" -w '%{time_total}' -H "$auth" "$samples_url")
points=$(json 'len(d["min"])' <"$dir/samples.json")
wrk -t1 -c1 -d"${seconds}s" --latency -H "$auth" "$samples_url" | tee "$dir/wrk_samples.txt"
s50=$(awk '$1 == "50%" {print $2}' "$dir/wrk_samples.txt")
s99=$(awk '$1 == "99%" {print $2}' "$dir/wrk_samples.txt")

echo "== waiting for run 2 to complete (acquisition $acquire_s s)"
for _ in $(seq $((acquire_s * 5 + 300))); do
  st=$(curl -sf -H "$auth" "$url/api/v1/runs/2" | json 'd["status"]' 2>/dev/null || true)
  [ "$st" = completed ] || [ "$st" = failed ] || [ "$st" = aborted ] && break
  sleep 0.2
done
rig=$(curl -sf -H "$auth" "$url/api/v1/rig")
streams=$(curl -sf -H "$auth" "$url/api/v1/runs/2/streams")
python3 - "$rps" "$p99" "${bad:-0}" "$points" "$s50" "$s99" "$st" "$acquire_s" "$rig" "$streams" "$cold" <<'PY'
import json, sys
rps, p99, bad, points, s50, s99, status, acquire_s = sys.argv[1:9]
rig, streams, cold = json.loads(sys.argv[9]), json.loads(sys.argv[10])["streams"], float(sys.argv[11])
def ms(s):
    return float(s[:-2]) if s.endswith("ms") else float(s[:-2]) / 1000 if s.endswith("us") else float(s[:-1]) * 1000
units = rig.get("units") or [rig.get("imu", {})]
lost = sum(u.get("lost_samples", u.get("link", {}).get("lost_samples", 0)) for u in units)
crc = sum(u.get("crc_errors", u.get("link", {}).get("crc_errors", 0)) for u in units)
sync = sum(u.get("sync_losses", u.get("link", {}).get("sync_losses", 0)) for u in units)
s0 = [s for s in streams if s["stream"] == 0][0]
span = s0["last_index"] - s0["first_index"] + 1
expected = int(acquire_s) * 200
rps = float(rps)
print(f"\nrun 2 {status}: stored {s0['samples']} samples, index span {span}, planned {expected}; "
      f"decoder lost {lost}, CRC errors {crc}, sync losses {sync}")
ok_loss = status == "completed" and s0["samples"] == span and s0["samples"] >= expected and lost == crc == sync == 0
print(f"GET /api/v1/runs: {rps:.0f} req/s, p99 {ms(p99):.1f} ms, non-2xx {bad} "
      f"(aim >= 5000 req/s: ratio {rps / 5000:.2f}); acquisition loss: {'none' if ok_loss else 'LOSS/FAILED'}")
print(f"samples endpoint, 10 h run, {points} points: p50 {ms(s50):.1f} ms, p99 {ms(s99):.1f} ms "
      f"(aim < 50 ms: ratio {ms(s99) / 50:.2f} at p99); the first request {cold * 1000:.1f} ms")
sys.exit(0 if ok_loss and int(bad) == 0 else 1)
PY
