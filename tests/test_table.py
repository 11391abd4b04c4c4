import json
import pathlib

import pytest

from mjsat import table as tbl
from mjsat.errors import ParameterError
from mjsat.spec import make_spec

QUICK = {"data.samples": 300, "data.pulse_duration": 60.0}

DATA = pathlib.Path(__file__).parent / "data"
PAPER = json.loads((DATA / "paper_table.json").read_text())


def test_paper_figures_match_the_reference_file():
    for (controller, scenario), (cost, settling) in tbl.PAPER.items():
        assert cost == PAPER["cost"][controller][scenario]
        assert settling == PAPER["settling_time"][controller][scenario]


def test_same_seed_same_table_bit_for_bit():
    a = tbl.table(["fe", "mujoco"], make_spec(seed=4, duration=10.0, **QUICK))
    b = tbl.table(["fe", "mujoco"], make_spec(seed=4, duration=10.0, **QUICK))
    c = tbl.table(["fe"], make_spec(seed=5, duration=10.0, **QUICK))
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    noisy = [r["cost"] for r in a["rows"] if r["plant"] == "fe" and r["scenario"] == "noise"]
    other = [r["cost"] for r in c["rows"] if r["scenario"] == "noise"]
    assert noisy != other  # the seed moves the noise and the data
    assert len(a["rows"]) == 12
    text = tbl.format_table(a)
    assert "2741" in text and "2287" in text and "mujoco" in text


def test_progress_and_errors():
    seen = []
    tbl.table(["fe"], make_spec(duration=1.0, **QUICK), progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (120, 120) and all(t == 120 for _, t in seen)
    assert [d for d, _ in seen] == list(range(1, 121))
    with pytest.raises(ParameterError, match="fe, mujoco"):
        tbl.table(["ode"])
    with pytest.raises(ParameterError):
        tbl.table([])
    with pytest.raises(ParameterError, match="nominal, uncertainty, noise"):
        tbl.table(["fe"], scenarios=["storm"])
    with pytest.raises(ParameterError, match="twice"):
        tbl.table(["fe"], scenarios=["noise", "noise"])


def test_rows_carry_their_spec_key():
    specs = tbl.table_specs(["fe"], make_spec(duration=1.0, **QUICK), scenarios=["nominal"])
    assert [(s.controller, s.scenario) for s in specs] == [
        ("lyapunov", "nominal"),
        ("deepc", "nominal"),
    ]
    result = tbl.table(["fe"], make_spec(duration=1.0, **QUICK), scenarios=["nominal"])
    assert [r["key"] for r in result["rows"]] == [s.key for s in specs]


def test_diverged_cells_are_reported_not_raised():
    result = tbl.table(["fe"], make_spec(duration=60.0, preset="as_written", **QUICK))
    rows = {(r["controller"], r["scenario"]): r for r in result["rows"]}
    assert (
        rows[("lyapunov", "nominal")]["diverged"] and rows[("lyapunov", "nominal")]["cost"] is None
    )
    json.dumps(result, allow_nan=False)
    assert "diverged" in tbl.format_table(result)


def test_rerun_recording(tmp_path):
    from tests.test_record import read_columns

    path = tmp_path / "table.rrd"
    result = tbl.table(["fe"], make_spec(duration=2.0, **QUICK), rerun=str(path))
    columns = read_columns(path)
    for row in result["rows"]:
        entity = f"/fe/{row['controller']}/{row['scenario']}/tip_angle"
        assert len(columns[entity]["sim_time"]) == 40  # 2 s of 0.05 s steps


def test_papers_claim_on_both_plants():
    # The full-size study with the defaults: DeePC settles (2 % band) in every
    # scenario and costs less than the Lyapunov law, on both plants.
    result = tbl.table(["fe", "mujoco"])
    rows = {(r["plant"], r["controller"], r["scenario"]): r for r in result["rows"]}
    for plant in ("fe", "mujoco"):
        for scenario in ("nominal", "uncertainty", "noise"):
            deepc, lyap = rows[(plant, "deepc", scenario)], rows[(plant, "lyapunov", scenario)]
            assert deepc["settling_time"] is not None and deepc["solver_failures"] == 0
            assert deepc["cost"] < lyap["cost"]
        # The Lyapunov law without its root terms gives the paper's nominal
        # settling time on the hub angle (58.6 s) to 1 %.
        assert rows[(plant, "lyapunov", "nominal")]["hub_settling_time"] == pytest.approx(
            58.6, rel=0.01
        )
    # The published figures (README.md, docs/REPRODUCTION.md): a change in any
    # result must come with a change in the docs.
    with open(DATA / "table_reference.json") as handle:
        for ref in json.load(handle)["rows"]:
            row = rows[(ref["plant"], ref["controller"], ref["scenario"])]
            assert row["cost"] == pytest.approx(ref["cost"], rel=1e-6), ref
            for key in ("settling_time", "hub_settling_time"):
                assert row[key] == pytest.approx(ref[key], abs=0.051), (key, ref)
    # The two plants agree to 1 % in every cell.
    for (plant, controller, scenario), row in rows.items():
        if plant == "fe":
            other = rows[("mujoco", controller, scenario)]
            assert other["cost"] == pytest.approx(row["cost"], rel=0.01)


def test_cells_on_threads_are_the_cells_alone():
    # Two cells at once (threads) give every row and trajectory of the
    # one-at-a-time table, bit for bit, in the same order.
    base = make_spec(duration=10.0, **QUICK)
    seen = []
    threaded = tbl.table(["fe", "mujoco"], base, workers=2, progress=lambda d, t: seen.append(d))
    alone = tbl.table(["fe", "mujoco"], base, workers=1)
    assert json.dumps(threaded, sort_keys=True) == json.dumps(alone, sort_keys=True)
    assert seen == list(range(1, 12 * 200 + 1))
