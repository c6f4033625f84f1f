#!/usr/bin/env bash
# Figure of issue 9 ("Load: wrk against the API while acquiring 4 units; no frame lost, latency
# figures"). fogrigd acquires N 200 Hz units in real time (one `fogrig sim --speed 1` process per
# unit, one noise run recording a stream per unit) behind bearer-token auth, while wrk loads the
# API one endpoint after another:
#   GET /api/v1/runs                                   wrk -t2 -c64
#   GET /api/v1/runs/1/samples?channel=g1&max_points=1000 (the growing run)   wrk -t1 -c8
#   GET /api/v1/rig                                    wrk -t1 -c8
#   GET /metrics                                       wrk -t1 -c8
# and one SSE client follows GET /api/v1/live for the whole time. Then it stops the run and
# checks that nothing was lost: every unit's decoder counted 0 lost samples, 0 CRC errors and
# 0 sync losses, every stream is stored without an index gap, the storage queue drained, no
# non-2xx reply. The daemon, the simulators and wrk share the machine's cores.
#
# Usage: bench/load_bench.sh [build dir, default build/release] [seconds per endpoint, 15] [units, 4]
#                            [transport: plain (default) | tls | both]
# Prints one line per endpoint (req/s, p50/p99) and a verdict line; exit 1 on any loss or non-2xx.
# Seconds "ci" (the suite's test `load.four_units`): 5 s per endpoint, 60 s with FOGRIG_LONG=1.
# tls: the same campaign with fogrigd on http.tls (a P-256 certificate made with openssl for
# 127.0.0.1; wrk over https, curl with --cacert). both: plain, then tls, then the req/s of each
# endpoint side by side.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
seconds=${2:-15}
if [[ $seconds == ci ]]; then
  seconds=5
  [[ -n ${FOGRIG_LONG:-} ]] && seconds=60
fi
n=${3:-4}
transport=${4:-plain}
if [[ $transport == both ]]; then
  "$0" "$build" "$seconds" "$n" plain | tee /tmp/fogrig-load-plain.$$ || exit 1
  "$0" "$build" "$seconds" "$n" tls | tee /tmp/fogrig-load-tls.$$ || exit 1
  echo "req/s, plain HTTP vs TLS:"
  rps() { awk '/ req\/s / {for (i = 1; i <= NF; i++) if ($(i + 1) == "req/s") print $1, $i}' "$1"; }
  paste -d' ' <(rps /tmp/fogrig-load-plain.$$) <(rps /tmp/fogrig-load-tls.$$) |
    awk '{printf "%-8s plain %8d req/s   tls %8d req/s   (%.0f%%)\n", $1, $2, $4, 100 * $4 / $2}'
  rm -f /tmp/fogrig-load-plain.$$ /tmp/fogrig-load-tls.$$
  exit 0
fi
[[ $transport == plain || $transport == tls ]] || { echo "transport must be plain, tls or both" >&2; exit 2; }
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk >/dev/null; }
source bench/common.sh  # $tmp, $pids (cleaned up at exit), first_json_line
field() { python3 -c 'import json,sys; d=json.loads(sys.argv[1]); print(eval(sys.argv[2]))' "$1" "$2"; }

sim_pids=()
units="["
for i in $(seq 1 "$n"); do
  "$build/app/fogrig" sim --speed 1 --free-ports >"$tmp/sim$i.out" 2>"$tmp/sim$i.err" &
  sim_pids+=($!)
  pids+=($!)
done
for i in $(seq 1 "$n"); do
  device=$(field "$(first_json_line "$tmp/sim$i.out")" 'd["imu"]["device"]')
  [[ $i -gt 1 ]] && units+=","
  units+="{\"name\":\"u$i\",\"device\":\"$device\",\"type\":\"space4\"}"
done
units+="]"

viewer=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
operator=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
sha() { python3 -c 'import hashlib,sys; print(hashlib.sha256(sys.argv[1].encode()).hexdigest())' "$1"; }
http='{"port": 0}'
curl() { command curl "$@"; }
if [[ $transport == tls ]]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 -subj /CN=localhost \
    -addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout "$tmp/key.pem" -out "$tmp/cert.pem" 2>/dev/null
  http="{\"port\": 0, \"tls\": {\"cert_file\": \"$tmp/cert.pem\", \"key_file\": \"$tmp/key.pem\"}}"
  curl() { command curl --cacert "$tmp/cert.pem" "$@"; }
fi
cat >"$tmp/fogrigd.json" <<JSON
{"db": "$tmp/load.db", "units": $units, "http": $http,
 "auth": {"tokens": [{"name": "wrk", "role": "viewer", "sha256": "$(sha "$viewer")"},
                     {"name": "bench", "role": "operator", "sha256": "$(sha "$operator")"}]}}
JSON
"$build/app/fogrigd" --config "$tmp/fogrigd.json" >"$tmp/daemon.out" 2>&1 &
daemon_pid=$!
pids+=($daemon_pid)
url=$(field "$(first_json_line "$tmp/daemon.out")" 'd["url"]')
view="Authorization: Bearer $viewer"
op="Authorization: Bearer $operator"

duration=$((seconds * 4 + 60))
curl -sf -X POST "$url/api/v1/runs" -H "$op" -H 'Content-Type: application/json' \
  -d "{\"procedure\":\"noise\",\"params\":{\"duration_s\":$duration}}" >/dev/null
for _ in $(seq 1 300); do
  st=$(curl -sf -H "$view" "$url/api/v1/runs/1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
  [[ $st == running ]] && break
  sleep 0.1
done
[[ $st == running ]] || { echo "the run did not start (status '$st')"; cat "$tmp/daemon.out"; exit 1; }
sleep 5  # into the acquisition segment

curl -sN -H "$view" "$url/api/v1/live" >"$tmp/live.txt" 2>/dev/null &
live_pid=$!
pids+=($live_pid)

bad_total=0
report=()
load_endpoint() {  # name, wrk threads, connections, path
  local name=$1 t=$2 c=$3 path=$4 out="$tmp/wrk_$1.txt"
  wrk -t"$t" -c"$c" -d"${seconds}s" --latency -H "$view" "$url$path" >"$out"
  local rps p50 p99 bad
  rps=$(awk '/Requests\/sec/ {print $2}' "$out")
  p50=$(awk '$1 == "50%" {print $2}' "$out")
  p99=$(awk '$1 == "99%" {print $2}' "$out")
  bad=$(awk '/Non-2xx/ {print $NF}' "$out")
  bad=${bad:-0}
  bad_total=$((bad_total + bad))
  report+=("$(printf '%-8s %-55s -t%s -c%-3s %8.0f req/s  p50 %8s  p99 %8s  non-2xx %s' \
    "$name" "$path" "$t" "$c" "$rps" "$p50" "$p99" "$bad")")
}
load_endpoint runs 2 64 /api/v1/runs
load_endpoint samples 1 8 "/api/v1/runs/1/samples?channel=g1&max_points=1000"
load_endpoint rig 1 8 /api/v1/rig
load_endpoint metrics 1 8 /metrics
load=$(cut -d' ' -f1 /proc/loadavg)
kill "$live_pid" 2>/dev/null || true
live_events=$(grep -c '^event:' "$tmp/live.txt" || true)

curl -sf -X POST "$url/api/v1/runs/1/stop" -H "$op" -H 'Content-Type: application/json' -d '{}' >/dev/null
for _ in $(seq 1 300); do
  st=$(curl -sf -H "$view" "$url/api/v1/runs/1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
  [[ $st == running || $st == paused ]] || break
  sleep 0.1
done
rig=$(curl -sf -H "$view" "$url/api/v1/rig")
streams=$(curl -sf -H "$view" "$url/api/v1/runs/1/streams")

echo "fogrigd acquiring $n units of 200 Hz in real time over $transport; wrk ${seconds} s per endpoint; load $load"
printf '%s\n' "${report[@]}"
python3 - "$n" "$st" "$bad_total" "$live_events" "$rig" "$streams" <<'PY'
import json, sys
n, status, bad, live = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
rig, streams = json.loads(sys.argv[5]), json.loads(sys.argv[6])["streams"]
problems = []
if status != "stopped":
    problems.append(f"run status {status}")
for u in rig["units"]:
    for k in ("lost_samples", "crc_errors", "sync_losses", "index_gaps"):
        if u.get(k, 0):
            problems.append(f"{u['name']} {k} {u[k]}")
if len(streams) != n:
    problems.append(f"{len(streams)} streams for {n} units")
for s in streams:
    if s["samples"] != s["last_index"] - s["first_index"] + 1:
        problems.append(f"stream {s['stream']} has index gaps")
if rig["storage"]["queue_depth"] > 0:
    problems.append(f"storage queue {rig['storage']['queue_depth']}")
if bad:
    problems.append(f"{bad} non-2xx replies")
if live == 0:
    problems.append("the live stream sent no event")
frames = sum(u.get("frames", 0) for u in rig["units"])
stored = sum(s["samples"] for s in streams)
print(f"{n} units: frames {frames}, stored {stored} samples in {len(streams)} streams, "
      f"live events {live}; " + ("zero loss, no non-2xx" if not problems else "LOSS/ERRORS: " + "; ".join(problems)))
sys.exit(1 if problems else 0)
PY
