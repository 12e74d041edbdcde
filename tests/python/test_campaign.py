"""spheres.campaign on Dask: the same rows on one worker and on two, rows that are the runs'
own summaries, the grid's order, a caller's client, and bad input refused before any run."""
import os
import pathlib

import pytest

import spheres

SOURCE = pathlib.Path(os.environ["SPHERES_SOURCE_DIR"])
EX2 = SOURCE / "config/tests/example2_formation.yaml"
SHORT = {"spheres[0].tests[0].maneuvers[0].repeat.count": 1, "spheres[1].tests[0].maneuvers[0].repeat.count": 1}
GAIN = "spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos"
GRID = {GAIN: [0.4, 1.6]}
SEEDS = [11, 12, 13]


@pytest.fixture(scope="module")
def one_worker():
    return spheres.campaign(EX2, seeds=SEEDS, grid=GRID, overrides=SHORT, workers=1)


def test_one_worker_and_two_give_identical_rows(one_worker):
    two = spheres.campaign(EX2, seeds=SEEDS, grid=GRID, overrides=SHORT, workers=2)
    assert len(one_worker) == 6
    assert list(one_worker.columns) == list(two.columns)
    assert one_worker.equals(two)


def test_rows_follow_the_grid_and_hold_each_runs_summary(one_worker):
    assert list(one_worker["run"]) == list(range(6))
    assert list(one_worker[GAIN]) == [0.4] * 3 + [1.6] * 3  # the seeds vary fastest
    assert list(one_worker["seed"]) == SEEDS * 2
    for i in (0, 4):
        row = one_worker.iloc[i]
        r = spheres.run(EX2, seed=int(row["seed"]), overrides={**SHORT, GAIN: float(row[GAIN])})
        assert row["exit_code"] == r.exit_code
        assert row["outcome"] == {0: "success", 1: "failed", 2: "error"}[r.exit_code]
        assert row["sim_seconds"] == r.summary["run"]["sim_seconds"]
        for s in r.summary["spheres"]:
            assert row[f"sphere{s['id']}.propellant_used_kg"] == s["propellant_used_kg"]
            assert row[f"sphere{s['id']}.estimation_position_rms_m"] == s["estimation_position_rms_m"]
            tr = s["tracking"]
            weighted = sum(t["mean_position_error_m"] * t["duration_s"] for t in tr) / sum(t["duration_s"] for t in tr)
            assert row[f"sphere{s['id']}.tracking_error_m"] == pytest.approx(weighted, rel=1e-12)
    # A stiffer follower tracks its circle better, seed by seed.
    low = one_worker[one_worker[GAIN] == 0.4]["sphere2.tracking_error_m"].to_numpy()
    high = one_worker[one_worker[GAIN] == 1.6]["sphere2.tracking_error_m"].to_numpy()
    assert (high < low).all()


def last_time(result):
    return {"sphere2.last_time": float(result.telemetry[2]["time"][-1])}


def test_a_callers_client_figures_and_run_folders(tmp_path):
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        df = spheres.campaign(EX2, seeds=[1, 2], overrides=SHORT, client=client, out=tmp_path / "runs",
                              figures=last_time)
        assert client.status == "running"  # the caller's client is left open
    assert list(df["directory"]) == [str(tmp_path / "runs" / "run0000"), str(tmp_path / "runs" / "run0001")]
    for _, row in df.iterrows():
        folder = pathlib.Path(row["directory"])
        assert (folder / "summary.json").exists()
        t = spheres.read_telemetry(sorted(folder.glob("sphere2_*.csv"))[-1])
        assert row["sphere2.last_time"] == float(t["time"][-1])


def test_bad_input_is_refused_before_any_run(tmp_path):
    with pytest.raises(spheres.TableError) as e:
        spheres.campaign(EX2, seeds=[1], grid={GAIN: [0.4, -1.0]}, overrides=SHORT, out=tmp_path / "runs")
    assert e.value.key_path == GAIN
    assert not (tmp_path / "runs").exists()  # nothing was flown or created
    with pytest.raises(TypeError):
        spheres.campaign(EX2, seeds=[1], grid={GAIN: 0.4})
    with pytest.raises(ValueError):
        spheres.campaign(EX2, seeds=[], grid=GRID)
    with pytest.raises(ValueError):
        spheres.campaign(EX2, seeds=[1], grid={GAIN: []})
