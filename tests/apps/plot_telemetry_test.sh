#!/usr/bin/env bash
# CTest: `sphere_sim run` writes telemetry and summary.json; apps/plot_telemetry.py turns the
# telemetry into PNG plots. Usage: plot_telemetry_test.sh SPHERE_SIM SOURCE_DIR
set -euo pipefail
sim="$1"; src="$2"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
"$sim" run "$src/tests/data/exec_hold.yaml" --out "$out" --quiet > "$out/stdout.txt"
test -s "$out/summary.json" || { echo "no summary.json"; exit 1; }
ls "$out"/sphere1_test1_1.csv > /dev/null || { echo "no telemetry CSV"; exit 1; }
head -1 "$out/sphere1_test1_1.csv" | grep -q "^time,command_ms,sphere,test,maneuver" || { echo "bad CSV header"; exit 1; }
/usr/bin/python3 "$src/apps/plot_telemetry.py" "$out" > "$out/plots.txt"
png="$out/plots/sphere1_test1_1.png"
test -s "$png" || { echo "no plot"; exit 1; }
# PNG signature: 89 50 4E 47
[ "$(head -c 4 "$png" | od -An -tx1 | tr -d ' \n')" = "89504e47" ] || { echo "not a PNG"; exit 1; }
# An empty folder is a clear error with exit 2.
mkdir "$out/empty"
set +e
/usr/bin/python3 "$src/apps/plot_telemetry.py" "$out/empty" 2> "$out/err.txt"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q "no telemetry files" "$out/err.txt" || { echo "empty folder not rejected (rc $rc)"; exit 1; }
echo "plot test passed"
