"""apps/examples/gain_sweep.py, with few seeds: its table of runs, its plot, and the physics it
shows (a stiffer follower tracks the circle better)."""
import csv
import os
import pathlib
import subprocess
import sys

SOURCE = pathlib.Path(os.environ["SPHERES_SOURCE_DIR"])
GAIN = "spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos"


def test_the_sweep_writes_its_table_and_plot(tmp_path):
    r = subprocess.run([sys.executable, str(SOURCE / "apps/examples/gain_sweep.py"), "--seeds", "4", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    with open(tmp_path / "gain_sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6 * 4
    assert sorted({float(x[GAIN]) for x in rows}) == [0.0, 0.4, 0.8, 1.2, 1.6, 2.0]
    assert sorted(int(x["seed"]) for x in rows if float(x[GAIN]) == 0.8) == [1, 2, 3, 4]
    mean = {g: sum(float(x["circle_error_m"]) for x in rows if float(x[GAIN]) == g) / 4 for g in (0.0, 2.0)}
    assert mean[2.0] < 0.5 * mean[0.0]
    png = (tmp_path / "gain_sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    assert "gain_pos  2.0 N/m" in r.stdout
