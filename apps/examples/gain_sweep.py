#!/usr/bin/env python3
"""Example 2's follower position gain swept over seeds, on Dask (spheres.campaign).

The reference's example 2 (Hilstad 2002, Section 4.4.2) compares six follower position gains, one
per 72 s formation circle of a single flight. Here each gain is flown on its own, over many seeds
(one regulate and one circle per run: the table's repeat cut to one pass), so the comparison has
error bars: the plot shows the follower's mean tracking error on the circle against the gain,
with a 95 % bootstrap band of that mean.

    PYTHONPATH=build/python .venv/bin/python apps/examples/gain_sweep.py [--seeds 20] [--out DIR]

Writes DIR/gain_sweep.csv (a row per run) and DIR/gain_sweep.png.
"""
import argparse
import os
import pathlib
import sys
import time

try:
    import spheres
except ImportError:
    sys.exit("gain_sweep: cannot import spheres; build it (cmake/spheres.sh test) and run with "
             "PYTHONPATH=build/python .venv/bin/python apps/examples/gain_sweep.py")

TABLE = "example2_formation"
ONE_PASS = {"spheres[0].tests[0].maneuvers[0].repeat.count": 1,
            "spheres[1].tests[0].maneuvers[0].repeat.count": 1}
# The follower's circle: sphere 2, test 1, second maneuver of the repeat, its position controller.
GAIN = "spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos"
GAINS = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0]  # FIRST_GAIN 0, DELTA_GAIN 0.4, NUM_GAINS 6 (as the table's)


def circle_error(result):
    """The follower's mean |target - true position| on its circle (maneuver 2), from the summary."""
    circle = [t for t in result.sphere(2)["tracking"] if t["maneuver"] == 2]
    return {"circle_error_m": circle[0]["mean_position_error_m"] if circle else float("nan")}


def bootstrap_band(x, rng, level=0.95, resamples=10000):
    """Percentile bootstrap interval of the mean of x."""
    import numpy as np
    means = rng.choice(x, size=(resamples, len(x)), replace=True).mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return lo, hi


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds per gain (default 20)")
    ap.add_argument("--out", default="out/gain_sweep", help="folder for gain_sweep.csv and .png")
    ap.add_argument("--workers", type=int, default=None, help="local Dask workers (default: every core)")
    a = ap.parse_args()
    if a.seeds < 2:
        ap.error("--seeds: at least 2 (a band needs spread)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    df = spheres.campaign(TABLE, seeds=range(1, a.seeds + 1), grid={GAIN: GAINS}, overrides=ONE_PASS,
                          workers=a.workers, figures=circle_error)
    elapsed = time.monotonic() - t0
    df.to_csv(out / "gain_sweep.csv", index=False)

    rng = np.random.default_rng(0)
    gains, means, lows, highs = [], [], [], []
    for g, group in df.groupby(GAIN, sort=True):
        e = 1000.0 * group["circle_error_m"].to_numpy()
        lo, hi = bootstrap_band(e, rng)
        gains.append(g)
        means.append(e.mean())
        lows.append(lo)
        highs.append(hi)
        print(f"gain_pos {g:4.1f} N/m: follower circle error {e.mean():6.1f} mm (95 % band {lo:6.1f} .. {hi:6.1f}), "
              f"{(group['outcome'] == 'success').sum()}/{len(group)} runs succeeded")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.fill_between(gains, lows, highs, alpha=0.3, label="95 % band of the mean (bootstrap)")
    ax.plot(gains, means, "o-", label=f"mean over {a.seeds} seeds")
    ax.set_xlabel("follower position gain gain_pos [N/m]")
    ax.set_ylabel("mean tracking error on the circle [mm]")
    ax.set_title("Example 2: follower gain sweep (Hilstad 2002, 4.4.2)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "gain_sweep.png", dpi=110)
    print(f"{len(df)} runs in {elapsed:.1f} s on {a.workers or os.cpu_count()} workers; "
          f"{out / 'gain_sweep.csv'}, {out / 'gain_sweep.png'}")


if __name__ == "__main__":
    main()
