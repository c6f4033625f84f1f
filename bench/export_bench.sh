#!/usr/bin/env bash
# Figures of issue 20 §2: a whole 10 h noise run exported as HDF5 (`fogrig export --format hdf5`;
# target ≤ 3 s wall and ≤ 1/5 of the CSV's size) and its segment as CSV (`--format csv`; target
# at least 3× faster than the 6.8 s measured before), and the CSV read back by
# `fogrig analyze allan --input` (the round trip). Wall time and peak RSS of each (/usr/bin/time,
# the median of 3 runs by wall time), each printed with its ratio to the target. Usage:
#   bench/export_bench.sh [build dir, default build/release] [duration_s, default 36000] [DB]
# With DB (a database whose run 1 is such a noise run) the demo is not run again (≈ 50 s).
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/common.sh
build=${1:-build/release}
duration=${2:-36000}
db=${3:-}
F=$build/app/fogrig
if [[ -z $db ]]; then
  db=$tmp/noise.db
  start=$(date +%s.%N)
  "$F" demo --procedure noise --param duration_s="$duration" --speed max --exit --port 0 --db "$db" --quiet
  end=$(date +%s.%N)
  python3 -c "print(f'demo noise $duration s of rig time: {$end - $start:.1f} s wall')"
fi

# Runs "$@" three times under /usr/bin/time; prints the median "<wall s> <peak RSS MB> <user+sys
# CPU s>". With --fresh FILE first, FILE (the output) is removed and the disk synced before each
# run: each writes a new file, as the first did, and the write-back of the one before does not
# throttle it.
measure() {
  local fresh=""
  if [[ $1 == --fresh ]]; then
    fresh=$2
    shift 2
  fi
  for i in 1 2 3; do
    if [[ -n $fresh ]]; then
      rm -f "$fresh"
      sync
    fi
    /usr/bin/time -f '%e %M %U %S' -o "$tmp/time$i" "$@" >/dev/null 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
  done
  cat "$tmp"/time[123] | sort -n | sed -n 2p | awk '{printf "%s %.0f %.2f\n", $1, $2 / 1024, $3 + $4}'
}
read -r h5_s h5_mb h5_cpu < <(measure --fresh "$tmp/run.h5" "$F" export --run 1 --db "$db" --format hdf5 --out "$tmp/run.h5")
read -r csv_s csv_mb csv_cpu < <(measure --fresh "$tmp/seg.csv" "$F" export --run 1 --db "$db" --format csv --segment-index 0 --out "$tmp/seg.csv")
read -r allan_s allan_mb allan_cpu < <(measure "$F" analyze allan --input "$tmp/seg.csv" --rate-hz 200 --json)
# The run's report (what GET /api/v1/runs/{id}/report.html serves): its plots come from the chunk
# summaries (SampleReader::decimate), so a long run is never loaded whole.
read -r html_s html_mb html_cpu < <(measure "$F" export --run 1 --db "$db" --format html --out "$tmp/report.html")
h5_bytes=$(stat -c %s "$tmp/run.h5")
csv_bytes=$(stat -c %s "$tmp/seg.csv")
db_bytes=$(stat -c %s "$db")
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg) (wall times on a loaded machine: compare the CPU times)"
python3 - "$h5_s" "$h5_mb" "$csv_s" "$csv_mb" "$allan_s" "$allan_mb" "$h5_bytes" "$csv_bytes" "$db_bytes" \
  "$h5_cpu" "$csv_cpu" "$allan_cpu" "$html_s" "$html_mb" "$html_cpu" <<'PY'
import sys
h5_s, h5_mb, csv_s, csv_mb, allan_s, allan_mb = map(float, sys.argv[1:7])
h5_b, csv_b, db_b = map(int, sys.argv[7:10])
h5_cpu, csv_cpu, allan_cpu = map(float, sys.argv[10:13])
html_s, html_mb, html_cpu = map(float, sys.argv[13:16])
mb = 1e6
print(f"hdf5 export, whole run: {h5_s:.2f} s wall ({h5_cpu:.2f} s CPU), peak RSS {h5_mb:.0f} MB, {h5_b / mb:.1f} MB "
      f"(target 3 s: ratio {h5_s / 3:.2f}; size / CSV {h5_b / csv_b:.3f}, target 0.2: ratio {h5_b / csv_b / 0.2:.2f}; "
      f"the database {db_b / mb:.1f} MB)")
print(f"csv export, the segment: {csv_s:.2f} s wall ({csv_cpu:.2f} s CPU), peak RSS {csv_mb:.0f} MB, {csv_b / mb:.1f} MB "
      f"(before: 6.8 s; {6.8 / csv_s:.1f}x faster, target 3x: ratio {3 / (6.8 / csv_s):.2f})")
print(f"analyze allan --input the CSV: {allan_s:.2f} s wall ({allan_cpu:.2f} s CPU), peak RSS {allan_mb:.0f} MB")
print(f"html report of the whole run: {html_s:.2f} s wall ({html_cpu:.2f} s CPU), peak RSS {html_mb:.0f} MB "
      f"(plots decimated from the chunk summaries: the run is not loaded)")
PY
