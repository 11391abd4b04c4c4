"""``mjsat evaluate``, the tracks, the scoring rule and the scorecard, against
independent references: the runs themselves (``experiment.run`` of each
episode), the closed-form Clopper–Pearson interval, sorted tails for the
CVaR, and hand-counted wins."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from mjsat import cli, experiment
from mjsat.control.base import Controller
from mjsat.errors import ParameterError
from mjsat.evaluate import command, leaderboard, scoring, tracks
from mjsat.plugins import controller_factory
from mjsat.spec import RunSpec
from mjsat.sweep.driver import Launch
from tests.support import assert_same_table

DATA = Path(__file__).resolve().parent / "data"
LEADERBOARD = Path(__file__).resolve().parent.parent / "docs" / "leaderboard.md"
#: How the tests run their evaluations: locally, without progress bars.
QUIET = Launch(progress=False)


# -- tracks ---------------------------------------------------------------------------
def test_every_shipped_track_is_the_version_on_record():
    """A track whose episodes change needs a new version: the hash of every shipped
    version is recorded in tests/data/tracks.json (add the new one there)."""
    recorded = json.loads((DATA / "tracks.json").read_text())
    for name in tracks.TRACKS:
        track = tracks.load(name)
        versions = recorded[name]
        assert str(track.version) in versions, f"track {name} v{track.version} is not on record"
        assert versions[str(track.version)] == track.hash, (
            f"track {name} changed without a new version: its hash is {track.hash}, "
            f"v{track.version} was {versions[str(track.version)]}"
        )


@pytest.mark.parametrize(
    "name, counts",
    [
        ("quick", {"fe": 3}),
        ("paper", {"fe": 3, "mujoco": 3}),
        ("limits", {"fe": 3, "mujoco": 3}),
        ("vibration", {"fe": 1, "mujoco": 1}),
        ("robustness", {"fe": 100, "mujoco": 20}),
    ],
)
def test_tracks_have_their_episodes(name, counts):
    track = tracks.load(name)
    assert {p: len(track.study(p, {"controller": "pd"}).episodes) for p in track.plants} == counts


def test_track_episodes_are_what_the_track_says():
    paper = tracks.load("paper").study("mujoco", {"controller": "lyapunov"})
    assert [e.spec.scenario for e in paper.episodes] == ["nominal", "uncertainty", "noise"]
    assert {(e.spec.plant, e.spec.duration, e.spec.seed) for e in paper.episodes} == {
        ("mujoco", 150.0, 0)
    }
    limits = [e.spec for e in tracks.load("limits").study("fe", {"controller": "pd"}).episodes]
    assert [(s.scenario, s.torque_limit) for s in limits] == [
        ("saturation", None),
        ("sensor_noise", None),
        ("sensor_noise", 0.5),
    ]
    (impulse,) = tracks.load("vibration").study("fe", {"controller": "pd"}).episodes
    assert (impulse.spec.reference, impulse.spec.impulse) == (0.0, 20.0)


def test_robustness_on_mujoco_is_the_first_twenty_fe_plants():
    track = tracks.load("robustness")
    fe = track.study("fe", {"controller": "pd"}).episodes
    mj = track.study("mujoco", {"controller": "pd"}).episodes
    assert [e.spec.params for e in mj] == [e.spec.params for e in fe[:20]]
    assert [e.sample for e in mj] == list(range(20))
    ei = np.array([e.spec.params.EI for e in fe])
    assert 60.0 <= ei.min() and ei.max() <= 240.0 and len(set(ei)) == 100


@pytest.mark.parametrize(
    "text, message",
    [
        ("[base]\nseed = 0\n", "has no \\[track\\] table"),
        ('[track]\nname = "other"\nversion = 1\n', "must be the file's stem"),
        ('[track]\nname = "t"\nversion = 0\n', "version=0 must be an integer >= 1"),
        ('[track]\nname = "t"\nversion = 1\n[base]\ncontroller = "pd"\n', "sets 'controller'"),
        ('[track]\nname = "t"\nversion = 1\nscore = "speed"\n', "'speed'"),
        ('[track]\nname = "t"\nversion = 1\ncolour = 1\n', "'colour'"),
    ],
)
def test_bad_tracks_are_named(text, message):
    with pytest.raises(ParameterError, match=message):
        tracks.parse(text, "t")


def test_an_unknown_track_is_named():
    with pytest.raises(ParameterError, match="'fast'.*quick"):
        tracks.load("fast")


# -- the scoring rule ---------------------------------------------------------------
def test_cvar_is_the_mean_of_the_worst_five_percent():
    costs = list(range(1, 101))  # the worst 5 of 100: 96..100
    assert scoring.cvar([float(c) for c in costs]) == np.mean([96, 97, 98, 99, 100])
    assert scoring.cvar([3.0, 1.0, 2.0]) == 3.0  # fewer than 20: the worst one
    assert scoring.cvar([]) is None


def _row(sample, cost, status="ok", controller="c"):
    return {
        "status": status,
        "sample": sample,
        "spec": {"controller": controller, "plant": "fe", "seed": 0},
        "metrics": {"cost": cost, "modal_energy_tail": [cost, 0.0, 0.0]},
        "diagnostics": {},
    }


def test_paired_wins_count_and_interval_are_clopper_pearson():
    mine = [_row(i, c) for i, c in enumerate([1.0, 5.0, 2.0, 8.0, 0.5, 3.0, 4.0])]
    theirs = [_row(i, c, controller="b") for i, c in enumerate([2.0, 4.0, 3.0, 9.0, 1.0, 2.0, 5.0])]
    theirs[3]["status"] = "diverged"  # a diverged baseline episode is a win
    wins = scoring.paired_wins(mine, theirs, "tracking")
    assert (wins["pairs"], wins["wins"]) == (7, 5)
    # the exact interval in closed form, from the beta distribution
    lo, hi = stats.beta.ppf(0.025, 5, 3), stats.beta.ppf(0.975, 6, 2)
    np.testing.assert_allclose(wins["win_rate_ci"], [lo, hi], rtol=1e-9)
    by_vibration = scoring.paired_wins(mine, theirs, "vibration")
    assert by_vibration["wins"] == 5  # the same numbers as the modal energy


def test_the_gate_names_every_failure():
    row = {"episodes": 4, "diverged": 1, "error": 0, "over_limit_steps": 12}
    assert scoring.gate(row) == [
        "1 of 4 episodes diverged",
        "asked beyond the actuator limit at 12 control steps",
    ]
    assert scoring.gate({"episodes": 4, "diverged": 0, "error": 0, "over_limit_steps": 0}) == []


# -- evaluate --------------------------------------------------------------------------
class _Greedy(Controller):
    """Asks for twice the actuator limit it is told, always (a controller that
    ignores its limit)."""

    name = "greedy"

    def __init__(self, limit):
        self.limit = limit

    def __call__(self, measurement, reference):
        return 2.0 * (self.limit or 1.0) * (1.0 if measurement.tip_angle < reference else -1.0)


@controller_factory(uses_data=False)
def greedy(context, config):
    return _Greedy(context.torque_limit)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``pd`` with two baselines on the quick track, into one folder."""
    out = tmp_path_factory.mktemp("evaluate")
    first = command.evaluate(
        "pd", ["quick"], out=str(out), baselines=["none", "lyapunov"], launch=QUIET
    )
    return out, first


def test_the_scorecard_is_the_runs(quick):
    out, first = quick
    assert (first["episodes"], first["ran"], first["reused"]) == (9, 9, 0)
    card = json.loads((out / "scorecard.json").read_text())
    assert card["schema"] == "mjsat-scorecard/1" and card["gate"]["passed"]
    assert [(r["controller"], r["role"]) for r in card["rows"]] == [
        ("pd", "candidate"),
        ("none", "baseline"),
        ("lyapunov", "baseline"),
    ]
    track = tracks.load("quick")
    assert {(r["track"], r["version"], r["track_hash"]) for r in card["rows"]} == {
        ("quick", 1, track.hash)
    }
    # the candidate's numbers from the runs themselves, in this process
    specs: list[RunSpec] = [e.spec for e in track.study("fe", {"controller": "pd"}).episodes]
    results = [experiment.run(s) for s in specs]
    pd_row = card["rows"][0]
    assert pd_row["cost_median"] == float(np.median([r.metrics["cost"] for r in results]))
    assert pd_row["peak_tip_deflection"] == max(r.metrics["max_tip_deflection"] for r in results)
    energies = np.median([r.metrics["modal_energy_tail"] for r in results], axis=0)
    assert [pd_row[f"modal_energy_{i}"] for i in (1, 2, 3)] == energies.tolist()
    settled = [r.metrics["settling_time"] for r in results if r.metrics["settling_time"]]
    assert pd_row["settle_rate_pct"] == 100.0 * len(settled) / 3
    # the win rate against a baseline, counted by hand
    none_runs = [experiment.run(s.replace(controller="none", config=None)) for s in specs]
    wins = sum(
        a.metrics["cost"] < b.metrics["cost"] for a, b in zip(results, none_runs, strict=True)
    )
    assert card["rows"][1]["win_rate_pct"] == 100.0 * wins / 3 and card["rows"][1]["pairs"] == 3


def test_a_second_controller_reuses_every_baseline_row(quick):
    out, _ = quick
    second = command.evaluate(
        "lqg", ["quick"], out=str(out), baselines=["none", "lyapunov"], launch=QUIET
    )
    assert (second["ran"], second["reused"]) == (3, 6)
    assert second["baselines"] == {"episodes": 6, "ran": 0, "reused": 6, "failed": 0}
    again = command.evaluate(
        "lqg", ["quick"], out=str(out), baselines=["none", "lyapunov"], launch=QUIET
    )
    assert (again["ran"], again["reused"]) == (0, 9)


def test_a_controller_beyond_its_limit_fails_the_gate_at_the_top(tmp_path):
    result = command.evaluate(
        "tests.test_evaluate:greedy",
        ["quick"],
        out=str(tmp_path),
        baselines=[],
        label="greedy",
        launch=QUIET,
    )
    gate = result["gate"]
    steps = 30.0 / 0.05  # the saturation episode: every step asks 1 N·m of a 0.5 N·m limit
    assert not gate["passed"]
    assert gate["reasons"] == [
        f"quick@1 on fe: asked beyond the actuator limit at {steps:.0f} control steps"
    ]
    md = (tmp_path / "scorecard.md").read_text().splitlines()
    assert md[2].startswith("**Safety gate FAILED: greedy")
    html = (tmp_path / "scorecard.html").read_text()
    assert '<p id="gate" class="failed">Safety gate FAILED' in html


def test_over_limit_steps_count_the_torque_asked_not_held():
    spec = RunSpec(controller="tests.test_evaluate:greedy", scenario="saturation", duration=1.0)
    result = experiment.run(spec)
    assert result.diagnostics["over_limit_steps"] == 20
    np.testing.assert_array_equal(np.abs(result.trajectory.torque), 0.5)  # what the plant held
    assert experiment.over_limit_steps([0.5, -0.5004, 0.5006], 0.5) == 1  # 1e-3 margin
    assert experiment.over_limit_steps([9.0], None) == 0


def test_html_cells_show_the_json_numbers(quick):
    out, _ = quick
    card = json.loads((out / "scorecard.json").read_text())
    html = (out / "scorecard.html").read_text()
    cells = re.findall(r'<td data-row="(\d+)" data-field="(\w+)">([^<]*)</td>', html)
    assert len(cells) >= 3 * 10
    for row, field, text in cells:
        value = card["rows"][int(row)].get(field)
        if value is None:
            assert text == "—"
        else:
            assert math.isclose(float(text), value, rel_tol=5e-4, abs_tol=1e-12), (field, text)


def test_leaderboard_quick_rows_match_docs(tmp_path):
    """docs/leaderboard.md is `mjsat leaderboard`'s output: its quick table is
    recomputed here (the timing columns, which differ from run to run, aside)."""
    if not LEADERBOARD.exists():
        pytest.skip("docs/leaderboard.md is not beside the tests")
    result = leaderboard.leaderboard(["quick"], out=str(tmp_path), launch=QUIET)
    heading = "quick@1 on fe"
    ours = leaderboard.parse_table(result["markdown"], heading)
    docs = leaderboard.parse_table(LEADERBOARD.read_text(), heading)
    builtin = [r for r in docs if r["controller"].strip("`") in command.BASELINES]

    # the ranks count controllers the page adds (the trained policy)
    assert_same_table(ours, builtin, drop=(*leaderboard.TIMING_COLUMNS, "rank"))


# -- the command line -----------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "pd", "--track", "fast", "--out", "X"], "track 'fast'"),
        (["evaluate", "pd"], "--out DIR"),
        (["evaluate", "pd", "--out", "X", "--param", "J=2"], "--param does not apply"),
        (["evaluate", "pd", "--out", "X", "--plants", "fe,rigid"], "plant 'rigid'"),
        (["evaluate", "nope", "--out", "X", "--baselines", ""], "nope"),
        (["evaluate", "pd", "--out", "X", "--label", "a b"], "label 'a b'"),
    ],
)
def test_bad_evaluate_input_exits_2_with_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err


def test_a_controller_file_names_its_bad_field(tmp_path, capsys):
    path = tmp_path / "mine.json"
    path.write_text('{"controller": "pd", "scenario": "noise"}')
    assert cli.main(["evaluate", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "'scenario'" in capsys.readouterr().err


def test_evaluate_on_ray_gives_the_local_rows(quick, tmp_path):
    """The same evaluation on a real local Ray cluster: the same rows, bit for bit (the
    same arithmetic in other processes), but the controller's timings."""
    ray = pytest.importorskip("ray")
    out, _ = quick
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        command.evaluate(
            "pd", ["quick"], out=str(tmp_path), baselines=["none", "lyapunov"],
            launch=Launch(engine="ray", workers=2, progress=False),
        )  # fmt: skip
    finally:
        ray.shutdown()
    # the local card of the same evaluation (every row reused from the first run)
    command.evaluate("pd", ["quick"], out=str(out), baselines=["none", "lyapunov"], launch=QUIET)

    def rows(folder):
        card = json.loads((folder / "scorecard.json").read_text())
        timing = ("step_us", "step_p99_us")
        return [{k: v for k, v in r.items() if k not in timing} for r in card["rows"]]

    assert rows(tmp_path) == rows(out)


def test_a_controller_given_twice_is_one_row(quick):
    """A built-in under a label of its own is that baseline: it is run (and shown) once."""
    out, _ = quick
    result = command.evaluate(
        "pd",
        ["quick"],
        out=str(out),
        baselines=["pd", "none"],
        label="mine",
        launch=QUIET,
    )
    card = json.loads((out / "scorecard.json").read_text())
    assert [r["controller"] for r in card["rows"]] == ["mine", "none"]
    assert result["episodes"] == 6
