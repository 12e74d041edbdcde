#!/usr/bin/env bash
# CTest: SIGINT during `sphere_sim run --realtime` stops the run cleanly — exit 130 (128 + SIGINT),
# telemetry flushed and closed (every line complete), summary.json written and saying so.
# Usage: run_sigint_test.sh SPHERE_SIM SOURCE_DIR
set -euo pipefail
sim="$1"; src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
out="$tmp/run"
"$sim" run "$src/tests/data/exec_rt.yaml" --realtime --quiet --out "$out" > "$tmp/stdout.txt" 2>&1 &
pid=$!
sleep 3
kill -INT "$pid"
set +e
wait "$pid"
rc=$?
set -e
[ "$rc" = 130 ] || { echo "exit code $rc, expected 130"; cat "$tmp/stdout.txt"; exit 1; }
test -s "$out/summary.json" || { echo "no summary.json"; exit 1; }
/usr/bin/python3 - "$out/summary.json" <<'PY' || { echo "summary.json does not say the run was interrupted"; exit 1; }
import json, sys
r = json.load(open(sys.argv[1]))["run"]
assert r["interrupted"] is True and r["interrupt_reason"] == "SIGINT" and r["exit_code"] == 130, r
PY
grep -q "interrupted by SIGINT" "$tmp/stdout.txt" || { echo "no interruption message"; exit 1; }
csv="$out/sphere1_test1_1.csv"
test -s "$csv" || { echo "no telemetry"; exit 1; }
[ "$(tail -c 1 "$csv" | od -An -tx1 | tr -d ' ')" = "0a" ] || { echo "last line not terminated"; exit 1; }
fields=$(head -1 "$csv" | awk -F, '{print NF}')
awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' "$csv" || { echo "incomplete lines"; exit 1; }
[ "$(wc -l < "$csv")" -gt 10 ] || { echo "too few records"; exit 1; }
echo "sigint test passed"
