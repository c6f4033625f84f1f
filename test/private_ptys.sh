#!/usr/bin/env bash
# Runs a test command (the browser and load tests) with pseudo-terminals of its own, as
# test/private_ptys.cpp does for the gtest executables (it says why): in a mount namespace with
# a private devpts instance when this may (CAP_SYS_ADMIN), else under an exclusive flock on
# /tmp/fogrig-test-ptys.lock. FOGRIG_SHARED_PTYS=1 runs the command as it is.
# Usage: test/private_ptys.sh COMMAND [ARG...]
set -euo pipefail
if [[ ${FOGRIG_SHARED_PTYS:-} == 1 ]]; then
  exec "$@"
fi
if [[ ${1:-} == --inside ]]; then
  shift
  if mount -t devpts -o newinstance,ptmxmode=0666,mode=0620 devpts /dev/pts 2>/dev/null &&
    mount --bind /dev/pts/ptmx /dev/ptmx 2>/dev/null; then
    exec "$@"
  fi
  exec flock /tmp/fogrig-test-ptys.lock "$@"
fi
if unshare --mount --propagation private true 2>/dev/null; then
  exec unshare --mount --propagation private -- "$0" --inside "$@"
fi
exec flock /tmp/fogrig-test-ptys.lock "$@"
