"""spheres.campaign: many runs of one table (seeds x a grid of overrides) on Dask.

Each run is one spheres.run in a Dask worker process; by default a local cluster on 127.0.0.1 with
one single-threaded worker per core and no dashboard; any dask.distributed.Client (a cluster of
machines that can import spheres) when given. A row per run: its index, the grid's values, the
seed, the outcome and the summary's figures per sphere. Runs are deterministic by seed, so the
rows do not depend on the number of workers or on where a run was flown; wall-clock figures are
left out of them for that reason.
"""
import itertools
import os
from collections.abc import Mapping

OUTCOMES = {0: "success", 1: "failed", 2: "error"}

# Figures of a sphere's summary entry copied into a row as "sphere<N>.<figure>".
SPHERE_FIGURES = ("tests_completed", "maneuvers_run", "final_position_error_m", "final_attitude_error_deg",
                  "estimation_position_rms_m", "estimation_attitude_rms_deg", "propellant_used_kg",
                  "propellant_thruster_seconds", "left_volume", "estimator_diverged", "reacquisitions")


def _tracking_error(sphere):
    """Mean |target - true position| over the sphere's flown maneuvers, weighted by their durations."""
    tr = sphere.get("tracking") or []
    total = sum(t["duration_s"] for t in tr)
    if total <= 0:
        return float("nan")
    return sum(t["mean_position_error_m"] * t["duration_s"] for t in tr) / total


def row_of(summary):
    """The figures of one run's summary (a dict as summary.json) as a flat dict."""
    r = summary["run"]
    row = {"outcome": "interrupted" if r["exit_code"] >= 128 else OUTCOMES.get(r["exit_code"], "error"),
           "exit_code": r["exit_code"], "sim_seconds": r["sim_seconds"],
           "failures": "; ".join(r.get("failures", [])), "error": r.get("error") or ""}
    for s in summary["spheres"]:
        for k in SPHERE_FIGURES:
            v = s.get(k)
            row[f"sphere{s['id']}.{k}"] = float("nan") if v is None else v
        row[f"sphere{s['id']}.tracking_error_m"] = _tracking_error(s)
    return row


def _run_one(spec):
    """One run of a campaign (in a worker): returns its row."""
    import spheres  # the worker's own import (spawned processes)
    out = spec["out"]
    r = spheres.run(spec["table"], seed=spec["seed"], out=out, overrides=spec["overrides"],
                    telemetry_rate=spec["telemetry_rate"])
    row = {"run": spec["index"], **spec["params"], "seed": spec["seed"], **row_of(r.summary)}
    if spec["figures"] is not None:
        extra = spec["figures"](r)
        if not isinstance(extra, dict):
            raise TypeError(f"figures: expected a dict of columns, got {type(extra).__name__}")
        row.update(extra)
    if out is not None:
        row["directory"] = out
    return row


def runs(table, seeds, grid=None, overrides=None, out=None, telemetry_rate=None, figures=None):
    """The campaign's runs, in order: every combination of the grid's values (the first key path
    varies slowest) with every seed."""
    from . import table_path
    grid = dict(grid or {})
    for k, v in grid.items():
        if not isinstance(k, str):
            raise TypeError(f"grid: every key is a key path (str), got {k!r}")
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise TypeError(f"grid[{k!r}]: a list of values")
    keys = list(grid)
    values = [list(grid[k]) for k in keys]
    for k, v in zip(keys, values):
        if not v:
            raise ValueError(f"grid[{k!r}]: no values")
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds: at least one")
    path = os.path.abspath(table_path(table))
    specs = []
    for combo in itertools.product(*values):
        params = dict(zip(keys, combo))
        for seed in seeds:
            i = len(specs)
            specs.append({"index": i, "table": path, "seed": int(seed), "params": params,
                          "overrides": {**(overrides or {}), **params}, "telemetry_rate": telemetry_rate,
                          "figures": figures,
                          "out": None if out is None else os.path.join(os.fspath(out), f"run{i:04d}")})
    return specs


def campaign(table, seeds=(1,), grid=None, client=None, out=None, overrides=None, telemetry_rate=None, workers=None,
             figures=None):
    """Flies `table` once per seed and combination of the grid's values; returns a pandas DataFrame
    with one row per run (columns: run, the grid's key paths, seed, outcome, exit_code, sim_seconds,
    failures, error, sphere<N>.<figure> ..., and directory when `out` is given).

    grid: {key path: [values]}; overrides: values every run has. client: a dask.distributed.Client;
    None: a local cluster of `workers` processes (default: every core) on 127.0.0.1, closed after.
    out: a folder for the runs' folders (run0000, run0001, ...); None: the runs' files are removed.
    figures: a function of a run's Result, called in the worker, that returns further columns
    (a dict), e.g. from the run's telemetry.
    Every override is checked before anything is sent to a worker (TableError)."""
    import pandas as pd
    from . import validate

    if grid is not None and not isinstance(grid, Mapping):
        raise TypeError("grid: a dict {key path: [values]}")
    specs = runs(table, seeds, grid, overrides, out, telemetry_rate, figures)
    checked = set()
    for s in specs:  # a bad key path or value fails here, once, not in every worker
        key = repr(sorted(s["params"].items(), key=lambda kv: kv[0]))
        if key not in checked:
            validate(s["table"], s["overrides"])
            checked.add(key)
    if out is not None:
        os.makedirs(os.fspath(out), exist_ok=True)
    own = client is None
    cluster = None
    if own:
        from distributed import Client, LocalCluster
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               host="127.0.0.1",
                               # the scheduler's and the workers' HTTP servers: on 127.0.0.1 too
                               # (left unset, Dask binds them to every interface)
                               dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0")
        client = Client(cluster)
    try:
        futures = client.map(_run_one, specs, pure=False)
        rows = client.gather(futures)
    finally:
        if own:
            client.close()
            cluster.close()
    rows.sort(key=lambda r: r["run"])
    return pd.DataFrame(rows)
