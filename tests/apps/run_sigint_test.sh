#!/usr/bin/env bash
# CTest: SIGINT during `sphere_sim run --realtime` stops the run cleanly — exit 1 (not finished),
# telemetry flushed and closed (every line complete), summary.json written.
# Usage: run_sigint_test.sh SPHERE_SIM SOURCE_DIR
set -euo pipefail
sim="$1"; src="$2"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
"$sim" run "$src/tests/data/exec_rt.yaml" --realtime --quiet --out "$out" > "$out/stdout.txt" 2>&1 &
pid=$!
sleep 3
kill -INT "$pid"
set +e
wait "$pid"
rc=$?
set -e
[ "$rc" = 1 ] || { echo "exit code $rc, expected 1"; cat "$out/stdout.txt"; exit 1; }
test -s "$out/summary.json" || { echo "no summary.json"; exit 1; }
csv="$out/sphere1_test1_1.csv"
test -s "$csv" || { echo "no telemetry"; exit 1; }
[ "$(tail -c 1 "$csv" | od -An -tx1 | tr -d ' ')" = "0a" ] || { echo "last line not terminated"; exit 1; }
fields=$(head -1 "$csv" | awk -F, '{print NF}')
awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' "$csv" || { echo "incomplete lines"; exit 1; }
[ "$(wc -l < "$csv")" -gt 10 ] || { echo "too few records"; exit 1; }
echo "sigint test passed"
