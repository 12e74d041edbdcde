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
# Wait for what the checks below need, a test under way with rows written (a dozen lines of its
# CSV), rather than a fixed time; give up after 60 s or when the run ends on its own.
csv="$out/sphere1_test1_1.csv"
for _ in $(seq 1200); do
  kill -0 "$pid" 2>/dev/null || { echo "the run ended before it was interrupted"; cat "$tmp/stdout.txt"; exit 1; }
  [ -f "$csv" ] && [ "$(wc -l < "$csv")" -ge 12 ] && break
  sleep 0.05
done
[ -f "$csv" ] && [ "$(wc -l < "$csv")" -ge 12 ] || { kill -KILL "$pid"; echo "no telemetry rows within 60 s"; exit 1; }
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
test -s "$csv" || { echo "no telemetry"; exit 1; }
[ "$(tail -c 1 "$csv" | od -An -tx1 | tr -d ' ')" = "0a" ] || { echo "last line not terminated"; exit 1; }
fields=$(head -1 "$csv" | awk -F, '{print NF}')
awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' "$csv" || { echo "incomplete lines"; exit 1; }
[ "$(wc -l < "$csv")" -gt 10 ] || { echo "too few records"; exit 1; }
echo "sigint test passed"
