import numpy as np
import pytest

from mjsat import metrics
from mjsat.errors import ParameterError
from mjsat.experiment import run as run_spec
from mjsat.params import Params
from mjsat.scenarios import make_scenario, process_noise
from mjsat.spec import make_spec
from tests.support import OTHER_PARAMS

QUICK = {"data.samples": 400, "data.pulse_duration": 60.0}


def run(plant="fe", controller="none", scenario="nominal", **fields):
    """experiment.run of the spec with these fields: its result."""
    return run_spec(make_spec(plant=plant, controller=controller, scenario=scenario, **fields))


@pytest.mark.parametrize(
    "kw, choices",
    [
        (dict(plant="ode"), "fe, mujoco"),
        (dict(controller="lqr"), "none, pd, lyapunov, deepc"),
        (dict(scenario="storm"), "nominal, uncertainty, noise"),
        (dict(controller="lyapunov", preset="best"), "as_written, reproduce"),
        (dict(controller="deepc", **{"data.source": "elsewhere"}), "own, nominal"),
    ],
)
def test_unknown_names_list_the_choices(kw, choices):
    with pytest.raises(ParameterError, match=choices):
        run(**{"duration": 1.0, **kw})


def test_settings_and_diagnostics_are_recorded_apart():
    result = run("fe", "deepc", "noise", duration=5.0, seed=3, **QUICK)
    s, d = result.trajectory.settings, result.diagnostics
    assert (s["plant"], s["controller"], s["scenario"], s["seed"]) == ("fe", "deepc", "noise", 3)
    assert s["key"] == result.spec.key and s["spec"] == result.spec.to_dict()
    assert s["sample_period"] == pytest.approx(0.55) and s["lambda_g"] == 1000.0
    assert "solver_failures" not in s and "solver_failures" not in result.spec.to_dict()
    assert d["solver_failures"] == 0 and d["solves"] > 0 and d["wall_time"] > 0
    assert d["data"]["noisy"] and d["data"]["excitation"]["rank_u"] == 40
    assert result.metrics == metrics.summary(result.trajectory)


def test_scenarios():
    sc = make_scenario("uncertainty", Params(EI=60.0))
    assert (sc.plant_params.J, sc.plant_params.rho, sc.plant_params.EI) == (800.0, 40.0, 60.0)
    assert sc.assumed_params == Params(EI=60.0) and not sc.noisy
    assert make_scenario("noise").noisy
    a, b = process_noise(100, 4), process_noise(100, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, process_noise(100, 5))
    assert a.std(axis=0) == pytest.approx([0.05, 0.01], rel=0.2)


def test_noise_is_the_same_for_every_controller():
    # Zero torque: the response is the noise's alone; identical for two runs.
    a = run("fe", "none", "noise", duration=10.0, seed=2)
    b = run("fe", "none", "noise", duration=10.0, seed=2)
    c = run("fe", "none", "nominal", duration=10.0, seed=2)
    a, b, c = a.trajectory, b.trajectory, c.trajectory
    assert np.array_equal(a.tip_angle, b.tip_angle)
    assert np.abs(a.tip_angle).max() > 0 and np.all(c.tip_angle == 0)


def test_data_from_nominal_plant():
    own = run("fe", "deepc", "uncertainty", duration=2.0, **QUICK)
    nom = run("fe", "deepc", "uncertainty", duration=2.0, **QUICK, **{"data.source": "nominal"})
    assert own.diagnostics["data"]["params"]["J"] == 800.0
    assert nom.diagnostics["data"]["params"]["J"] == 400.0
    assert own.spec.key != nom.spec.key


@pytest.mark.parametrize(
    "plant, params",
    [("fe", OTHER_PARAMS[0]), ("fe", OTHER_PARAMS[1]), ("mujoco", OTHER_PARAMS[1])],
    ids=["fe-small", "fe-large", "mujoco-large"],
)
def test_deepc_settles_on_plants_far_from_the_papers(plant, params):
    # DeePC collects its own data on each plant and settles (2 % band).  (The
    # small beam on MuJoCo needs a 1 ms physics step and 11 s: left out.)
    result = run(plant, "deepc", "nominal", params=params, duration=150.0)
    assert metrics.settling_time(result.trajectory) is not None
    assert result.diagnostics["data"]["params"]["J"] == params.J
    assert result.diagnostics["solver_failures"] == 0
