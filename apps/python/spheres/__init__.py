"""spheres: fly SPHERES maneuver tables from Python.

    import spheres
    r = spheres.run("config/tests/example2_formation.yaml", seed=3,
                    overrides={"simulation.duration_limit": 900})
    r.summary["run"]["speedup"]            # summary.json, as a dict
    r.telemetry[2]["err_x"]                # sphere 2's telemetry: a numpy structured array
    spheres.campaign(table, seeds=range(1, 21), grid={key_path: [0.4, 0.8]})  # on Dask

A run is the in-process simulation of `sphere_sim run` in lockstep (the same code, the same bytes
for the same seed), flown with the GIL released. `overrides` sets table values by the key paths
that errors name (the file's structure, before `repeat` expansion), checked like values written
in the file: a bad one raises TableError with the file, line, column and key path.
"""
import json
import os
import pathlib
import shutil
import tempfile
import weakref
from collections.abc import Mapping

from . import _core
from ._core import TableError

__all__ = ["run", "validate", "inspect_vehicle", "campaign", "Result", "TableError", "telemetry_columns",
           "read_telemetry", "table_path"]


def table_path(table):
    """A table's path: an existing file as given, else a shipped table's name (example2_formation)."""
    t = os.fspath(table)
    if os.path.exists(t) or "/" in t or t.endswith(".yaml"):
        return t
    return _core.resolve("tests", t)


def telemetry_columns():
    """The telemetry CSV's column names, in order."""
    return list(_core.telemetry_columns())


def read_telemetry(path):
    """One telemetry CSV (sphereS_testT_n.csv) as a numpy structured array with the CSV's column names:
    float64 numbers (NaN where the truth is unknown), int64 counters, and `phase` as text."""
    return _core.read_telemetry(os.fspath(path))


class _Telemetry(Mapping):
    """sphere id -> its telemetry rows of every test, in file order (read when first asked for)."""

    def __init__(self, files):
        self._files = {}
        for f in files:
            sphere = int(pathlib.Path(f).name.split("_")[0][len("sphere"):])
            self._files.setdefault(sphere, []).append(f)
        self._cache = {}

    def __getitem__(self, sphere):
        if sphere not in self._files:
            raise KeyError(f"no telemetry of sphere {sphere!r} (spheres: {sorted(self._files)})")
        if sphere not in self._cache:
            import numpy as np
            parts = [read_telemetry(f) for f in self._files[sphere]]
            self._cache[sphere] = np.concatenate(parts) if len(parts) > 1 else parts[0]
        return self._cache[sphere]

    def __iter__(self):
        return iter(sorted(self._files))

    def __len__(self):
        return len(self._files)

    def files(self, sphere):
        """The CSV files of `sphere`, in the order they were written."""
        return list(self._files[sphere])


class Result:
    """One run: `summary` (summary.json as a dict), `telemetry[sphere]` (numpy structured arrays),
    `directory` (the run's folder: the `out` given, or a temporary one removed with this object)."""

    def __init__(self, summary, directory, temporary):
        self.summary = summary
        self.directory = pathlib.Path(directory)
        self.telemetry = _Telemetry(summary.get("telemetry_files", []))
        if temporary:
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(directory), True)

    @property
    def exit_code(self):
        """0 every test completed and every sphere ended fine; 1 not (`failures`); 2 an error stopped it."""
        return self.summary["run"]["exit_code"]

    @property
    def ok(self):
        return self.exit_code == 0

    @property
    def failures(self):
        return list(self.summary["run"].get("failures", []))

    @property
    def error(self):
        """The error that stopped the run (a module that threw, a file that could not be written), or None."""
        return self.summary["run"].get("error")

    def sphere(self, sphere_id):
        """The summary's entry of one sphere."""
        for s in self.summary["spheres"]:
            if s["id"] == sphere_id:
                return s
        raise KeyError(f"no sphere {sphere_id!r} in this run")

    def __repr__(self):
        r = self.summary["run"]
        return (f"<spheres.Result exit_code={r['exit_code']} seed={r['seed']} sim_seconds={r['sim_seconds']:.1f} "
                f"speedup={r['speedup']:.0f}x directory={str(self.directory)!r}>")


def run(table, seed=None, out=None, overrides=None, telemetry_rate=None):
    """Flies `table` (a path, or a shipped table's name) in lockstep and returns its Result.

    seed: overrides simulation.seed. out: the run's folder (new or empty); None: a temporary one.
    overrides: {key path: value}, e.g. {"spheres[1].init.control_frequency": 5}. telemetry_rate:
    telemetry rows per second at most (default: one per control job). Raises TableError on a bad
    table or override, before anything flies; FileExistsError on an `out` that is not empty.
    A run that does not finish or loses a sphere is not an exception: see Result.exit_code.
    """
    if seed is not None and not (isinstance(seed, int) and 0 <= seed <= 2147483647):
        raise ValueError(f"seed: an integer in [0, 2147483647], got {seed!r}")
    if overrides is not None and not isinstance(overrides, Mapping):
        raise TypeError("overrides: a dict {key path: value}")
    temporary = out is None
    directory = tempfile.mkdtemp(prefix="spheres-run-") if temporary else os.fspath(out)
    try:
        text = _core.run(table_path(table), seed, directory, dict(overrides) if overrides else None, telemetry_rate)
    except BaseException:
        if temporary:
            shutil.rmtree(directory, ignore_errors=True)
        raise
    return Result(json.loads(text), directory, temporary)


def validate(table, overrides=None, load_plugins=False):
    """Every check of `sphere_sim validate` without flying: returns {plan, testbed, spheres, seed,
    duration_limit, plugins, unchecked_modules}; raises TableError at the first problem."""
    return dict(_core.validate(table_path(table), dict(overrides) if overrides else None, load_plugins))


def inspect_vehicle(vehicle="flight", thrust=None, center_of_mass=None):
    """`sphere_sim inspect vehicle --json` as a dict: thruster table, pair effectiveness and mixing
    matrices (Hilstad 2002, Eqs. 2.12-2.14 / 2.22-2.24), the 6x12 effectiveness, pure-axis authority."""
    com = None if center_of_mass is None else [float(x) for x in center_of_mass]
    return json.loads(_core.inspect_vehicle(os.fspath(vehicle), thrust, com))


from ._campaign import campaign  # noqa: E402  (it uses run)
