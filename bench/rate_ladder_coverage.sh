#!/usr/bin/env bash
# Coverage of the rate ladder's standard errors on the virtual rig's four-unit batch
# (docs/methods/ground.md "The engine records the encoder"): N runs of
#   fogrig demo --procedure acceptance (test/data/batch-acceptance-sheet.json, 2 and 10 °/s, 10 s per
#   segment, units SIM-0001..4, SIM-0003/4 with a gyro-2 scale factor of 3000 / 1000 ppm)
# then, per parameter, the errors against the truth columns (the simulator's truth fills them;
# it is never an input of the pipeline): the fractions beyond 2, 3 and 5 standard errors, the
# mean and spread of the errors and the mean stated SE. Gaussian, honest errors give 4.6 % / 0.3 % / 0.
# Usage: bench/rate_ladder_coverage.sh [build dir, default build/release] [runs, default 30]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
runs=${2:-30}
fogrig="$build/app/fogrig"
source bench/common.sh
cat > "$tmp/batch.json" <<'EOF'
{"units": [{"serial": "SIM-0002"},
           {"serial": "SIM-0003", "gyros": [{}, {"sf_ppm": 3000}, {}, {}]},
           {"serial": "SIM-0004", "gyros": [{}, {"sf_ppm": 1000}, {}, {}]}]}
EOF
for i in $(seq 1 "$runs"); do
  "$fogrig" demo --procedure acceptance --param spec=test/data/batch-acceptance-sheet.json \
    --param multiposition.positions=4 --param multiposition.dwell_s=20 \
    --param rate-ladder.rates_dps=2,10 --param rate-ladder.dwell_s=10 \
    --sim-config "$tmp/batch.json" --db "$tmp/b$i.db" --port 0 --quiet --exit > "$tmp/o$i.log" 2>&1 || true
done
python3 - "$tmp" "$runs" <<'EOF'
import json, math, sqlite3, sys
from collections import defaultdict
tmp, runs = sys.argv[1], int(sys.argv[2])
err = defaultdict(list)
missing = 0
for i in range(1, runs + 1):
    db = sqlite3.connect(f"{tmp}/b{i}.db")
    rows = db.execute("SELECT result FROM results WHERE pipeline = 'rate-ladder'").fetchall()
    if not rows:
        missing += 1
    for (r,) in rows:
        for p in json.loads(r)["parameters"]:
            if p.get("error") is not None and p.get("std_error"):
                err[p["name"]].append((p["error"], p["std_error"]))
print(f"rate ladder, four-unit batch: {runs} runs ({missing} without a rate-ladder result)")
print(f"{'parameter':<12} {'n':>4} {'>2 SE':>7} {'>3 SE':>7} {'>5 SE':>6} {'mean err':>9} {'sd err':>7} {'mean SE':>8}")
for name in sorted(err):
    v = err[name]
    z = [abs(e / s) for e, s in v]
    e = [x for x, _ in v]
    m = sum(e) / len(e)
    sd = math.sqrt(sum((x - m) ** 2 for x in e) / len(e))
    print(f"{name:<12} {len(v):>4} {sum(a > 2 for a in z) / len(z):>7.1%} {sum(a > 3 for a in z) / len(z):>7.1%} "
          f"{sum(a > 5 for a in z):>6} {m:>9.2f} {sd:>7.2f} {sum(s for _, s in v) / len(v):>8.2f}")
EOF
