import json
import math

import numpy as np
import pytest

from mjsat import modal
from mjsat.params import Params
from mjsat.trajectory import Trajectory


def test_modes_json_matches_library(run_cli):
    out = run_cli("modes", "--plant", "analytic", "--count", "3", "--json", "--param", "J=800")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["plant"] == "analytic"
    assert result["omega"] == pytest.approx(list(modal.frequencies(Params(J=800.0), 3)))


def test_modes_fe_human_readable(run_cli):
    out = run_cli("modes", "--plant", "fe")
    assert out.returncode == 0
    assert "mode 1: 0.586499" in out.stdout and "mode 4: 11.8568" in out.stdout


def test_run_impulse_json_and_save(run_cli, tmp_path):
    path = tmp_path / "free.npz"
    out = run_cli(
        "run",
        "--plant",
        "fe",
        "--controller",
        "none",
        "--impulse",
        "5",
        "--duration",
        "20",
        "--save",
        str(path),
        "--json",
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    for key in ("cost", "settling_time", "max_torque", "max_tip_deflection", "final_error"):
        assert key in result
    traj = Trajectory.load(path)
    assert len(traj) == 400
    assert result["max_torque"] == 5.0
    assert result["settling_time"] is None  # free flight never settles on the reference
    assert result["max_tip_deflection"] == pytest.approx(np.max(np.abs(traj.tip_deflection)))
    # without control the tip angle drifts with the hub's rate 5 * 0.05 / (J + rho L^3/3)
    assert result["final_error"] == pytest.approx(traj.tip_angle[-1] - 0.1)


def test_json_output_is_strict_json(run_cli):
    out = run_cli("modes", "--plant", "fe", "--json", "--count", "2")
    obj = json.loads(out.stdout, parse_constant=lambda c: math.nan)
    assert all(math.isfinite(w) for w in obj["omega"])
    assert out.stdout.count("\n") == 1
