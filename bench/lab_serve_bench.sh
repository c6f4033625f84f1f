#!/usr/bin/env bash
# Issue 19's steady-upload figure (docs/lab.md "Performance"): `fogrig lab serve` over a lab store of
# 100 000 runs under wrk — GET /api/v1/runs (first page), ?rig= (one rig's first page) and a `before`
# cursor 90 % down the list across rigs — while live rigs (`fogrig demo --lab-postgres` at real
# time, 4 units each) keep uploading. Prints req/s, p50/p99 per endpoint and p99's ratio to the 50 ms
# limit, each live rig's decoder loss counters and stored sample span, and the zero-loss check:
# every row and chunk of every live rig in the lab byte for byte after the bench.
# The lab store (bench/lab_serve_bench_lab.cpp): a throwaway cluster filled in the server with
# RUNS runs over 8 rigs (segments, events, results, streams, 4 units and 1 acceptance each; no
# chunks: the live rigs bring real ones).
# Not part of scripts/test. Run it niced on a shared machine: nice -n 5 bench/lab_serve_bench.sh
# Usage: bench/lab_serve_bench.sh [--short] [build dir, default build/release]
#   full: 100 000 runs, 20 s per endpoint; --short: 10 000 runs, 5 s.
#   FOGRIG_LAB_BENCH_RIGS=N live rigs (default 8; 0: lab serve alone), FOGRIG_LAB_BENCH_CONNECTIONS=N wrk
#   connections (default 16), FOGRIG_LAB_BENCH_NO_CACHE=1: lab serve --no-cache (every page read from
#   the store, as before the run-list cache).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=100000 seconds=20
if [ "${1:-}" = --short ]; then
  runs=10000 seconds=5
  shift
fi
build=${1:-build/release}
live=${FOGRIG_LAB_BENCH_RIGS:-8}
conns=${FOGRIG_LAB_BENCH_CONNECTIONS:-16}
fogrig="$build/app/fogrig"
helper="$build/bench/lab_serve_bench_lab"
for f in "$fogrig" "$helper"; do
  [ -x "$f" ] || { echo "no $f: build it (cmake --build $build --target fogrig lab_serve_bench_lab)"; exit 2; }
done
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk >/dev/null; }
source bench/common.sh
json() { python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
wait_json() { # file, seconds
  for _ in $(seq $(($2 * 10))); do
    grep -q '^{' "$1" 2>/dev/null && { grep -m1 '^{' "$1"; return 0; }
    sleep 0.1
  done
  echo "no JSON line in $1 after $2 s" >&2
  cat "$1" >&2
  return 1
}
echo "load average at start: $(cut -d' ' -f1-3 /proc/loadavg) ($(nproc) cores)"

# The lab store.
"$helper" serve "$runs" 8 >"$tmp/lab.log" 2>&1 &
lab_pid=$!
pids+=("$lab_pid")
lab=$(wait_json "$tmp/lab.log" 600)
conninfo=$(json 'd["conninfo"]' <<<"$lab")
deep=$(json 'd["deep_cursor"]' <<<"$lab")
deep_id=$(json 'd["deep_id"]' <<<"$lab")
echo "lab store: $(json 'd["runs"]' <<<"$lab") runs over 8 rigs filled in $(json 'round(d["fill_s"], 1)' <<<"$lab") s"

# The live rigs: each records a noise run at real time on 4 units and uploads it as it grows.
acquire_s=$((3 * seconds + 20))
demo_pids=()
for n in $(seq "$live"); do
  printf '{"imu": {"serial": "LIVE-%s-1"}, "units": [{"serial": "LIVE-%s-2"}, {"serial": "LIVE-%s-3"}, {"serial": "LIVE-%s-4"}]}\n' \
    "$n" "$n" "$n" "$n" >"$tmp/units$n.json"
  "$fogrig" demo --procedure noise --param duration_s="$acquire_s" --speed 1 --exit --port 0 --quiet \
    --db "$tmp/rig$n.db" --sim-config "$tmp/units$n.json" --lab-postgres "$conninfo" --rig-id "live-rig-$n" \
    >"$tmp/demo$n.log" 2>&1 &
  pids+=($!)
  demo_pids+=($!)
done

serve_flags=()
[ "${FOGRIG_LAB_BENCH_NO_CACHE:-0}" = 1 ] && serve_flags=(--no-cache)
"$fogrig" lab serve --postgres "$conninfo" --port 0 "${serve_flags[@]}" >"$tmp/serve.log" 2>&1 &
pids+=($!)
url=$(json 'd["url"]' <<<"$(wait_json "$tmp/serve.log" 60)")
for _ in $(seq 300); do # until every live rig's running run is in the lab store
  n=$(curl -sf "$url/api/v1/runs?status=running&limit=100" | json 'len(d["runs"])' 2>/dev/null || echo 0)
  [ "$n" -ge "$live" ] && break
  sleep 0.2
done
echo "live rigs uploading: $n of $live; load average $(cut -d' ' -f1-3 /proc/loadavg)"

declare -A figures
bench_one() { # name, path
  echo "== $1: GET $2, wrk -t2 -c$conns -d${seconds}s"
  curl -sf "$url$2" | json '"  " + str(len(d["runs"])) + " runs, next_before " + str(d["next_before"])'
  wrk -t2 -c"$conns" -d"${seconds}s" --latency "$url$2" | tee "$tmp/wrk_$1.txt"
  figures[$1]="$(awk '/Requests\/sec/ {print $2}' "$tmp/wrk_$1.txt") $(awk '$1 == "50%" {print $2}' "$tmp/wrk_$1.txt") \
$(awk '$1 == "99%" {print $2}' "$tmp/wrk_$1.txt") $(awk '/Non-2xx/ {print $NF}' "$tmp/wrk_$1.txt" | grep . || echo 0)"
}
bench_one first "/api/v1/runs"
bench_one rig "/api/v1/runs?rig=lab-rig-03"
bench_one deep "/api/v1/runs?before=$(python3 -c 'import sys, urllib.parse; print(urllib.parse.quote(sys.argv[1]))' "$deep")"
load=$(cut -d' ' -f1-3 /proc/loadavg)
echo "load average after wrk: $load"
# The run list's pages from memory (kept between changes of the runs: lab_api/page_cache.hpp).
cache=$(curl -sf "$url/metrics" | awk '/^fogrig_lab_serve_run_list_cache_hits_total/ {h=$2}
  /^fogrig_lab_serve_run_list_cache_misses_total/ {m=$2} /^fogrig_lab_serve_change_notifications_total/ {n=$2}
  END {if (h + m == 0) print "off (--no-cache: every page read from the store)";
       else printf "%d hits, %d misses (%.2f %% read from the store), %d notifications of changed runs", h, m, 100 * m / (h + m), n}')
echo "run-list cache: $cache"
# Each live rig's decoder counters, summed over its units, while its run still acquires.
counters=""
for n in $(seq "$live"); do
  demo_url=$(grep -m1 -o 'API http://[0-9.:]*' "$tmp/demo$n.log" | cut -d' ' -f2)
  c=$(curl -sf "$demo_url/api/v1/rig" | python3 -c '
import json, sys
r = json.load(sys.stdin)
us = r.get("units") or [r.get("imu", {})]
get = lambda u, k: u.get(k, u.get("link", {}).get(k, 0))
print(len(us), sum(get(u, "frames") for u in us), sum(get(u, "lost_samples") for u in us),
      sum(get(u, "crc_errors") for u in us), sum(get(u, "sync_losses") for u in us), sum(get(u, "index_gaps") for u in us))' 2>/dev/null || echo "? ? ? ? ? ?")
  read -r nu frames lost crc sync gaps <<<"$c"
  echo "live-rig-$n: $nu units, frames $frames, lost $lost, CRC errors $crc, sync losses $sync, index gaps $gaps"
  counters+="$lost,$crc,$sync,$gaps "
done

echo "== waiting for the live rigs' runs to end and their uploads to drain"
failed=0
for p in "${demo_pids[@]}"; do wait "$p" || failed=$((failed + 1)); done
specs=()
loss=""
for n in $(seq "$live"); do
  specs+=("live-rig-$n=$tmp/rig$n.db")
  # The stored streams: every sample of each unit's acquisition, no index gap.
  span=$(sqlite3 "$tmp/rig$n.db" "SELECT group_concat(s || ':' || c || '/' || span, ' ') FROM (SELECT stream s, \
sum(count) c, max(last_index) - min(first_index) + 1 span FROM sample_chunks GROUP BY stream)")
  lab_line=$(grep -m1 '^lab:' "$tmp/demo$n.log" || echo "lab: (no line)")
  echo "live-rig-$n: streams (samples/index span) $span; $lab_line"
  loss+="$span "
done
same=1
if ((live > 0)); then
  "$helper" compare "$conninfo" "${specs[@]}" | tee "$tmp/compare.txt" || same=0
fi

python3 - "$seconds" "$conns" "$live" "$failed" "$same" "$load" "$loss" "$counters" "$acquire_s" "$cache" "${figures[first]}" \
  "${figures[rig]}" "${figures[deep]}" <<'PY'
import sys
seconds, conns, live, failed, same, load, loss, counters, acquire_s, cache = sys.argv[1:11]
def ms(s):
    return float(s[:-2]) if s.endswith("ms") else float(s[:-2]) / 1000 if s.endswith("us") else float(s[:-1]) * 1000
ok = int(failed) == 0 and same == "1"
gaps = [x for x in loss.split() if x.split(":")[1].split("/")[0] != x.split("/")[1]]
# Stream 0 (the unit the plan ran on) holds the planned samples; the other units' streams start and
# end on their own frames (their own clocks): within 2 samples of it.
def stored(x):
    return int(x.split(":")[0]), int(x.split(":")[1].split("/")[0])
short = [x for x in loss.split() if stored(x)[1] < int(acquire_s) * 200 - (0 if stored(x)[0] == 0 else 2)]
bad_counters = [c for c in counters.split() if c != "0,0,0,0"]
ok = ok and not gaps and not short and not bad_counters
print(f"\nlab serve under wrk ({conns} connections, {seconds} s each) while {live} live rigs x 4 units "
      f"upload at real time; load average {load}:")
for name, fig in zip(["first page", "?rig=", "deep before"], sys.argv[11:14]):
    rps, p50, p99, bad = fig.split()
    print(f"  GET /api/v1/runs {name}: {float(rps):.0f} req/s, p50 {ms(p50):.2f} ms, p99 {ms(p99):.2f} ms "
          f"(limit 50 ms: ratio {ms(p99) / 50:.2f}), non-2xx {bad}")
    ok = ok and int(bad) == 0
print(f"  run-list cache: {cache}")  # all misses with FOGRIG_LAB_BENCH_NO_CACHE=1
print(f"  live rigs: {live}, failed demos {failed}; streams with index gaps {len(gaps)}, with fewer than "
      f"{acquire_s} s x 200 Hz samples (2 fewer for streams other than 0) {len(short)}; rigs with decoder losses (lost, CRC, sync, index gaps) {len(bad_counters)}; "
      f"lab equals every rig byte for byte: {'yes' if same == '1' else 'NO'}")
print("zero loss" if ok else "LOSS or FAILURE")
sys.exit(0 if ok else 1)
PY
