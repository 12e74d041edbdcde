#!/usr/bin/env bash
# CTest: the output folder of a running `sphere_sim run` is locked — a second
# run into it is refused with exit 2 naming the first one's pid, even with --force — and deleting
# the folder under a running run is not silent: the run ends with exit 2 naming the file it could
# not write. Stops only the process it started, by PID.
# Usage: run_folder_test.sh SPHERE_SIM SOURCE_DIR
set -euo pipefail
sim="$1"; src="$2"
tmp="$(mktemp -d)"
pid=""
cleanup() { [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
out="$tmp/run"
"$sim" run "$src/tests/data/exec_rt.yaml" --realtime --quiet --out "$out" > "$tmp/first.txt" 2>&1 &
pid=$!
for _ in $(seq 100); do [ -e "$out/sphere1_test1_1.csv" ] && break; sleep 0.1; done
test -e "$out/sphere1_test1_1.csv" || { echo "the first run wrote no telemetry"; cat "$tmp/first.txt"; exit 1; }

set +e
"$sim" run "$src/tests/data/exec_hold.yaml" --quiet --force --out "$out" > "$tmp/second.txt" 2>&1
rc=$?
set -e
[ "$rc" = 2 ] || { echo "second run: exit code $rc, expected 2"; cat "$tmp/second.txt"; exit 1; }
grep -q "^error: --out $out: another run is writing into this folder (pid $pid)$" "$tmp/second.txt" \
  || { echo "second run: no lock message"; cat "$tmp/second.txt"; exit 1; }

rm -rf "$out"
kill -INT "$pid"
set +e
wait "$pid"
rc=$?
set -e
pid=""
[ "$rc" = 2 ] || { echo "first run: exit code $rc after its folder was deleted, expected 2"; cat "$tmp/first.txt"; exit 1; }
grep -q "^error: cannot write $out/summary.json: No such file or directory" "$tmp/first.txt" \
  || { echo "first run: the missing file is not named"; cat "$tmp/first.txt"; exit 1; }
echo "run folder test passed"
