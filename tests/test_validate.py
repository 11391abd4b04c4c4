"""``mjsat validate``: contract keys, the must-show thresholds, regression
against tests/data/mujoco_reference.json.

Regenerate the reference after a deliberate model change (and say why in
the commit) with ``python tests/test_validate.py`` from the repository root.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os

import numpy as np
import pytest

from mjsat import cli, modal, validate
from mjsat.params import Params
from mjsat.plants.fe import FEModel
from mjsat.trajectory import Trajectory

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE_PATH = os.path.join(HERE, "data", "mujoco_reference.json")


def _reference() -> dict:
    with open(REFERENCE_PATH, encoding="utf-8") as handle:
        return json.load(handle)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One validate() run with rerun recording stubbed out (the record
    module is tested elsewhere): (result, {label: trajectory}, path)."""
    import mjsat.record

    calls = {}
    original = mjsat.record.record_validation
    mjsat.record.record_validation = lambda trajs, path: calls.update(trajs=trajs, path=path)
    try:
        path = str(tmp_path_factory.mktemp("v") / "v.rrd")
        result = validate.validate(Params(), rerun=path)
    finally:
        mjsat.record.record_validation = original
    return result, calls.get("trajs"), calls.get("path"), path


@pytest.fixture(scope="module")
def cli_result():
    """``mjsat validate --json`` as a user runs it."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli.main(["validate", "--json"])
    assert status == 0
    return json.loads(out.getvalue())


def test_contract_keys_and_json(cli_result):
    result = cli_result
    for key in ("analytic", "fe", "mujoco", "flexcomp", "relative_error"):
        assert key in result["modes"]
    for key in ("nrmse_hub_angle", "nrmse_tip_deflection"):
        assert isinstance(result["free_response"][key], float)
    assert set(result) >= {"modes", "free_response", "convergence", "large_angle"}
    json.dumps(result, allow_nan=False)


def test_modes_side_by_side(cli_result):
    modes, p = cli_result["modes"], Params()
    assert modes["analytic"] == pytest.approx(list(modal.frequencies(p, 4)), rel=1e-12)
    assert modes["fe"] == pytest.approx(list(FEModel.build(p).frequencies(4)), rel=1e-12)
    err = modes["relative_error"]
    assert np.max(np.abs(err["mujoco"][:3])) < 0.005
    assert err["mujoco"][0] == pytest.approx(modes["mujoco"][0] / modes["analytic"][0] - 1)
    for key, expected in _reference()["mode_relative_error"].items():
        assert err[key] == pytest.approx(expected, rel=1e-3, abs=1e-7), key


def test_free_response_thresholds(cli_result):
    free = cli_result["free_response"]
    assert free["nrmse_hub_angle"] < 0.005
    assert free["nrmse_tip_deflection"] < 0.02
    ref = _reference()["free_response"]
    for key in ref["mujoco"]:
        assert free[key] == pytest.approx(ref["mujoco"][key], rel=0.02)
        assert free["flexcomp"][key] == pytest.approx(ref["flexcomp"][key], rel=0.02)


def test_convergence_is_second_order(cli_result):
    conv = cli_result["convergence"]
    assert conv["segments"] == [5, 10, 20, 40]
    for kind in ("links", "flexcomp"):
        errors = np.abs(np.array(conv[kind]))
        ratios = errors[:-1] / errors[1:]  # halving ℓ quarters the error
        assert np.all((ratios > 3.0) & (ratios < 5.0)), (kind, ratios)
        expected = np.array(_reference()["convergence"][kind])
        assert np.allclose(conv[kind], expected, rtol=1e-3), kind


def test_large_angle_difference_is_reported(cli_result):
    big = cli_result["large_angle"]
    large, small = big["large"], big["small"]
    # rigid-body bang-bang: the linear FE ends within 1 % of the target
    assert large["final_hub_angle_fe"] == pytest.approx(1.0, rel=0.01)
    assert small["final_hub_angle_fe"] == pytest.approx(0.01, rel=0.01)
    # the linear FE scales exactly; MuJoCo does not: the nonlinearity shows
    assert large["max_tip_deflection_fe"] == pytest.approx(
        100 * small["max_tip_deflection_fe"], rel=1e-9
    )
    assert large["nrmse_tip_deflection"] > 3 * small["nrmse_tip_deflection"]
    assert big["nonlinearity_tip_deflection"] == pytest.approx(
        large["nrmse_tip_deflection"] - small["nrmse_tip_deflection"]
    )
    ref = _reference()["large_angle"]
    for key in ("large", "small"):
        for name in ("nrmse_tip_deflection", "max_tip_deflection_mujoco"):
            assert big[key][name] == pytest.approx(ref[key][name], rel=0.02)


def test_rerun_gets_the_free_response_trajectories(recorded):
    result, trajs, path, expected_path = recorded
    assert path == expected_path
    assert set(trajs) == {"fe", "mujoco", "flexcomp"}
    for traj in trajs.values():
        assert isinstance(traj, Trajectory) and len(traj) == 1200
        assert traj.torque[0] == validate.IMPULSE and np.all(traj.torque[1:] == 0)
        assert traj.beam_points.shape == (1200, 21, 3)
    score = validate.nrmse(trajs["mujoco"].tip_deflection, trajs["fe"].tip_deflection)
    assert score == result["free_response"]["nrmse_tip_deflection"]


def test_nrmse_definition():
    t = np.linspace(0, 6 * math.pi, 3001)[:-1]  # three whole periods
    ref = np.sin(t)
    # RMS of 0.01 sin over the range 2 of sin: 0.01/√2/2
    assert validate.nrmse(1.01 * ref, ref) == pytest.approx(0.01 / math.sqrt(2) / 2, rel=1e-3)
    assert validate.nrmse(ref, ref) == 0.0
    assert validate.nrmse(np.ones(3), np.zeros(3)) == math.inf


def test_format_report(cli_result):
    text = validate.format_report(cli_result)
    assert "natural frequencies" in text and "NRMSE" in text and "large angle" in text
    assert f"{cli_result['modes']['analytic'][0]:9.5f}" in text
    assert len(text.splitlines()) > 15


def write_reference() -> None:
    """Measure and write tests/data/mujoco_reference.json."""
    import mujoco

    r = validate.validate(Params())
    ref = {
        "_command": "python tests/test_validate.py  (validate.validate(Params()))",
        "mujoco_version": mujoco.__version__,
        "mode_relative_error": r["modes"]["relative_error"],
        "convergence": r["convergence"],
        "free_response": {
            "mujoco": {k: v for k, v in r["free_response"].items() if k.startswith("nrmse_")},
            "flexcomp": r["free_response"]["flexcomp"],
        },
        "large_angle": {k: r["large_angle"][k] for k in ("large", "small")},
    }
    with open(REFERENCE_PATH, "w", encoding="utf-8") as handle:
        json.dump(ref, handle, indent=1, sort_keys=True)
        handle.write("\n")


if __name__ == "__main__":
    write_reference()
