#!/usr/bin/env python3
"""Time-history plots of spheres telemetry (docs/DESIGN.md §9).

    python3 apps/plot_telemetry.py OUT_DIR [--output PLOTS_DIR]

Reads the telemetry files OUT_DIR/summary.json lists (the sphere<S>_test<T>_<n>.csv this run of
`sphere_sim run` or `sphere_hil run` wrote: never a stale or foreign file lying in the folder) and
writes, per file, one PNG with four panels: position vs target, attitude error, estimation error
(when the true state is logged, i.e. in simulation) and thruster firings. A problem is one line
"error: ..." and exit code 2. Uses only the standard library and matplotlib (Debian's
python3-matplotlib).
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    text = {"phase"}  # the housekeeping phase is a word; every other column is a number
    cols = {k: [] for k in rows[0].keys()}
    for r in rows:
        for k, v in r.items():
            if k in text:
                cols[k].append(v)
            else:
                cols[k].append(float(v) if v not in ("", None) else math.nan)
    return cols


def attitude_error_deg(c):
    # Rotation angle of the error quaternion err_q (find_error, B.3.6): 2 acos |q4|.
    return [math.degrees(2.0 * math.acos(min(1.0, abs(q4)))) for q4 in c["err_q4"]]


def estimation_error_mm(c):
    out = []
    for i in range(len(c["time"])):
        d = [c["est_" + a][i] - c["true_" + a][i] for a in ("x", "y", "z")]
        out.append(1000.0 * math.sqrt(sum(x * x for x in d)))
    return out


def plot_file(path, out_dir):
    c = read_csv(path)
    if not c:
        return None
    t = c["time"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 12), sharex=True)
    for axis, color in zip(("x", "y", "z"), ("tab:red", "tab:green", "tab:blue")):
        ax[0].plot(t, c["est_" + axis], color=color, label=f"{axis} estimated")
        ax[0].plot(t, c["tgt_" + axis], color=color, linestyle="--", label=f"{axis} target")
    ax[0].set_ylabel("position [m]")
    ax[0].legend(ncol=3, fontsize=8)
    ax[1].plot(t, attitude_error_deg(c), color="tab:purple")
    ax[1].set_ylabel("attitude error [deg]")
    if not all(math.isnan(x) for x in c["true_x"]):
        ax[2].plot(t, estimation_error_mm(c), color="tab:orange")
    ax[2].set_ylabel("estimation error |r̂ − r| [mm]")
    for j in range(1, 13):
        on = c[f"on{j}"]
        ax[3].fill_between(t, j - 0.4, [j - 0.4 + 0.8 * min(1.0, x / max(1.0, max(on))) for x in on],
                           step="post", color="tab:gray")
    ax[3].set_ylabel("thruster (on-time)")
    ax[3].set_yticks(range(1, 13))
    ax[3].set_xlabel("test-bed time [s]")
    fig.suptitle(os.path.basename(path))
    fig.tight_layout()
    png = os.path.join(out_dir, os.path.splitext(os.path.basename(path))[0] + ".png")
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return png


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir", help="folder written by sphere_sim run --out")
    p.add_argument("--output", help="where to write the PNGs (default: RUN_DIR/plots)")
    a = p.parse_args(argv)
    summary_path = os.path.join(a.run_dir, "summary.json")
    try:
        with open(summary_path) as f:
            listed = json.load(f).get("telemetry_files", [])
    except OSError as e:
        print(f"error: {summary_path}: {e.strerror} (no telemetry files: plot a folder written by "
              f"sphere_sim run --out)", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"error: {summary_path}: not a summary ({e})", file=sys.stderr)
        return 2
    # The run wrote them into this folder; it may have named it relative to another directory.
    files = [os.path.join(a.run_dir, os.path.basename(f)) for f in listed]
    if not files:
        print(f"error: {summary_path} lists no telemetry files", file=sys.stderr)
        return 2
    out = a.output or os.path.join(a.run_dir, "plots")
    try:
        os.makedirs(out, exist_ok=True)
        for f in files:
            png = plot_file(f, out)
            if png:
                print(png)
    except OSError as e:
        print(f"error: {e.filename}: {e.strerror}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
