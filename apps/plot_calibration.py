#!/usr/bin/env python3
"""Plot a beacon calibration report: python3 apps/plot_calibration.py REPORT_DIR -> REPORT_DIR/calibration.png

Reads report.json written by sphere_calibrate --report: range-residual histograms before (nominal
layout) and after (calibrated), and each beacon's correction with its 1-sigma.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) != 2:
        print("usage: plot_calibration.py REPORT_DIR", file=sys.stderr)
        return 2
    d = argv[1]
    with open(d + "/report.json") as f:
        r = json.load(f)
    h = r["histogram"]
    edges = [h["from_mm"] + i * h["bin_mm"] for i in range(len(h["before"]))]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    a.step(edges, h["before"], where="post", label="before (nominal layout)")
    a.step(edges, h["after"], where="post", label="after (calibrated)")
    a.set_yscale("log")
    a.set_xlabel("range residual [mm]")
    a.set_ylabel("receptions per %.1f mm" % h["bin_mm"])
    a.set_title("residuals: RMS %.2f mm -> %.2f mm" % (1e3 * r["residuals"]["before"]["rms_within_30mm_m"],
                                                      1e3 * r["residuals"]["after"]["rms_within_30mm_m"]))
    a.legend()
    ids = [x["id"] for x in r["beacons"]]
    corr = [1e3 * x["correction_norm_m"] for x in r["beacons"]]
    sig = [1e3 * x["sigma_max_m"] for x in r["beacons"]]
    b.bar([str(i) for i in ids], corr, yerr=sig, capsize=4)
    b.set_xlabel("beacon")
    b.set_ylabel("|calibrated - nominal| [mm] (error bar: 1-sigma)")
    b.set_title("speed of sound %.3f m/s" % r["speed_of_sound"]["calibrated_m_s"])
    fig.tight_layout()
    fig.savefig(d + "/calibration.png", dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
