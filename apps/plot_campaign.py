#!/usr/bin/env python3
"""Plot of a fault campaign (`sphere_sim campaign` / `sphere_sim merge`).

Reads DIR/results.csv and writes DIR/campaign.png: per fault, the share of runs of each outcome
(completed, aborted safely, did not finish, left the volume, collided, estimator diverged) as a
stacked bar, and beside it the detection times of the runs whose fault the executive detected.
Uses Debian's matplotlib (run with /usr/bin/python3) and the standard library's csv.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

OUTCOMES = ["completed", "aborted safely", "did not finish", "left the volume", "collided", "estimator diverged", "error"]
COLOURS = ["tab:green", "tab:blue", "tab:gray", "tab:orange", "tab:red", "tab:purple", "black"]


def main(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    faults = []
    for r in rows:
        if r["fault"] not in faults:
            faults.append(r["fault"])
    fig, (bars, times) = plt.subplots(1, 2, figsize=(12, 0.5 * len(faults) + 2), gridspec_kw={"width_ratios": [2, 1]})
    left = [0.0] * len(faults)
    for outcome, colour in zip(OUTCOMES, COLOURS):
        share = []
        for k, name in enumerate(faults):
            runs = [r for r in rows if r["fault"] == name]
            share.append(sum(1 for r in runs if r["outcome"] == outcome) / max(1, len(runs)))
        if any(share):
            bars.barh(range(len(faults)), share, left=left, color=colour, label=outcome)
            left = [a + b for a, b in zip(left, share)]
    bars.set_yticks(range(len(faults)))
    bars.set_yticklabels(faults)
    bars.invert_yaxis()
    bars.set_xlim(0, 1)
    bars.set_xlabel("share of runs")
    bars.legend(loc="lower right", fontsize="small")
    for k, name in enumerate(faults):
        t = [float(r["detection_time_s"]) for r in rows if r["fault"] == name and r["detection_time_s"]]
        if t:
            times.plot(t, [k] * len(t), "|", color="tab:blue", markersize=12)
    times.set_yticks(range(len(faults)))
    times.set_yticklabels([])
    times.set_ylim(len(faults) - 0.5, -0.5)
    times.set_xlabel("detection time after the fault [s]")
    fig.suptitle("fault campaign: %d runs" % len(rows))
    fig.tight_layout()
    fig.savefig(os.path.join(os.path.dirname(os.path.abspath(path)), "campaign.png"), dpi=100)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot_campaign.py DIR/results.csv")
    main(sys.argv[1])
