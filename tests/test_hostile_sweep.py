"""Hostile input and faults on the sweep engines and store, through the command line.

Killed workers, hanging episodes, Ctrl-C, a dead Ray address, a driver of a
local Ray cluster killed, two drivers at once, damaged or hand-edited stores,
read-only and full output places.  Episodes are short FE runs; the kill and
signal tests are kept to a few seconds of wall time each.
"""

from __future__ import annotations

import io
import json
import os
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import pytest

from mjsat import cli
from mjsat.sweep import driver, specfile, worker
from mjsat.sweep.reaper import descendants
from mjsat.sweep.store import Store
from tests.support import (
    alive,
    count_rows,
    fault_folder,
    mjsat_command,
    run_mjsat,
    start_sweep,
    stored,
    write,
)

#: 2 episodes of 1 s: a valid store to damage or read.
TINY = '[base]\nplant = "fe"\nduration = 1.0\n[grid]\ncontroller = ["pd", "lyapunov"]\n'

#: 40 episodes of 40 s (about 0.1 s of work each): a sweep that is busy for a while.
BUSY = """
[base]
plant = "fe"
duration = 40.0
scenario = "noise"
[grid]
controller = ["pd", "lyapunov"]
seed = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
J = [300.0, 600.0]
"""
#: BUSY with episodes of 150 s (0.14-0.21 s of work each in process, against 0.035-0.062 s
#: at 40 s; measured at load 4): a sweep that outlasts six kills 0.3 s apart and the
#: workers' restarts on a quiet machine too, where BUSY's sweep ended after three kills
#: (and one that is still busy when Ctrl-C comes).
LONG_BUSY = BUSY.replace("duration = 40.0", "duration = 150.0")


def run(argv, limit=120, **kwargs):
    """The command line's result; ``limit`` [s] ends a run that hangs."""
    return run_mjsat(*argv, timeout=limit, **kwargs)


def start_busy(tmp_path, text=BUSY):
    """A sweep of ``text`` (BUSY) into ``tmp_path``/out on 2 workers, started in a
    subprocess with its output piped: (spec path, out folder, process)."""
    spec = write(tmp_path, text)
    out = tmp_path / "out"
    proc = start_sweep(spec, out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return spec, out, proc


def one_line(stderr):
    """Whether ``stderr`` is one line, without a traceback."""
    return stderr.count("\n") == 1 and "Traceback" not in stderr


def wait_for_rows(db, n, proc, limit=60.0):
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists() and count_rows(db) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} rows in {db}")


def cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            return handle.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def pool_workers(pid):
    """Pids of the local engine's worker processes under driver ``pid``."""
    tree = descendants({pid: ""})
    return [p for p in tree if p != pid and "spawn_main" in cmdline(p)]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A finished store of TINY: (spec path, folder)."""
    folder = tmp_path_factory.mktemp("tiny")
    spec = write(folder, TINY)
    driver.run_sweep(spec, str(folder / "out"), launch=driver.Launch(workers=2, progress=False))
    return spec, folder / "out"


@pytest.fixture
def copy_of(tiny, tmp_path):
    """A fresh copy of the tiny store's folder."""
    target = tmp_path / "copy"
    shutil.copytree(tiny[1], target)
    return target


def readonly(folder, argv):
    """Run the command line with ``folder`` mounted read-only (a private bind
    mount: permissions do not bind root); skipped where that is not allowed."""
    script = 'mount --bind "$1" "$1" && mount -o remount,ro,bind "$1" "$1" && shift && exec "$@"'
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("needs root and unshare for a read-only mount")
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", script, "sh", str(folder), "true"],
        capture_output=True,
        check=False,
    )
    if probe.returncode != 0:
        pytest.skip(f"no read-only mount here: {probe.stderr.decode().strip()}")
    return subprocess.run(
        ["unshare", "-m", "sh", "-c", script, "sh", str(folder), *mjsat_command(*argv)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


# -- item 2: a burst of killed workers -------------------------------------------------
def test_a_burst_of_killed_workers_costs_only_their_own_episodes(tmp_path):
    spec, out, proc = start_busy(tmp_path, LONG_BUSY)
    db = out / "results.sqlite"
    wait_for_rows(db, 1, proc)
    kills = 0
    while kills < 6 and proc.poll() is None:
        # a worker that has stored a row is past its start-up and is sent its
        # next episode at once: kill -9 it mid-episode
        busy = [p for p in pool_workers(proc.pid) if p in row_workers(db)]
        if busy:
            os.kill(busy[kills % len(busy)], signal.SIGKILL)
            kills += 1
        time.sleep(0.3)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert kills >= 4  # the sweep lasted through at least 4 kills
    result = json.loads(stdout)
    assert (result["ran"], result["failed"]) == (40, 0)
    # every row is what the run gives undisturbed
    rows = stored(out)
    assert all(status == "ok" for status, _ in rows.values())
    for e in specfile.load(spec).episodes[::7]:
        assert rows[e.key] == ("ok", worker.execute(e.spec)[0])


def row_workers(db):
    """Pids of the workers that have stored a row."""
    try:
        with sqlite3.connect(db) as conn:
            workers = conn.execute("SELECT worker FROM episodes").fetchall()
    except sqlite3.OperationalError:
        return set()
    return {int(w.rsplit(":", 1)[1]) for (w,) in workers}


# -- item 3: every spec checked as run checks it ---------------------------------------
def test_a_value_run_refuses_stops_the_study_before_anything_runs(tmp_path, capsys):
    text = '[base]\nplant = "mujoco"\nmujoco_timestep = 0.003\nduration = 1.0\n'
    out = tmp_path / "out"
    assert cli.main(["sweep", write(tmp_path, text), "--out", str(out), "--json"]) == 2
    err = capsys.readouterr().err
    assert "mujoco_timestep=0.003 must divide" in err and one_line(err)
    assert not out.exists()  # no store, no row: the fixed file can use the same folder
    # the same check as run's, with the same words
    assert cli.main(["run", "--plant", "mujoco", "--param", "mujoco_timestep=0.003"]) == 2
    assert "mujoco_timestep=0.003 must divide" in capsys.readouterr().err
    # one bad point of a grid is named with its values
    grid = '[base]\nplant = "mujoco"\nduration = 1.0\n[grid]\nmujoco_timestep = [0.005, 0.003]\n'
    assert cli.main(["sweep", write(tmp_path, grid, "g.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "episode (mujoco_timestep=0.003)" in err and one_line(err)
    assert not out.exists()


def test_a_study_beyond_the_run_budget_stops_before_anything_runs(tmp_path, capsys):
    # The same budget as run's (mjsat.budget): a 150 s FE episode of 1500 segments is
    # estimated at about 12 min and 2.9 GB, past the 10 min limit, and refused with it.
    text = "[base]\nduration = 150.0\n[grid]\nsegments = [20, 1500]\n"
    out = tmp_path / "out"
    assert cli.main(["sweep", write(tmp_path, text), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "segments=1500" in err and "MJSAT_MAX_SECONDS" in err and one_line(err)
    assert not out.exists()
    assert cli.main(["run", "--param", "segments=1500"]) == 2
    assert "MJSAT_MAX_SECONDS" in capsys.readouterr().err


# -- item 5: the summary counts the study's own rows -----------------------------------
def test_a_row_added_by_hand_is_ignored_and_reported(copy_of, capsys):
    db = copy_of / "results.sqlite"
    with sqlite3.connect(db) as conn:
        conn.execute(
            "INSERT INTO episodes SELECT 'f00d' || key, idx + 10, sample, point, spec, "
            "controller, status, message, cost, settling_time, metrics, diagnostics, "
            "wall_time, worker, finished FROM episodes LIMIT 1"
        )
        assert conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 3
    assert cli.main(["sweep", "summary", str(copy_of), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["episodes"], report["planned"], report["ignored"]) == (2, 2, 1)
    assert sum(c["episodes"] for c in report["controllers"].values()) == 2
    assert cli.main(["sweep", "summary", str(copy_of)]) == 0
    assert "ignored 1 row(s)" in capsys.readouterr().out
    assert cli.main(["sweep", "export", str(copy_of), "-o", str(copy_of / "r.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rows"] == 2


# -- item 7: a per-episode timeout -----------------------------------------------------
def _hang_one(tmp_path, monkeypatch, text=TINY):
    spec = write(tmp_path, text)
    keys = [e.key for e in specfile.load(spec).episodes]
    faults = fault_folder(tmp_path, {keys[0]: "hang"})
    monkeypatch.setenv(worker.FAULT_ENV, str(faults))
    return spec, keys


def test_a_hanging_episode_times_out_as_an_error_row_and_the_study_goes_on(
    tmp_path, monkeypatch, capsys
):
    spec, keys = _hang_one(tmp_path, monkeypatch)
    out = tmp_path / "out"
    clock = time.monotonic()
    # 5 s: the other episode takes 0.19 s on a quiet machine and needed more than 2 s when
    # CI's load reached 20 on two cores; 25 times its quiet time.
    argv = ["sweep", spec, "--out", str(out), "--workers", "2", "--timeout", "5", "--json"]
    assert cli.main(argv) == 0
    wall = time.monotonic() - clock
    result = json.loads(capsys.readouterr().out)
    rows = {r["key"]: r for r in result["rows"]}
    assert rows[keys[0]]["status"] == "error"
    assert rows[keys[0]]["message"].startswith("timed out") and "5 s" in rows[keys[0]]["message"]
    assert rows[keys[1]]["status"] == "ok", rows[keys[1]]
    assert (result["ran"], result["failed"], result["timeout"]) == (2, 1, 5.0)
    assert wall < 60  # start-up, 5 s of hang, a replaced worker: not a hang


def test_timeout_in_the_spec_file_and_bad_timeouts(tmp_path, capsys):
    study = specfile.load(write(tmp_path, "[sweep]\ntimeout = 90\n" + TINY))
    assert study.timeout == 90.0
    assert study.hash == specfile.load(write(tmp_path, TINY, "plain.toml")).hash
    for text, argv in (
        ("[sweep]\ntimeout = -1\n" + TINY, []),
        ("[sweep]\ntimeout = 'long'\n" + TINY, []),
        (TINY, ["--timeout", "nan"]),
        (TINY, ["--timeout", "0"]),
    ):
        spec = write(tmp_path, text, "t.toml")
        assert cli.main(["sweep", spec, "--out", str(tmp_path / "o"), *argv]) == 2
        err = capsys.readouterr().err
        assert "timeout" in err and one_line(err)
        assert not (tmp_path / "o").exists()


def test_a_hanging_episode_times_out_on_ray(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    spec, keys = _hang_one(tmp_path, monkeypatch)
    out = tmp_path / "out"
    # 20 s: a short episode on Ray took more than 8 s when CI's other jobs held the load
    # near 20 (Ray's own processes then wait for a core too); the hang still ends in 20 s.
    # The whole run then took more than 120 s (a cluster's start-up, 60 s and more at that
    # load, is in it): 300 s.
    proc = run(["sweep", spec, "--out", str(out), "--engine", "ray", "--workers", "2",
                "--timeout", "20", "--json"], limit=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = {r["key"]: r for r in json.loads(proc.stdout)["rows"]}
    assert rows[keys[0]]["status"] == "error" and "timed out" in rows[keys[0]]["message"]
    assert rows[keys[1]]["status"] == "ok"


# -- item 8: one Ctrl-C ----------------------------------------------------------------
def test_one_ctrl_c_stops_a_busy_sweep_at_once_and_a_rerun_resumes(tmp_path):
    spec, out, proc = start_busy(tmp_path, LONG_BUSY)  # still busy at the signal
    db = out / "results.sqlite"
    wait_for_rows(db, 3, proc)
    workers = pool_workers(proc.pid)
    assert workers
    clock = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    stopped = time.monotonic() - clock
    assert proc.returncode == 130
    assert one_line(stderr) and "interrupted" in stderr and stdout == ""
    # Within a second on a quiet machine (0.45-0.62 s measured); CI runs two suites at once
    # on two cores (once five, at a load near 20), so the test allows 3 s: what it guards
    # against is the old behaviour (three presses, a traceback, many seconds).
    assert stopped < 3.0, stopped
    assert not any(map(alive, workers))
    kept = count_rows(db)
    assert 3 <= kept < 40
    resumed = driver.run_sweep(spec, str(out), launch=driver.Launch(workers=2, progress=False))
    assert (resumed["reused"], resumed["ran"]) == (kept, 40 - kept)


# -- item 9: Ray -----------------------------------------------------------------------
def test_a_ray_address_where_nothing_answers_fails_in_seconds(tmp_path):
    pytest.importorskip("ray")
    clock = time.monotonic()
    proc = run(["sweep", write(tmp_path, TINY), "--out", str(tmp_path / "out"),
                "--engine", "ray", "--address", "127.0.0.1:1"])  # fmt: skip
    assert time.monotonic() - clock < 20
    assert proc.returncode == 2 and one_line(proc.stderr)
    assert "127.0.0.1:1" in proc.stderr and "no Ray cluster answers" in proc.stderr


def test_a_killed_driver_leaves_nothing_of_its_local_ray_cluster(tmp_path):
    pytest.importorskip("ray")
    spec = write(tmp_path, TINY)
    # every episode hangs: the sweep is busy for good
    faults = fault_folder(tmp_path, {e.key: "hang" for e in specfile.load(spec).episodes})
    proc = subprocess.Popen(
        mjsat_command(
            "sweep", spec, "--out", str(tmp_path / "out"), "--engine", "ray", "--workers", "2"
        ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, worker.FAULT_ENV: str(faults)},
    )
    # The agents that outlived a killed driver (ray::DashboardAgent, ray::RuntimeEnvAgent on
    # Ray 2.61) are named otherwise, or started later, by other Ray releases (2.40): wait for
    # the episodes to run, then for the tree to stop growing, and require that all of it dies.
    deadline = time.monotonic() + 180  # a local cluster took over 60 s to start at load 20
    tree: dict[int, str] = {}
    while time.monotonic() < deadline:
        tree = descendants({proc.pid: ""})
        if any("ray::run_episode" in cmdline(p) for p in tree):
            break
        time.sleep(0.2)
    else:
        proc.kill()
        raise AssertionError("the local cluster did not come up")
    for _ in range(25):  # up to 5 s more while the cluster still starts processes
        time.sleep(0.2)
        grown = descendants({proc.pid: ""})
        if set(grown) == set(tree):
            break
        tree = grown
    time.sleep(0.5)  # the reaper's next look at the tree
    proc.kill()
    proc.wait()
    left = [p for p in tree if p != proc.pid]
    deadline = time.monotonic() + 10
    while any(map(alive, left)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert [cmdline(p) for p in left if alive(p)] == []


# -- item 10: worker count and start-up ------------------------------------------------
def test_workers_are_capped_at_the_episodes_and_cpus_and_the_cap_is_said(tmp_path, capsys):
    argv = ["sweep", write(tmp_path, TINY), "--out", str(tmp_path / "out"), "--json"]
    assert cli.main(argv + ["--workers", "1000"]) == 0
    captured = capsys.readouterr()
    expected = min(2, driver.cpu_count())
    assert json.loads(captured.out)["workers"] == expected
    assert captured.err.count("\n") == 1 and "--workers 1000 capped at" in captured.err
    assert driver.worker_count(None, 5) == (min(5, driver.cpu_count()), None)
    assert driver.worker_count(8, 3, remote=True) == (
        3,
        "--workers 8 capped at 3 (the 3 episodes to run)",
    )


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_building_a_big_grid_shows_progress(tmp_path, capsys, monkeypatch):
    text = '[base]\nplant = "fe"\nduration = 0.05\n[grid]\nseed = ' + str(list(range(300))) + "\n"
    spec, out = write(tmp_path, text), str(tmp_path / "out")
    assert cli.main(["sweep", spec, "--out", out, "--json"]) == 0  # run once, quietly
    capsys.readouterr()
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(specfile, "PROGRESS_DELAY", 0.0)
    assert cli.main(["sweep", spec, "--out", out]) == 0  # everything reused
    assert "building episodes" in terminal.getvalue() and "300/300" in terminal.getvalue()


# -- item 12: damaged and hand-edited stores -------------------------------------------
@pytest.mark.parametrize("page", [1, 2, 3])
def test_a_damaged_page_is_refused_with_how_to_recover(copy_of, capsys, page):
    db = copy_of / "results.sqlite"
    with open(db, "r+b") as handle:
        handle.seek(page * 4096)
        handle.write(os.urandom(4096))
    assert cli.main(["sweep", "summary", str(copy_of)]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and "not a usable sweep store" in err and ".recover" in err


@pytest.mark.parametrize(
    "column, value",
    [("metrics", "garbage"), ("spec", "{}"), ("point", "[1, 2]"), ("diagnostics", "")],
)
def test_bad_json_in_a_row_is_refused_naming_the_row(copy_of, capsys, column, value):
    with sqlite3.connect(copy_of / "results.sqlite") as conn:
        key = conn.execute("SELECT key FROM episodes LIMIT 1").fetchone()[0]
        conn.execute(f"UPDATE episodes SET {column} = ? WHERE key = ?", (value, key))
    for reader in (["summary"], ["export", "-o", str(copy_of / "r.csv")]):
        assert cli.main(["sweep", reader[0], str(copy_of), *reader[1:]]) == 2
        err = capsys.readouterr().err
        assert one_line(err) and key in err and f"bad {column} column" in err
        assert "DELETE FROM episodes" in err


def test_a_file_that_is_no_store_is_refused(tmp_path, capsys):
    for content in (b"", b"not a database at all" * 300):
        (tmp_path / "results.sqlite").write_bytes(content)
        assert cli.main(["sweep", "summary", str(tmp_path)]) == 2
        assert one_line(capsys.readouterr().err)


# -- item 13: two drivers at once ------------------------------------------------------
def test_two_drivers_started_together_both_succeed_with_right_counts(tmp_path):
    # the race itself (both find the folder fresh) is hammered below, in threads
    spec, out = write(tmp_path, TINY), str(tmp_path / "out")
    argv = mjsat_command("sweep", spec, "--out", out, "--workers", "1", "--json")
    procs = [
        subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        r = json.loads(stdout)
        # ran: what this driver ran (rows the other stored first are not written twice)
        assert r["ran"] + r["reused"] == r["episodes"] == 2 and r["failed"] == 0
    with sqlite3.connect(os.path.join(out, "results.sqlite")) as conn:
        assert conn.execute("SELECT COUNT(DISTINCT key), COUNT(*) FROM episodes").fetchone() == (
            2,
            2,
        )


def test_many_stores_opened_and_bound_at_once_on_a_fresh_folder(tmp_path):
    study = specfile.load(write(tmp_path, TINY))
    for attempt in range(5):
        folder = str(tmp_path / f"fresh{attempt}")
        errors = []
        start = threading.Barrier(6)

        def open_and_bind(folder=folder, errors=errors, start=start):
            start.wait()
            try:
                with Store(folder, create=True) as store:
                    store.bind(study, "study.toml")
            except Exception as exc:  # noqa: BLE001 - collected for the assert
                errors.append(repr(exc))

        threads = [threading.Thread(target=open_and_bind) for _ in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert errors == []
        with Store(folder) as store:
            assert store.meta()["hash"] == study.hash


# -- item 14: read-only and full places ------------------------------------------------
def test_a_store_in_a_read_only_folder_can_be_read(copy_of):
    proc = readonly(copy_of, ["sweep", "summary", str(copy_of), "--json"])
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["episodes"] == 2 and proc.stderr == ""


def test_export_and_figures_into_a_read_only_folder_are_refused_first(copy_of, tmp_path):
    target = tmp_path / "ro"
    target.mkdir()
    for argv in (
        ["sweep", "export", str(copy_of), "-o", str(target / "rows.csv")],
        ["sweep", "figures", str(copy_of), "-o", str(target)],
    ):
        proc = readonly(target, argv)
        assert proc.returncode == 2 and one_line(proc.stderr), proc.stderr
        assert "cannot be written" in proc.stderr
    assert os.listdir(target) == []


def test_a_write_that_fails_midway_is_exit_1_and_leaves_nothing(copy_of, tmp_path):
    target = tmp_path / "rows.csv"
    with sqlite3.connect(copy_of / "results.sqlite") as conn:  # a row of 200 kB: a big CSV
        big = json.dumps({"note": "x" * 200_000})
        conn.execute("UPDATE episodes SET diagnostics = ? WHERE idx = 0", (big,))

    def small_files():  # files of at most 64 KiB (SQLite's WAL index takes 32): no CSV
        resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))

    proc = run(["sweep", "export", str(copy_of), "-o", str(target)], preexec_fn=small_files)
    assert proc.returncode == 1 and one_line(proc.stderr), proc.stderr
    assert "failed" in proc.stderr and str(target) in proc.stderr
    assert os.listdir(tmp_path) == ["copy"]  # neither the file nor a part of it


def test_a_store_that_cannot_grow_stops_the_sweep_with_exit_1_and_keeps_its_rows(tmp_path):
    spec, out = write(tmp_path, BUSY), tmp_path / "out"

    def small_files():  # files of at most 96 KiB: the store fills up after a few rows
        resource.setrlimit(resource.RLIMIT_FSIZE, (98304, 98304))

    proc = run(
        ["sweep", spec, "--out", str(out), "--workers", "2", "--json"], preexec_fn=small_files
    )
    assert proc.returncode == 1 and one_line(proc.stderr), proc.stderr
    assert "could not be read or written" in proc.stderr and proc.stdout == ""
    kept = count_rows(out / "results.sqlite")
    assert 1 <= kept < 40
    resumed = driver.run_sweep(spec, str(out), launch=driver.Launch(workers=2, progress=False))
    assert (resumed["reused"], resumed["ran"], resumed["failed"]) == (kept, 40 - kept, 0)


# -- item 16: no warnings on stderr ----------------------------------------------------
def test_figures_of_an_all_failed_store_and_worker_warnings_stay_off_stderr(tmp_path, monkeypatch):
    spec = write(tmp_path, TINY)
    keys = [e.key for e in specfile.load(spec).episodes]
    faults = fault_folder(tmp_path, {keys[0]: "raise", keys[1]: "warn"})
    out = tmp_path / "out"
    env = {**os.environ, worker.FAULT_ENV: str(faults)}
    proc = run(["sweep", spec, "--out", str(out), "--workers", "2", "--json"], env=env)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    rows = {r["key"]: r for r in json.loads(proc.stdout)["rows"]}
    assert rows[keys[1]]["status"] == "ok"
    with Store(str(out)) as store:
        diagnostics = {r["key"]: r["diagnostics"] for r in store.rows()}
    assert diagnostics[keys[1]]["warnings"] == [
        "RuntimeWarning: injected warning (" + worker.FAULT_ENV + ")"
    ]
    # all failed: the warned episode is made an error row too
    with sqlite3.connect(out / "results.sqlite") as conn:
        conn.execute("UPDATE episodes SET status = 'error', metrics = '{}', cost = NULL")
    proc = run(["sweep", "figures", str(out)])
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert sorted(f for f in os.listdir(out) if f.endswith(".png")) == ["sweep_cost_cdf.png"]
