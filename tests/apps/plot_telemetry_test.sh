#!/usr/bin/env bash
# CTest: `sphere_sim run` writes telemetry and summary.json; apps/plot_telemetry.py turns the
# telemetry into PNG plots. Usage: plot_telemetry_test.sh SPHERE_SIM SOURCE_DIR
set -euo pipefail
sim="$1"; src="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
out="$tmp/run"
"$sim" run "$src/tests/data/exec_hold.yaml" --out "$out" --quiet > "$tmp/stdout.txt"
test -s "$out/summary.json" || { echo "no summary.json"; exit 1; }
ls "$out"/sphere1_test1_1.csv > /dev/null || { echo "no telemetry CSV"; exit 1; }
head -1 "$out/sphere1_test1_1.csv" | grep -q "^time,command_ms,sphere,test,maneuver" || { echo "bad CSV header"; exit 1; }
# A stale CSV of another run in the folder is not plotted: only what summary.json lists is.
cp "$out/sphere1_test1_1.csv" "$out/sphere2_test1_1.csv"
/usr/bin/python3 "$src/apps/plot_telemetry.py" "$out" > "$tmp/plots.txt"
png="$out/plots/sphere1_test1_1.png"
[ "$(wc -l < "$tmp/plots.txt")" = 1 ] || { echo "plotted more than the run's one file:"; cat "$tmp/plots.txt"; exit 1; }
test ! -e "$out/plots/sphere2_test1_1.png" || { echo "plotted a stale file"; exit 1; }
test -s "$png" || { echo "no plot"; exit 1; }
# PNG signature: 89 50 4E 47
[ "$(head -c 4 "$png" | od -An -tx1 | tr -d ' \n')" = "89504e47" ] || { echo "not a PNG"; exit 1; }
# A folder without summary.json is a clear error with exit 2.
mkdir "$tmp/empty"
set +e
/usr/bin/python3 "$src/apps/plot_telemetry.py" "$tmp/empty" 2> "$tmp/err.txt"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q "^error: .*summary.json.*no telemetry files" "$tmp/err.txt" || { echo "empty folder not rejected (rc $rc)"; cat "$tmp/err.txt"; exit 1; }
echo "plot test passed"
