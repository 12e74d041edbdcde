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
def browser(tmp_path_factory):
    # Chromium's profile and its singleton socket folder (made in TMPDIR, else one
    # /tmp/org.chromium.Chromium.* per browser left behind) go in pytest's own temporary folder.
    scratch = tmp_path_factory.mktemp("chromium")
    o = Options()
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
              "--window-size=1100,750", "--disable-background-networking", "--no-first-run",
              f"--user-data-dir={scratch / 'profile'}"]:
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service("/usr/bin/chromedriver", env=dict(os.environ, TMPDIR=str(scratch)))
    d = webdriver.Chrome(service=service, options=o)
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
    # IR flashes (flags bit 10: the PADS master flashed since its previous row): drawn just before
    # the flagged row, not just before an unflagged one.
    by_sphere = {}
    for r in rows:
        by_sphere.setdefault(r["sphere"], []).append(r)
    cases = {True: [], False: []}  # a few rows of each kind (every seek renders a frame)
    for sphere, rs in by_sphere.items():
        for prev, r in zip(rs, rs[1:]):
            gap = float(r["time"]) - float(prev["time"])
            kind = bool(int(r["flags"]) & 1024)
            if gap >= 0.02 and len(cases[kind]) < 4:
                cases[kind].append((sphere, float(r["time"]) - min(0.01, gap / 2)))
    assert cases[True] and cases[False]  # the master flashes once a second: some rows say so
    for kind, picks in cases.items():
        for sphere, x in picks:
            st = d.execute_script("return window.viewSeek(arguments[0])", x)
            assert st["spheres"][sphere]["ir_flash"] == kind, (sphere, x)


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


def check_drawn_rows(d, rows, truth_or_estimate="truth"):
    """Seeks to a few of `rows` (rows the page has) and checks the solid body is where they say."""
    end = d.execute_script("return window.viewState().end")
    have = [r for r in rows if float(r["time"]) <= end]
    assert have
    for r in [have[0], have[len(have) // 2], have[-1]]:
        st = d.execute_script("return window.viewSeek(arguments[0])", float(r["time"]) + 0.0004)
        s = st["spheres"][r["sphere"]]
        assert abs(s["time"] - float(r["time"])) < 1e-9
        p = "true" if r["true_x"] != "" else "est"  # a ground hears no truth: the estimate is drawn solid
        assert truth_or_estimate == "truth" or p == "est"
        want = [float(r[f"{p}_x"]), float(r[f"{p}_y"]), float(r[f"{p}_z"])]
        assert max(abs(a - b) for a, b in zip(s["truth"], want)) < 1e-3, (r["time"], s["truth"], want)


def live_rows(d, seconds, at_least=1):
    until = time.monotonic() + seconds
    while time.monotonic() < until:
        st = d.execute_script("return window.viewState()")
        if st["rows"] >= at_least and not st["done"]:
            return st
        time.sleep(0.1)
    return None


def test_live_view_of_a_realtime_run(tmp_path, browser):
    # sphere_sim run --realtime --view: the files follow the flight within 0.2 s; Ctrl-C ends the
    # run (130) and the view with it. --pace is the lockstep's: refused with --realtime.
    refused = subprocess.run([SIM, "run", str(TABLE), "--realtime", "--pace", "10", "--out", str(tmp_path / "no")],
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "--pace" in refused.stderr
    port = free_port()
    out = tmp_path / "rt"
    sim = subprocess.Popen([SIM, "run", str(TABLE), "--realtime", "--view", "--view-port", str(port), "--quiet",
                            "--out", str(out)], stdout=open(tmp_path / "sim.out", "w"), stderr=subprocess.STDOUT)
    try:
        open_page(browser, f"http://127.0.0.1:{port}/")
        assert live_rows(browser, 30, at_least=20) is not None, (tmp_path / "sim.out").read_text()
        check_drawn_rows(browser, csv_rows(out))
        assert console_errors(browser) == []
        assert "(real time)" in (tmp_path / "sim.out").read_text()
    finally:
        status = stop(sim)
    assert status == 130, (tmp_path / "sim.out").read_text()
    assert no_process_names(out), "a viewer of this run is still running"


def test_ctl_view_draws_what_the_ground_hears(tmp_path, browser):
    # sphere_ctl --view on a real-time session (sphere_hil --external-ground): the panel's
    # commands fly the sphere; the rows the ground hears go to --view-dir, and the page draws them.
    domain = "174"  # no other test uses it
    hil = subprocess.Popen([os.environ["SPHERE_HIL"], "run", str(TABLE), "--realtime", "--external-ground", "--quiet",
                            "--domain", domain, "--out", str(tmp_path / "hil")],
                           stdout=open(tmp_path / "hil.out", "w"), stderr=subprocess.STDOUT)
    port = free_port()
    view_dir = tmp_path / "heard"
    ctl = subprocess.Popen([os.environ["SPHERE_CTL"], "--view", "--table", str(TABLE), "--view-port", str(port),
                            "--view-dir", str(view_dir), "--domain", domain], stdin=subprocess.PIPE,
                           stdout=open(tmp_path / "ctl.out", "w"), stderr=subprocess.STDOUT, text=True)
    try:
        open_page(browser, f"http://127.0.0.1:{port}/", seconds=40)
        for cmd in ["on", "enable", "begin 1"]:
            ctl.stdin.write(cmd + "\n")
            ctl.stdin.flush()
            time.sleep(1.0)
        assert live_rows(browser, 30, at_least=20) is not None, (tmp_path / "ctl.out").read_text()
        time.sleep(0.5)
        rows = csv_rows(view_dir)
        assert any(r["test"] == "1" for r in rows)  # the sphere obeyed: test 1 runs
        check_drawn_rows(browser, rows, truth_or_estimate="estimate")
        SHOTS.mkdir(parents=True, exist_ok=True)
        assert browser.save_screenshot(str(SHOTS / "view_ctl.png"))
        assert console_errors(browser) == []
        ctl.stdin.write("quit\n")
        ctl.stdin.flush()
        assert ctl.wait(timeout=30) == 0, (tmp_path / "ctl.out").read_text()
        assert f"view: http://127.0.0.1:{port}/" in (tmp_path / "ctl.out").read_text()
    finally:
        stop(ctl)
        if hil.poll() is None:
            hil.send_signal(signal.SIGTERM)
        hil_status = hil.wait(timeout=30)
    assert hil_status == 128 + signal.SIGTERM, (tmp_path / "hil.out").read_text()
    assert no_process_names(view_dir), "a viewer of the panel is still running"


def test_a_page_behind_a_live_run_skips_old_rows_and_says_how_many(tmp_path, browser):
    # Following, the server answers at most --batch rows (the newest) and counts the rest as
    # skipped; it keeps at most --keep rows. A replay sends every row (the other tests).
    import json
    import urllib.request
    run = subprocess.run([SIM, "run", str(TABLE), "--quiet", "--out", str(tmp_path / "run")], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    total = len(csv_rows(tmp_path / "run"))
    assert total > 200
    bad = subprocess.run([VIEW, str(tmp_path / "run"), "--follow", "--table", str(TABLE), "--batch", "50", "--keep", "10"],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "--batch" in bad.stderr
    view = subprocess.Popen([VIEW, str(tmp_path / "run"), "--follow", "--table", str(TABLE), "--batch", "50", "--keep",
                             "120", "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = view.stdout.readline().split()[1]

        def rows_since(n):
            with urllib.request.urlopen(f"{url}rows?since={n}", timeout=10) as r:
                return json.loads(r.read())

        first = rows_since(0)
        assert first["total"] == total
        assert len(first["rows"]) == 50 and first["skipped"] == total - 50
        assert first["rows"][-1]["t"] == max(float(r["time"]) for r in csv_rows(tmp_path / "run"))
        assert rows_since(total) == {"rows": [], "total": total, "skipped": 0, "done": True}
        assert rows_since(total - 10)["skipped"] == 0 and len(rows_since(total - 10)["rows"]) == 10
        # The page: it shows the newest rows and says how many it skipped.
        open_page(browser, url)
        st = browser.execute_script("return window.viewState()")
        assert st["rows"] == 50 and st["dropped"] == total - 50
        assert f"{total - 50} skipped" in browser.find_element("id", "status").text
        assert console_errors(browser) == []
    finally:
        stop(view)
    assert "rows skipped for pages that fell behind" in view.stderr.read()
