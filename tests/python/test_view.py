"""The browser view (apps/sphere_view) in headless Chromium: during a run (`sphere_sim run --view
--pace`) and in a replay (`sphere_view DIR`). The page's own state is read back (what it drew):
each sphere where the telemetry CSV, read here with the csv module, says it was at that time
(within 1 mm), the thrusters that fire by the row's on-times, no console errors; a screenshot of
each goes into the test's output folder. Every process is started here and stopped by its PID.
"""
import csv
import glob
import os
import pathlib
import signal
import socket
import subprocess
import time

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service

ROOT = pathlib.Path(__file__).resolve().parents[2]
TABLE = ROOT / "config" / "tests" / "example1_waypoints.yaml"
SIM = os.environ["SPHERE_SIM"]
VIEW = os.environ["SPHERE_VIEW"]
SHOTS = pathlib.Path(os.environ.get("SPHERES_TEST_OUTPUT", "."))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def no_process_names(path):
    """True when no process of this machine has `path` in its command line (a viewer of it)."""
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                if str(path).encode() in (pathlib.Path("/proc") / pid / "cmdline").read_bytes():
                    return False
            except OSError:
                continue
    return True


def csv_rows(directory):
    out = []
    for path in sorted(glob.glob(str(pathlib.Path(directory) / "sphere*_test*_*.csv"))):
        with open(path, newline="") as f:
            out += list(csv.DictReader(f))
    return out


@pytest.fixture
def browser():
    o = Options()
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
              "--window-size=1100,750", "--disable-background-networking", "--no-first-run"]:
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)
    try:
        yield d
    finally:
        d.quit()


def open_page(d, url, seconds=20.0):
    until = time.monotonic() + seconds
    while True:
        try:
            d.get(url)
            break
        except Exception:  # the server is not up yet
            if time.monotonic() > until:
                raise
            time.sleep(0.2)
    while not d.execute_script("return window.viewReady === true"):
        assert time.monotonic() < until, "the page never became ready: " + str(d.get_log("browser"))
        time.sleep(0.1)


def console_errors(d):
    return [e for e in d.get_log("browser") if e["level"] == "SEVERE"]


def stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.wait()


def check_drawn_as_telemetry(d, rows):
    """Seeks to rows of the CSV and compares what the page drew with them."""
    assert rows
    picks = [rows[0], rows[len(rows) // 3], rows[(2 * len(rows)) // 3], rows[-1]]
    for r in picks:
        t = float(r["time"])
        st = d.execute_script("return window.viewSeek(arguments[0])", t + 0.0004)
        s = st["spheres"][r["sphere"]]
        assert s is not None
        assert abs(s["time"] - t) < 1e-9
        drawn = s["truth"]
        true = [float(r["true_x"]), float(r["true_y"]), float(r["true_z"])]
        assert max(abs(a - b) for a, b in zip(drawn, true)) < 1e-3, (t, drawn, true)
        est = [float(r["est_x"]), float(r["est_y"]), float(r["est_z"])]
        assert max(abs(a - b) for a, b in zip(s["estimate"], est)) < 1e-3
    # Firings: a row with a pulse of at least 2 ms on some thruster; 2 ms after the row the
    # thrusters with on-times over 1 ms are open (the on-times count from the next millisecond),
    # and after the longest pulse none is.
    fire = next(r for r in rows if max(int(r[f"on{k}"]) for k in range(1, 13)) >= 2)
    t = float(fire["time"])
    on = {k: int(fire[f"on{k}"]) for k in range(1, 13)}
    st = d.execute_script("return window.viewSeek(arguments[0])", t + 0.002)
    assert sorted(st["spheres"][fire["sphere"]]["firing"]) == sorted(k for k, v in on.items() if v > 1)
    later = [r for r in rows if r["sphere"] == fire["sphere"] and float(r["time"]) > t]
    after = t + 0.001 + max(on.values()) / 1000.0 + 0.0015
    if not later or float(later[0]["time"]) > after:
        st = d.execute_script("return window.viewSeek(arguments[0])", after)
        assert st["spheres"][fire["sphere"]]["firing"] == []


def test_replay_draws_each_sphere_where_the_telemetry_says(tmp_path, browser):
    run = subprocess.run([SIM, "run", str(TABLE), "--quiet", "--out", str(tmp_path / "run")], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    view = subprocess.Popen([VIEW, str(tmp_path / "run"), "--port", "0"], stdout=subprocess.PIPE, text=True)
    try:
        line = view.stdout.readline()
        assert "http://127.0.0.1:" in line, line
        url = line.split()[1]
        open_page(browser, url)
        st = browser.execute_script("return window.viewState()")
        rows = csv_rows(tmp_path / "run")
        assert st["done"] and st["rows"] == len(rows)
        check_drawn_as_telemetry(browser, rows)
        # Play, pause: time moves while playing and stands while paused.
        browser.execute_script("window.viewSeek(arguments[0]); window.viewPlay(true)", float(rows[0]["time"]))
        time.sleep(1.0)
        moved = browser.execute_script("return window.viewState().time")
        assert moved > float(rows[0]["time"]) + 0.3
        browser.execute_script("window.viewPlay(false)")
        held = browser.execute_script("return window.viewState().time")
        time.sleep(0.5)
        assert browser.execute_script("return window.viewState().time") == held
        browser.execute_script("window.viewSeek(arguments[0])", float(rows[len(rows) // 2]["time"]))
        SHOTS.mkdir(parents=True, exist_ok=True)
        assert browser.save_screenshot(str(SHOTS / "view_replay.png"))
        assert console_errors(browser) == []
    finally:
        stop(view)


def test_live_view_during_a_paced_run(tmp_path, browser):
    port = free_port()
    out = tmp_path / "live"
    sim = subprocess.Popen([SIM, "run", str(TABLE), "--view", "--view-port", str(port), "--pace", "10", "--quiet",
                            "--out", str(out)], stdout=open(tmp_path / "sim.out", "w"), stderr=subprocess.STDOUT)
    try:
        open_page(browser, f"http://127.0.0.1:{port}/")
        # Rows arrive while the run goes on (30.8 s of flight at 10x: about 3 s).
        seen_live = None
        until = time.monotonic() + 30
        while time.monotonic() < until:
            st = browser.execute_script("return window.viewState()")
            if st["rows"] > 0 and not st["done"]:
                seen_live = st
                break
            time.sleep(0.05)
        assert seen_live is not None, (tmp_path / "sim.out").read_text()
        SHOTS.mkdir(parents=True, exist_ok=True)
        assert browser.save_screenshot(str(SHOTS / "view_live.png"))
        # The run ends; the page has every row and draws them where the telemetry says.
        until = time.monotonic() + 60
        while not browser.execute_script("return window.viewState().done"):
            assert time.monotonic() < until and sim.poll() in (None, 0)
            time.sleep(0.1)
        time.sleep(0.5)
        rows = csv_rows(out)
        assert browser.execute_script("return window.viewState().rows") == len(rows)
        check_drawn_as_telemetry(browser, rows)
        assert console_errors(browser) == []
        assert "view: http://127.0.0.1:" in (tmp_path / "sim.out").read_text()
    finally:
        status = stop(sim)  # Ctrl-C ends the view that stays after the run; sphere_sim stops it by PID
    assert status == 0, (tmp_path / "sim.out").read_text()
    assert no_process_names(out), "a viewer of this run is still running"


def test_hil_view_follows_the_session_and_ends_with_it(tmp_path):
    # sphere_hil run --view (lockstep, a domain of its own): the session flies as without the view,
    # says where the view is, and leaves no viewer behind.
    port = free_port()
    out = tmp_path / "hil"
    run = subprocess.run([os.environ["SPHERE_HIL"], "run", str(TABLE), "--view", "--view-port", str(port), "--quiet",
                          "--domain", "173", "--out", str(out)], capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"view: http://127.0.0.1:{port}/" in run.stdout
    assert len(csv_rows(out)) > 100
    assert no_process_names(out), "a viewer of this session is still running"
