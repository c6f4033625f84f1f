#!/usr/bin/env bash
# Issue 20's load path: `fogrig analyze noise --run` of a 10 h noise run (7.2 M samples of 4
# gyros) from SQLite — wall time and peak RSS against the targets (≤ 1.0 s, ≤ 300 MB) and against
# allantools' compute alone on the same data in memory (about 3.8 s for the octave ADEV of the 4
# channels; allantools is not a Debian package, so its figure is the one measured when the issue
# was filed). The median of 3 runs; on a shared machine the CPU time (user + sys) is the steadier
# figure. Second part, when a third argument is given: `fogrig analyze ground-calibration --run` of
# the library's 18 h ground-calibration run against its targets (≤ 2 s, ≤ 500 MB); the argument is
# a DB holding that run (its latest ground-calibration run is taken), or `make` to make one with
# `fogrig demo` (about 100 s). Usage: bench/analysis_bench.sh [build dir, default build/release]
# [DB with the 10 h noise run as run 1; default: made with `fogrig demo` (about 50 s) in a
# temporary directory] [ground-calibration DB | make]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
db=${2:-}
gc_db=${3:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [[ -z $db ]]; then
  db=$tmp/noise10h.db
  "$build/app/fogrig" demo --procedure noise --param duration_s=36000 --speed max --exit --port 0 --db "$db" --quiet
fi
for i in 1 2 3; do
  /usr/bin/time -f "%e %U %S %M" -o "$tmp/t$i" "$build/app/fogrig" analyze noise --run 1 --db "$db" --no-store >/dev/null
done
python3 - "$tmp" t <<'PY'
import statistics, sys
rows = [list(map(float, open(f"{sys.argv[1]}/{sys.argv[2]}{i}").read().split())) for i in (1, 2, 3)]
wall = statistics.median(r[0] for r in rows)
cpu = statistics.median(r[1] + r[2] for r in rows)
rss = statistics.median(r[3] for r in rows) / 1024
print(f"analyze noise, 10 h run from SQLite: wall {wall:.2f} s (target 1.0 s: ratio {wall / 1.0:.2f}), "
      f"CPU {cpu:.2f} s, peak RSS {rss:.0f} MB (target 300 MB: ratio {rss / 300:.2f}); "
      f"allantools' compute alone ~3.8 s: {3.8 / wall:.1f}x faster (aim >= 3x)")
PY
[[ -z $gc_db ]] && exit 0
if [[ $gc_db == make ]]; then
  gc_db=$tmp/ground18h.db
  "$build/app/fogrig" demo --procedure ground-calibration --speed max --exit --port 0 --db "$gc_db" --quiet >/dev/null
fi
gc_run=$(python3 -c 'import sqlite3, sys
r = sqlite3.connect(sys.argv[1]).execute("select max(id) from runs where procedure = ?", ("ground-calibration",)).fetchone()
print(r[0] or "")' "$gc_db")
[[ -n $gc_run ]] || { echo "no ground-calibration run in $gc_db" >&2; exit 1; }
for i in 1 2 3; do
  /usr/bin/time -f "%e %U %S %M" -o "$tmp/g$i" "$build/app/fogrig" analyze ground-calibration --run "$gc_run" --db "$gc_db" --no-store >/dev/null
done
python3 - "$tmp" g <<'PY'
import statistics, sys
rows = [list(map(float, open(f"{sys.argv[1]}/{sys.argv[2]}{i}").read().split())) for i in (1, 2, 3)]
wall = statistics.median(r[0] for r in rows)
cpu = statistics.median(r[1] + r[2] for r in rows)
rss = statistics.median(r[3] for r in rows) / 1024
print(f"analyze ground-calibration, 18 h run from SQLite: wall {wall:.2f} s (target 2.0 s: ratio {wall / 2.0:.2f}), "
      f"CPU {cpu:.2f} s, peak RSS {rss:.0f} MB (target 500 MB: ratio {rss / 500:.2f})")
PY
