"""Sweeps: spec files, the local and Ray engines, the resumable store, the readers.

Ray runs as a real local cluster (2 CPUs) started by this module and shut
down by it; the episodes are short FE runs.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import sqlite3
import subprocess
import time

import numpy as np
import pytest

from mjsat import cli
from mjsat.spec import RunSpec, make_spec
from mjsat.sweep import driver, export, specfile, summary, worker
from mjsat.sweep.store import Store
from tests.support import (
    alive,
    count_rows,
    fault_folder,
    run_mjsat,
    start_sweep,
    stored,
    write,
)

#: Three plant samples × (pd, lyapunov, deepc) on the FE plant, 6 s each.
STUDY = """
[sweep]
name = "pairs"
[base]
plant = "fe"
duration = 6.0
data.samples = 400
data.pulse_duration = 60.0
[grid]
controller = ["pd", "lyapunov", "deepc"]
[random]
samples = 3
seed = 7
EI = [80.0, 200.0]
J = [300.0, 600.0]
"""

#: 48 short episodes: enough that a driver can be killed half-way.
MANY = """
[base]
plant = "fe"
duration = 20.0
scenario = "noise"
[grid]
controller = ["pd", "lyapunov"]
seed = [0, 1, 2, 3, 4, 5]
[random]
samples = 4
seed = 3
J = [300.0, 600.0]
"""


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    """The STUDY run on the local engine: (spec path, store folder, result)."""
    folder = tmp_path_factory.mktemp("pairs")
    spec = write(folder, STUDY)
    result = driver.run_sweep(
        spec, str(folder / "local"), launch=driver.Launch(workers=2, progress=False)
    )
    return spec, folder / "local", result


# -- spec files ------------------------------------------------------------------
def test_episodes_are_samples_times_grid_from_a_latin_hypercube(tmp_path):
    from scipy.stats import qmc

    study = specfile.load(write(tmp_path, STUDY))
    assert [e.index for e in study.episodes] == list(range(9))
    assert [e.sample for e in study.episodes] == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    draws = qmc.scale(qmc.LatinHypercube(d=2, seed=7).random(3), [80, 300], [200, 600])
    for e in study.episodes:
        EI, J = draws[e.sample]
        assert e.point == {"EI": EI, "J": J, "controller": e.spec.controller}
        expected = make_spec(
            plant="fe",
            duration=6.0,
            controller=e.spec.controller,
            EI=EI,
            J=J,
            **{"data.samples": 400, "data.pulse_duration": 60.0},
        )
        assert e.spec == expected and e.key == expected.key
    # Latin: each range's 3 values fall in 3 different thirds of it
    for column, (lo, hi) in enumerate([(80, 200), (300, 600)]):
        strata = sorted(int(3 * (v - lo) / (hi - lo)) for v in draws[:, column])
        assert strata == [0, 1, 2]


def test_same_run_twice_in_a_grid_is_one_episode(tmp_path):
    text = (
        '[base]\nplant = "fe"\n[grid]\ncontroller = ["lyapunov", "deepc"]\n'
        '"data.samples" = [400, 800]\n'
    )
    study = specfile.load(write(tmp_path, text))
    # Lyapunov ignores DeePC's data: its two grid points are one run
    assert [e.spec.controller for e in study.episodes] == ["lyapunov", "deepc", "deepc"]
    assert len({e.key for e in study.episodes}) == 3


BAD_SPECS = [
    ("[grd]\nseed = [0]\n", "grd"),  # unknown table
    ("[base]\nplnat = 'fe'\n", "plnat"),  # unknown field
    ("[grid]\ndata.sampels = [400]\ncontroller = ['deepc']\n", "sampels"),  # unknown sub-field
    ("[random]\nsamples = 2\nEI = [200.0, 80.0]\n", "EI"),  # lo >= hi
    ("[random]\nsamples = 2\nJ = ['a', 'b']\n", "J"),  # non-numeric range
    ("[random]\nsamples = 2\nJ = [1.0, 2.0, 3.0]\n", "J"),  # not a pair
    ("[random]\nsamples = 0\nJ = [1.0, 2.0]\n", "samples"),  # no samples
    ("[random]\nJ = [1.0, 2.0]\n", "samples"),  # samples missing
    ("[grid]\nseed = []\n", "seed"),  # empty grid
    ("[grid]\nseed = 3\n", "seed"),  # not a list
    ("[grid]\ncontroller = ['pd', 'x']\n", "controller"),  # bad value
    ("[base]\nEI = -1.0\n", "EI"),  # bad value
    ("[base]\nseed = 1\n[grid]\nseed = [0]\n", "seed"),  # set twice
    ("[sweep]\nnmae = 'x'\n", "nmae"),  # unknown [sweep] key
    ("[base\n", "TOML"),  # not TOML
]


@pytest.mark.parametrize("text, key", BAD_SPECS)
def test_bad_spec_exits_2_naming_the_key_before_anything_runs(tmp_path, capsys, text, key):
    spec = write(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["sweep", spec, "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert key in captured.err and captured.err.count("\n") == 1
    assert not out.exists()


# -- engines and store -------------------------------------------------------------
def test_rows_are_the_runs_and_local_equals_ray_bit_for_bit(pairs, ray_cluster, tmp_path):
    spec, local, result = pairs
    assert (result["episodes"], result["ran"], result["reused"]) == (9, 9, 0)
    rows = stored(local)
    # every row is exactly what the run gives in this process
    for e in specfile.load(spec).episodes:
        metrics, _ = worker.execute(e.spec)
        assert rows[e.key] == ("ok", metrics)
    on_ray = driver.run_sweep(
        spec, str(tmp_path / "ray"), launch=driver.Launch(engine="ray", workers=2, progress=False)
    )
    assert on_ray["ran"] == 9
    assert stored(tmp_path / "ray") == rows


def test_rerun_recomputes_nothing(pairs):
    spec, local, first = pairs
    again = driver.run_sweep(spec, str(local), launch=driver.Launch(workers=2, progress=False))
    assert (again["ran"], again["reused"], again["episodes"]) == (0, 9, 9)
    assert again["rows"] == first["rows"]


def test_store_refuses_another_study_but_not_a_new_comment(pairs, tmp_path, capsys):
    local = pairs[1]
    other = write(tmp_path, STUDY.replace("seed = 7", "seed = 8"), "other.toml")
    assert cli.main(["sweep", other, "--out", str(local)]) == 2
    assert "another study" in capsys.readouterr().err
    commented = write(tmp_path, "# the same study\n" + STUDY, "commented.toml")
    assert driver.run_sweep(commented, str(local), launch=driver.Launch(progress=False))["ran"] == 0


def test_driver_killed_mid_sweep_resumes_to_the_same_rows(tmp_path):
    spec = write(tmp_path, MANY)
    killed = tmp_path / "killed"
    proc = start_sweep(spec, killed, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    db = killed / "results.sqlite"
    deadline = time.monotonic() + 120
    count = 0
    while count < 5 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
        if db.exists():
            count = count_rows(db)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with sqlite3.connect(db) as conn:
        partial, workers = zip(*conn.execute("SELECT key, worker FROM episodes"), strict=True)
    assert 5 <= len(partial) < 48
    # the orphaned pool workers notice their driver's death and exit
    pids = {int(w.rsplit(":", 1)[1]) for w in workers}
    deadline = time.monotonic() + 15
    while any(map(alive, pids)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(alive, pids))
    resumed = driver.run_sweep(spec, str(killed), launch=driver.Launch(workers=2, progress=False))
    assert (resumed["ran"], resumed["reused"]) == (48 - len(partial), len(partial))
    whole = driver.run_sweep(
        spec, str(tmp_path / "whole"), launch=driver.Launch(workers=2, progress=False)
    )
    assert stored(killed) == stored(tmp_path / "whole")
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM episodes").fetchone() == (
            48,
            48,
        )
    assert resumed["rows"] == whole["rows"]


@pytest.mark.parametrize("engine", ["local", "ray"])
def test_worker_killed_mid_episode_is_retried(pairs, tmp_path, monkeypatch, engine, request):
    if engine == "ray":
        request.getfixturevalue("ray_cluster")
    spec, local, _ = pairs
    keys = [e.key for e in specfile.load(spec).episodes]
    faults = fault_folder(tmp_path, {key: "once" for key in keys[1:3]})
    monkeypatch.setenv(worker.FAULT_ENV, str(faults))
    out = tmp_path / engine
    result = driver.run_sweep(
        spec, str(out), launch=driver.Launch(engine=engine, workers=2, progress=False)
    )
    assert list(faults.iterdir()) == []  # both workers did die once
    assert result["ran"] == 9 and result["failed"] == 0
    assert stored(out) == stored(local)


def test_a_worker_that_always_dies_is_an_error_row_and_spares_the_others(
    pairs, tmp_path, monkeypatch
):
    spec, local, _ = pairs
    keys = [e.key for e in specfile.load(spec).episodes]
    faults = fault_folder(tmp_path, {keys[4]: "always"})
    monkeypatch.setenv(worker.FAULT_ENV, str(faults))
    out = tmp_path / "out"
    result = driver.run_sweep(spec, str(out), launch=driver.Launch(workers=2, progress=False))
    rows = {r["key"]: r for r in result["rows"]}
    assert rows[keys[4]]["status"] == "error"
    assert "died 4 times" in rows[keys[4]]["message"]
    expected = stored(local)
    del expected[keys[4]]
    assert {k: v for k, v in stored(out).items() if k != keys[4]} == expected


def test_cli_ray_engine_starts_its_own_cluster_and_keeps_stdout_json(pairs, tmp_path):
    spec, local, _ = pairs
    keys = [e.key for e in specfile.load(spec).episodes]
    faults = fault_folder(tmp_path, {keys[0]: "once", keys[4]: "always"})
    out = tmp_path / "ray"
    argv = ["sweep", spec, "--out", str(out), "--engine", "ray", "--workers", "2", "--json"]
    proc = run_mjsat(*argv, timeout=300, env={**os.environ, worker.FAULT_ENV: str(faults)})
    assert proc.returncode == 0, proc.stderr
    # Ray reports the killed workers, on stderr: stdout is the JSON object alone
    assert "worker died" in proc.stderr
    result = json.loads(proc.stdout)
    assert (result["ran"], result["failed"]) == (9, 1) and proc.stdout.count("\n") == 1
    rows = stored(out)
    status, metrics = rows.pop(keys[4])
    assert status == "error" and metrics == {}
    assert "WorkerCrashedError" in {r["key"]: r for r in result["rows"]}[keys[4]]["message"]
    expected = stored(local)
    del expected[keys[4]]
    assert rows == expected


def test_diverged_and_failed_episodes_are_rows(tmp_path):
    text = (
        '[base]\nduration = 5.0\ncontroller = "lyapunov"\n'
        '[grid]\npreset = ["reproduce", "as_written"]\n'
    )
    result = driver.run_sweep(
        write(tmp_path, text),
        str(tmp_path / "out"),
        launch=driver.Launch(workers=1, progress=False),
    )
    ok, diverged = result["rows"]
    assert ok["status"] == "ok" and ok["metrics"]["cost"] > 0
    # the printed law diverges under the 0.05 s hold (docs/REPRODUCTION.md)
    assert diverged["status"] == "diverged" and "diverged at t=" in diverged["message"]
    assert diverged["metrics"] == {} and result["failed"] == 1


def test_an_exception_in_an_episode_is_an_error_row_and_param_sets_base(
    tmp_path, capsys, monkeypatch
):
    text = '[base]\nplant = "fe"\nduration = 1.0\n[grid]\nseed = [0, 1]\n'
    spec = write(tmp_path, text)
    keys = [e.key for e in specfile.load(spec, {"J": 500.0}).episodes]
    faults = fault_folder(tmp_path, {keys[1]: "raise"})  # the episode raises in its worker
    monkeypatch.setenv(worker.FAULT_ENV, str(faults))
    argv = [
        "sweep",
        spec,
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--json",
        "--param",
        "J=500",
    ]
    assert cli.main(argv) == 0
    fine, failed = json.loads(capsys.readouterr().out)["rows"]
    assert fine["status"] == "ok" and fine["spec"]["params"]["J"] == 500.0
    assert failed["status"] == "error"
    assert failed["message"].startswith("RuntimeError: injected fault")
    # --param may not set a field the file sweeps
    assert cli.main(argv[:-1] + ["seed=3"]) == 2
    assert "seed" in capsys.readouterr().err


def test_json_output_of_a_sweep(pairs, capsys):
    spec, local, _ = pairs
    assert cli.main(["sweep", spec, "--out", str(local), "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert captured.err == ""
    assert {k: result[k] for k in ("episodes", "ran", "reused", "failed")} == {
        "episodes": 9,
        "ran": 0,
        "reused": 9,
        "failed": 0,
    }
    assert result["store"] == str(local / "results.sqlite")
    row = result["rows"][0]
    assert set(row) >= {"key", "status", "spec", "metrics"}
    assert RunSpec.from_dict(row["spec"]).key == row["key"]


# -- readers -----------------------------------------------------------------------
def test_summary_pairs_and_counts_by_hand(pairs, capsys):
    _, local, result = pairs
    assert cli.main(["sweep", "summary", str(local), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = result["rows"]
    cost = {(r["sample"], r["spec"]["controller"]): r["metrics"]["cost"] for r in rows}
    wins = sum(cost[(s, "deepc")] < cost[(s, "lyapunov")] for s in range(3))
    w = report["deepc_vs_lyapunov"]
    assert (w["pairs"], w["wins"]) == (3, wins)
    assert w["win_rate_ci"][0] <= w["win_rate"] <= w["win_rate_ci"][1]
    for name in ("pd", "lyapunov", "deepc"):
        c = report["controllers"][name]
        costs = [cost[(s, name)] for s in range(3)]
        assert c["cost_median"] == float(np.median(costs))
        lo, hi = c["cost_ci"]
        assert min(costs) <= lo <= c["cost_median"] <= hi <= max(costs)
        settled = sum(
            r["metrics"]["settling_time"] is not None
            for r in rows
            if r["spec"]["controller"] == name
        )
        assert c["settle_rate"] == settled / 3


def test_bootstrap_interval_of_the_median_matches_its_asymptotic_width():
    # median of n normal draws: standard error sqrt(pi / 2) sigma / sqrt(n)
    values = np.random.default_rng(1).normal(10.0, 2.0, 400)
    median, (lo, hi) = summary.median_interval(values)
    assert lo < median < hi
    expected = 2 * 1.959964 * math.sqrt(math.pi / 2) * 2.0 / math.sqrt(400)
    assert hi - lo == pytest.approx(expected, rel=0.25)
    assert summary.median_interval(values) == (median, [lo, hi])  # seeded


def test_export_csv_and_parquet_hold_the_stored_numbers(pairs, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    _, local, result = pairs
    path = tmp_path / "rows.csv"
    assert export.export(str(local), str(path))["rows"] == 9
    with open(path, newline="") as handle:
        records = list(csv.DictReader(handle))
    table = pq.read_table(export.export(str(local), str(tmp_path / "rows.parquet"))["path"])
    parquet = table.to_pylist()
    for row, rec, par in zip(result["rows"], records, parquet, strict=True):
        assert rec["key"] == par["key"] == row["key"]
        assert float(rec["cost"]) == par["cost"] == row["metrics"]["cost"]
        assert float(rec["EI"]) == par["EI"] == row["point"]["EI"]
        assert rec["controller"] == par["controller"] == row["spec"]["controller"]


def test_figures_plot_the_settle_rate_per_parameter(tmp_path):
    text = (
        '[base]\nplant = "fe"\nduration = 60.0\n[grid]\ncontroller = ["pd", "lyapunov"]\n'
        "J = [200.0, 400.0, 3000.0]\n"
    )
    out = tmp_path / "out"
    result = driver.run_sweep(
        write(tmp_path, text), str(out), launch=driver.Launch(workers=2, progress=False)
    )
    files = cli.main(["sweep", "figures", str(out)])
    assert files == 0
    assert sorted(os.listdir(out)) == ["results.sqlite", "sweep_cost_cdf.png", "sweep_settle_J.png"]
    from mjsat.sweep import figures

    with Store(str(out)) as store:
        fig = figures.settle_rate(store.rows(), "J")
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    for name in ("pd", "lyapunov"):
        by_j = {
            r["spec"]["params"]["J"]: float(r["metrics"]["settling_time"] is not None)
            for r in result["rows"]
            if r["spec"]["controller"] == name
        }
        assert list(lines[name].get_xdata()) == sorted(by_j)
        assert list(lines[name].get_ydata()) == [by_j[j] for j in sorted(by_j)]


def test_readers_need_a_store_and_their_arguments(tmp_path, capsys):
    for argv in (
        ["sweep", "summary", str(tmp_path)],
        ["sweep", "summary"],
        ["sweep", "export", str(tmp_path), "-o", str(tmp_path / "x.txt")],
        ["sweep", "summary", str(tmp_path), "--engine", "ray"],
        ["sweep", str(tmp_path / "s.toml")],
    ):
        assert cli.main(argv) == 2
        assert capsys.readouterr().err.count("\n") == 1
