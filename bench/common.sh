# Shared by the bench scripts that start fogrig processes (source it after `cd` to the checkout):
# a temp dir $tmp and a pid list $pids, both cleaned up at exit, and first_json_line.
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

# Waits until file $1 has a line starting with "{" and prints it.
first_json_line() {
  for _ in $(seq 1 600); do
    if line=$(grep -m1 '^{' "$1" 2>/dev/null); then
      echo "$line"
      return 0
    fi
    sleep 0.05
  done
  echo "no JSON line in $1" >&2
  cat "$1" >&2
  return 1
}
