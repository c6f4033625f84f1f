#!/usr/bin/env bash
# Build times (README "Build times"): builds presets in a fresh clone of HEAD with a throwaway
# compiler cache, twice: cold (empty ccache) then warm (a second clone on the cache the cold
# build filled, as a second `scripts/test` on the same machine). For each build: wall time,
# user+sys CPU time (on a shared machine the CPU time / nproc is the figure to compare: the
# 2-core wall time of an unloaded machine), the load average before and after, and the sizes
# of fogrig and fogrigd. With `demo`, the time of `scripts/demo --exit` to the demo's summary.
#
# Usage: bench/build_time.sh [--no-warm] [--no-ccache] [-DVAR=VALUE...] STEP...
#   STEP: a build preset (ci, asan, tsan, fuzz, release), `demo` (scripts/demo --exit from
#         nothing: the two programs and the operator page), or `tidy` (scripts/check-tidy).
#   -D...: configure options for every build, e.g. -DFOGRIG_UNITY=OFF -DFOGRIG_PCH=OFF for
#          the build as it was before unity builds and precompiled headers.
#   --no-ccache: no compiler cache at all (CCACHE_DISABLE), cold only.
# e.g. bench/build_time.sh demo ci          # the figures of the README
#      bench/build_time.sh -DFOGRIG_UNITY=OFF -DFOGRIG_PCH=OFF ci
# Results: one line per build on stdout, and the logs under $FOGRIG_BT_DIR (default: a temp dir,
# kept). Needs the dependencies (scripts/install-deps) and the npm cache of the operator page.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
warm=1
ccache_on=1
defs=()
steps=()
for a in "$@"; do
  case "$a" in
    --no-warm) warm=0 ;;
    --no-ccache) ccache_on=0; warm=0 ;;
    -D*) defs+=("$a") ;;
    -*) echo "build_time.sh: unknown option $a" >&2; exit 2 ;;
    *) steps+=("$a") ;;
  esac
done
((${#steps[@]})) || { echo "usage: bench/build_time.sh [--no-warm] [--no-ccache] [-D...] STEP..." >&2; exit 2; }
out=${FOGRIG_BT_DIR:-$(mktemp -d /tmp/fogrig-build-time.XXXXXX)}
mkdir -p "$out"
cache="$out/ccache"
rm -rf "$cache"
echo "# build times: $(git rev-parse --short HEAD)${defs[*]:+ ${defs[*]}}, $(nproc) cores, logs in $out"

# One measured command: prints STEP PASS wall CPU load sizes.
measure() {
  local step=$1 pass=$2 clone=$3
  shift 3
  local load0 t log="$out/$step.$pass.log"
  load0=$(cut -d' ' -f1-3 /proc/loadavg)
  if ! /usr/bin/time -f "%e %U %S" -o "$out/time" "$@" >"$log" 2>&1; then
    echo "build_time.sh: $step ($pass) failed, see $log" >&2
    tail -20 "$log" >&2
    exit 1
  fi
  read -r t_wall t_user t_sys <"$out/time"
  local sizes="" dir=$step
  [[ $step == ci || $step == demo ]] && dir=release  # the ci preset builds into build/release
  for bin in fogrig fogrigd; do
    local f="$clone/build/$dir/app/$bin"
    [[ -f $f ]] && sizes+=" $bin $(($(stat -c %s "$f") / 1048576)) MB"
  done
  python3 - "$step" "$pass" "$t_wall" "$t_user" "$t_sys" "$load0" "$(cut -d' ' -f1-3 /proc/loadavg)" "$(nproc)" "$sizes" <<'EOF'
import sys
step, pas, wall, user, sys_, l0, l1, n, sizes = sys.argv[1:]
cpu = float(user) + float(sys_)
print(f"{step:6} {pas:4}: wall {float(wall)/60:5.1f} min, CPU {cpu/60:5.1f} min (user+sys; /{n} cores = "
      f"{cpu/int(n)/60:4.1f} min), load {l0} -> {l1};{sizes}")
EOF
}

run_pass() {
  local pass=$1 clone="$out/clone-$1"
  rm -rf "$clone"
  git clone -q --no-hardlinks "$src" "$clone"
  # The operator page's node_modules come from npm's cache (--prefer-offline), as on any
  # machine that has built it once; the C++ build is what is measured.
  if ((ccache_on)); then
    export CCACHE_DIR="$cache"
    unset CCACHE_DISABLE
  else
    export CCACHE_DISABLE=1
  fi
  local step
  for step in "${steps[@]}"; do
    case "$step" in
      demo)
        # What a newcomer runs: scripts/demo, to the summary (--exit ends there).
        if ((${#defs[@]})); then (cd "$clone" && cmake --preset ci "${defs[@]}" >/dev/null); fi
        measure demo "$pass" "$clone" bash -c "cd '$clone' && scripts/demo --exit --port 0 --db '$out/demo-$pass.db'"
        ;;
      tidy)
        measure tidy "$pass" "$clone" "$clone/scripts/check-tidy"
        ;;
      *)
        (cd "$clone" && cmake --preset "$step" "${defs[@]}" >/dev/null)
        measure "$step" "$pass" "$clone" bash -c "cd '$clone' && scripts/build '$step'"
        ;;
    esac
  done
  ((ccache_on)) && CCACHE_DIR="$cache" ccache -s | grep -E "^ +Hits|^ +Misses" | tr -s ' ' | sed "s/^/# $pass ccache:/"
  return 0
}

run_pass cold
((warm)) && run_pass warm
exit 0
