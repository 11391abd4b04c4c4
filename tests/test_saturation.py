"""The actuator limit (RunSpec.torque_limit, the saturation scenario)."""

import math

import numpy as np
import pytest

from mjsat import table as tbl
from mjsat.errors import ParameterError
from mjsat.experiment import run
from mjsat.loop import drive
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.spec import RunSpec, make_spec

QUICK = {"data.samples": 400, "data.pulse_duration": 60.0}


def _driven(plant, commands: np.ndarray) -> np.ndarray:
    """(torque held, tip angle after, MuJoCo's actuator force) per step of
    ``commands`` [N·m] through the driver, with a 3 N·m impulse."""
    plant.reset()
    steps = iter(range(commands.size))
    seen = []
    data = getattr(plant, "data", None)

    def observe(k, before, tau, after):
        force = float(data.actuator_force[0]) if data is not None else np.nan
        seen.append((tau, after.tip_angle, force))

    drive(
        plant, lambda m, r: commands[next(steps)], commands.size, impulse=3.0, observers=[observe]
    )
    return np.array(seen)


@pytest.mark.parametrize("plant", ["fe", "mujoco"])
def test_a_limited_plant_moves_as_if_commanded_the_limit(plant):
    # Commanding ±5 N·m through a ±0.5 N·m actuator is commanding ±0.5 N·m
    # to an unlimited one, step for step; the impulse, a disturbance, is not
    # limited.
    commands = 5.0 * np.sign(np.sin((np.arange(200) + 0.5) / 15.0))
    runs = {}
    for name, limit, scale in (("limited", 0.5, 1.0), ("free", None, 0.1)):
        runs[name] = _driven(make_plant(plant, Params(), limit), scale * commands)
    limited, free = runs["limited"], runs["free"]
    np.testing.assert_array_equal(limited[:, 1], free[:, 1])  # the same motion
    np.testing.assert_array_equal(limited[:, 0], free[:, 0])  # the same torque held
    assert limited[0, 0] == 3.0 + 0.5  # the impulse beside the actuator
    assert np.abs(limited[1:, 0]).max() == 0.5
    if plant == "mujoco":  # MuJoCo's own actuator force
        assert np.abs(limited[:, 2]).max() == 0.5


@pytest.mark.parametrize("plant", ["fe", "mujoco"])
@pytest.mark.parametrize("controller", ["lyapunov", "deepc"])
def test_saturation_runs_never_exceed_the_limit(plant, controller):
    result = run(
        make_spec(plant=plant, controller=controller, scenario="saturation", duration=60.0, **QUICK)
    )
    torque = result.trajectory.torque
    assert np.abs(torque).max() <= 0.5
    assert np.mean(np.abs(torque) == 0.5) > 0.05  # the limit is reached
    if controller == "deepc":
        d = result.diagnostics
        assert d["solves_qp"] > 0 and d["solver_failures"] == 0
        assert d["solves_exact"] + d["solves_qp"] == d["solves"]
        assert d["data"]["torque_limit"] == 0.5
    # Unlimited, both laws exceed it (the scenario is not trivially met).
    free = run(make_spec(plant=plant, controller=controller, duration=60.0, **QUICK))
    assert np.abs(free.trajectory.torque).max() > 1.0


def test_the_run_limit_overrides_the_scenario_and_reaches_the_laws():
    spec = make_spec(controller="pd", scenario="saturation", torque_limit=0.3, duration=20.0)
    assert np.abs(run(spec).trajectory.torque).max() == 0.3
    lyap = run(make_spec(controller="lyapunov", torque_limit=0.8, duration=30.0))
    assert np.abs(lyap.trajectory.torque).max() == 0.8
    assert lyap.trajectory.settings["torque_limit"] == 0.8


@pytest.mark.parametrize("bad", [0, 0.0, -1.0, math.inf, math.nan, "1", True])
def test_bad_limits_are_rejected_naming_the_field(bad):
    with pytest.raises(ParameterError, match="torque_limit"):
        RunSpec(torque_limit=bad)
    with pytest.raises(ParameterError, match="torque_limit"):
        make_plant("fe", Params(), bad)


def test_keys_stay_without_a_limit_and_move_with_one():
    base = make_spec(controller="lyapunov")
    assert "torque_limit" not in base.to_json() or base.to_dict()["torque_limit"] is None
    assert make_spec(base, torque_limit=0.5).key != base.key
    assert RunSpec.from_json(make_spec(base, torque_limit=0.5).to_json()).torque_limit == 0.5


def test_linear_deepc_refuses_a_limit():
    spec = make_spec(
        controller="deepc",
        scenario="saturation",
        duration=5.0,
        **{"config.solver": "linear"},
        **QUICK,
    )
    with pytest.raises(ParameterError, match="torque_limit"):
        run(spec)


def test_saturation_rows_in_the_table():
    result = tbl.table(
        ["fe"], make_spec(duration=10.0, **QUICK), scenarios=["nominal", "saturation"]
    )
    rows = [r for r in result["rows"] if r["scenario"] == "saturation"]
    assert [r["controller"] for r in rows] == ["lyapunov", "deepc"]
    assert all(r["paper_cost"] is None and r["max_torque"] <= 0.5 for r in rows)
    lines = [line for line in tbl.format_table(result).splitlines() if "saturation" in line]
    assert len(lines) == 2 and all(" - " in line for line in lines)
    assert [s.scenario for s in tbl.table_specs(["fe"])] == ["nominal", "uncertainty", "noise"] * 2
