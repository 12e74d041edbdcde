"""The spheres Python module (apps/python/spheres): runs against `sphere_sim run` (the same bytes),
telemetry arrays against the CSV read with the csv module, overrides against `--set`, and the
located errors against positions PyYAML's composer finds in the table (not the module's code)."""
import csv
import json
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest
import yaml

import spheres

SOURCE = pathlib.Path(os.environ["SPHERES_SOURCE_DIR"])
SPHERE_SIM = os.environ["SPHERE_SIM"]
EX2 = SOURCE / "config/tests/example2_formation.yaml"
# Example 2 with one pass of its repeat (a regulate and a circle per sphere): 90 s of flight.
SHORT = {"spheres[0].tests[0].maneuvers[0].repeat.count": 1, "spheres[1].tests[0].maneuvers[0].repeat.count": 1}
FOLLOWER_GAIN = "spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos"


def sim(*args):
    return subprocess.run([SPHERE_SIM, *map(str, args)], capture_output=True, text=True, timeout=300)


def set_args(overrides):
    out = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={v}"]
    return out


def csv_files(folder):
    return sorted(p.name for p in pathlib.Path(folder).glob("sphere*_test*.csv"))


def same_files(a, b):
    names = csv_files(a)
    assert names and names == csv_files(b)
    for n in names:
        assert (pathlib.Path(a) / n).read_bytes() == (pathlib.Path(b) / n).read_bytes(), n


def yaml_position(path, key_path):
    """1-based line and column of the value at `key_path` ("a.b[2].c"), from PyYAML's composer."""
    node = yaml.compose(pathlib.Path(path).read_text())
    for part in key_path.replace("[", ".[").split("."):
        if part.startswith("["):
            node = node.value[int(part[1:-1])]
        else:
            node = next(v for k, v in node.value if k.value == part)
    return node.start_mark.line + 1, node.start_mark.column + 1


def test_a_run_writes_the_bytes_sphere_sim_writes(tmp_path):
    r = spheres.run(EX2, seed=7, out=tmp_path / "py", overrides=SHORT)
    c = sim("run", EX2, "--seed", 7, "--quiet", "--out", tmp_path / "cli", *set_args(SHORT))
    assert c.returncode == r.exit_code, c.stderr
    same_files(tmp_path / "py", tmp_path / "cli")
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert r.summary["run"]["seed"] == 7 == cli["run"]["seed"]
    assert r.summary["run"]["sim_seconds"] == cli["run"]["sim_seconds"]
    for mine, theirs in zip(r.summary["spheres"], cli["spheres"]):
        assert mine["tracking"] == theirs["tracking"]
        assert mine["final_position_error_m"] == theirs["final_position_error_m"]
    assert json.loads((tmp_path / "py" / "summary.json").read_text())["spheres"] == r.summary["spheres"]


def test_telemetry_arrays_hold_the_csv_columns(tmp_path):
    r = spheres.run(EX2, seed=3, out=tmp_path / "run", overrides=SHORT)
    assert sorted(r.telemetry) == [1, 2]
    for sphere in (1, 2):
        rows = []
        for f in r.telemetry.files(sphere):
            with open(f, newline="") as fh:
                reader = csv.DictReader(fh)
                header = reader.fieldnames
                rows += list(reader)
        t = r.telemetry[sphere]
        assert list(t.dtype.names) == header == spheres.telemetry_columns()
        assert len(t) == len(rows) > 500
        for i in (0, len(rows) // 2, len(rows) - 1):
            for name in header:
                if name == "phase":
                    assert t[name][i] == rows[i][name]
                elif rows[i][name] == "":
                    assert np.isnan(t[name][i])
                else:
                    assert t[name][i] == float(rows[i][name]), (i, name)
        assert t["sphere"].dtype == np.int64 and (t["sphere"] == sphere).all()
        assert t["time"].dtype == np.float64 and (np.diff(t["time"]) > 0).all()


def test_an_override_flies_as_set_does_and_changes_the_flight(tmp_path):
    o = {**SHORT, FOLLOWER_GAIN: 0.8}
    a = spheres.run(EX2, seed=5, out=tmp_path / "py", overrides=o)
    c = sim("run", EX2, "--seed", 5, "--quiet", "--out", tmp_path / "cli", *set_args(o))
    assert c.returncode == a.exit_code, c.stderr
    same_files(tmp_path / "py", tmp_path / "cli")
    b = spheres.run(EX2, seed=5, overrides=SHORT)  # the file's gain of the first pass: 0
    assert a.sphere(2)["tracking"][1]["mean_position_error_m"] < b.sphere(2)["tracking"][1]["mean_position_error_m"]


def test_a_bad_override_raises_a_located_table_error():
    line, column = yaml_position(EX2, FOLLOWER_GAIN)
    with pytest.raises(spheres.TableError) as e:
        spheres.run(EX2, overrides={FOLLOWER_GAIN: -1.0})
    err = e.value
    assert isinstance(err, ValueError)
    assert pathlib.Path(err.file).resolve() == EX2.resolve()
    assert (err.line, err.column) == (line, column)
    assert err.key_path == FOLLOWER_GAIN
    assert "out of range" in err.message
    assert str(err).startswith(f"{err.file}:{line}:{column}: {FOLLOWER_GAIN}:")
    # The same error as the YAML would give: the table with -1 written in it.
    with pytest.raises(spheres.TableError) as same:
        spheres.validate(EX2, overrides={FOLLOWER_GAIN: -1})
    assert (same.value.line, same.value.column, same.value.key_path) == (line, column, FOLLOWER_GAIN)


def test_key_paths_and_values_that_do_not_fit():
    with pytest.raises(spheres.TableError) as e:
        spheres.validate(EX2, overrides={"spheres[2].id": 3})
    assert e.value.key_path == "spheres" and "out of range" in e.value.message
    assert e.value.line == yaml_position(EX2, "spheres")[0]
    with pytest.raises(spheres.TableError) as e:
        spheres.validate(EX2, overrides={"spheres[0].tets[0].test": 1})
    assert "did you mean tests" in e.value.message
    with pytest.raises(spheres.TableError) as e:  # a new key the loader does not know
        spheres.validate(EX2, overrides={"simulation.sed": 3})
    assert e.value.key_path == "simulation.sed"
    with pytest.raises(spheres.TableError) as e:  # a string where a number goes
        spheres.validate(EX2, overrides={FOLLOWER_GAIN: "0.8"})
    assert "without quotes" in e.value.message
    with pytest.raises(TypeError):
        spheres.validate(EX2, overrides={FOLLOWER_GAIN: object()})
    with pytest.raises(ValueError):
        spheres.validate(EX2, overrides={FOLLOWER_GAIN: float("nan")})
    with pytest.raises(spheres.TableError) as e:
        spheres.run(SOURCE / "config/tests/no_such_table.yaml")
    assert "cannot open" in e.value.message
    with pytest.raises(ValueError):
        spheres.run(EX2, seed=-1)


def test_validate_and_inspect_vehicle_give_what_sphere_sim_prints():
    v = spheres.validate("example2_formation", overrides={FOLLOWER_GAIN: 0.8})
    assert v["spheres"] == 2 and v["testbed"] == "iss" and v["seed"] == 2
    assert v["plan"].count("gain_pos=0.8 N/m") == 6  # every pass of the repeat: the expression is replaced
    printed = sim("validate", EX2, "--set", f"{FOLLOWER_GAIN}=0.8").stdout
    assert v["plan"] in printed
    for vehicle in ("flight", "prototype"):
        assert spheres.inspect_vehicle(vehicle) == json.loads(sim("inspect", "vehicle", vehicle, "--json").stdout)
    assert spheres.inspect_vehicle(thrust=0.1) == json.loads(sim("inspect", "vehicle", "flight", "--thrust", "0.1", "--json").stdout)


def test_a_run_releases_the_gil():
    """While a run flies on one thread, another Python thread keeps running: with the GIL held for
    the whole run it could not take a single step until the run returned."""
    done = []
    th = threading.Thread(target=lambda: done.append(spheres.run(EX2, seed=1, overrides=SHORT)))
    steps = 0
    th.start()
    while th.is_alive():
        steps += 1
        time.sleep(0.001)
    th.join()
    assert done and done[0].summary["run"]["sim_seconds"] > 80
    assert steps >= 10


def test_the_temporary_folder_goes_with_the_result_and_out_must_be_empty(tmp_path):
    r = spheres.run(EX2, seed=1, overrides=SHORT)
    folder = r.directory
    assert (folder / "summary.json").exists()
    del r
    assert not folder.exists()
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError):
        spheres.run(EX2, out=tmp_path / "busy", overrides=SHORT)
    assert (tmp_path / "busy" / "notes.txt").read_text() == "mine"
