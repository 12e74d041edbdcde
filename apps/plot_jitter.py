#!/usr/bin/env python3
"""Plots of one load of `sphere_sim bench jitter --plots DIR`.

Reads DIR/jitter_<load>.json (written by the bench) and writes next to it:
  jitter_<load>_histogram.png   wake-up lateness histogram of each flight task, log-scale counts,
                                with cyclictest's histogram of the same seconds overlaid;
  jitter_<load>_timeseries.png  every propulsion tick's lateness against time, so the host's
                                stalls show where they fell.
Uses Debian's matplotlib (run with /usr/bin/python3).
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TASKS = ["propulsion", "pads", "control", "background"]


def stairs(ax, hist, **kw):
    lower, count = hist["lower_us"], hist["count"]
    if not lower:
        return
    # Bins are 1 µs wide below 1 ms and 100 µs above (cyclictest: 1 µs throughout): normalise
    # to counts per µs so the two resolutions read on one axis.
    xs, ys = [], []
    cyclic = "cyclic" in kw.get("label", "")
    for x, c in zip(lower, count):
        width = 1.0 if (x < 1000 or cyclic) else 100.0
        # one flat segment per non-empty bin, closed to the floor on both sides
        xs += [max(x, 0.5), max(x, 0.5), x + width, x + width, float("nan")]
        ys += [1e-3, c / width, c / width, 1e-3, float("nan")]
    ax.plot(xs, ys, **kw)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", help="jitter_<load>.json from sphere_sim bench jitter --plots")
    ap.add_argument("--out", help="output directory (default: the data file's)")
    a = ap.parse_args()
    try:
        with open(a.data) as f:
            d = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"plot_jitter: {a.data}: {e}")
    fig_ = d["figures"]
    load = fig_["load"]
    out = a.out or os.path.dirname(os.path.abspath(a.data))
    title = f"load {load}, {fig_['seconds']:g} s, policy {fig_['policy']}" + (" (degraded)" if fig_["degraded"] else "")

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, task in zip(axes.flat, TASKS):
        stairs(ax, d["histograms"][task], label=task, color="C0")
        stairs(ax, d["histograms"]["cyclictest"], label="cyclictest (same run)", color="C3", alpha=0.6)
        t = fig_["tasks"][task]
        ax.set_title(f"{task}: p50 {t['p50_us']:.0f} µs, p99 {t['p99_us']:.0f} µs, p99.9 {t['p999_us']:.0f} µs")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(bottom=1e-2)
        ax.axvline(1000, color="grey", lw=0.8, ls="--")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("wake-up lateness [µs]")
    for ax in axes[:, 0]:
        ax.set_ylabel("jobs per µs of lateness")
    fig.suptitle(title)
    fig.tight_layout()
    hist_png = os.path.join(out, f"jitter_{load}_histogram.png")
    fig.savefig(hist_png, dpi=110)
    plt.close(fig)

    tr = d["trace"]
    fig, ax = plt.subplots(figsize=(11, 4))
    t_s = [ms / 1000.0 for ms in tr["release_ms"]]
    late = [max(us, 1) for us in tr["lateness_us"]]
    ax.plot(t_s, late, lw=0.5, color="C0", label="propulsion tick lateness")
    ax.axhline(1000, color="C3", lw=0.8, ls="--", label="1 ms")
    ax.set_yscale("log")
    ax.set_xlabel("time since start [s]")
    ax.set_ylabel("lateness [µs]")
    ax.set_title(title + f": {len(late)} propulsion ticks")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    ts_png = os.path.join(out, f"jitter_{load}_timeseries.png")
    fig.savefig(ts_png, dpi=110)
    plt.close(fig)
    print(hist_png)
    print(ts_png)


if __name__ == "__main__":
    main()
