import numpy as np
import pytest

from mjsat import metrics
from mjsat.errors import ParameterError
from mjsat.experiment import run
from mjsat.params import Params
from mjsat.scenarios import make_scenario, process_noise
from tests.support import OTHER_PARAMS


@pytest.mark.parametrize("kw, choices", [
    (dict(plant="ode"), "fe, mujoco"),
    (dict(controller="lqr"), "none, pd, lyapunov, deepc"),
    (dict(scenario="storm"), "nominal, uncertainty, noise"),
    (dict(controller="lyapunov", preset="best"), "as_written, reproduce"),
    (dict(controller="deepc", data_from="elsewhere"), "own, nominal"),
])
def test_unknown_names_list_the_choices(kw, choices):
    with pytest.raises(ParameterError, match=choices):
        run(**{"duration": 1.0, **kw})


def test_settings_are_recorded():
    traj = run("fe", "deepc", "noise", duration=5.0, seed=3,
               data_options={"samples": 400, "pulse_duration": 60.0})
    s = traj.settings
    assert (s["plant"], s["controller"], s["scenario"], s["seed"]) == ("fe", "deepc", "noise", 3)
    assert s["solver_failures"] == 0 and s["sample_period"] == pytest.approx(0.55) and s["lambda_g"] == 1000.0
    assert s["data"]["noisy"] and s["data_from"] == "own"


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
    assert np.array_equal(a.tip_angle, b.tip_angle)
    assert np.abs(a.tip_angle).max() > 0 and np.all(c.tip_angle == 0)


def test_data_from_nominal_plant():
    quick = {"samples": 400, "pulse_duration": 60.0}
    own = run("fe", "deepc", "uncertainty", duration=2.0, data_options=quick)
    nom = run("fe", "deepc", "uncertainty", duration=2.0, data_options=quick,
              data_from="nominal")
    assert own.settings["data"]["params"]["J"] == 800.0
    assert nom.settings["data"]["params"]["J"] == 400.0


@pytest.mark.parametrize("plant, params", [("fe", OTHER_PARAMS[0]), ("fe", OTHER_PARAMS[1]),
                                           ("mujoco", OTHER_PARAMS[1])],
                         ids=["fe-small", "fe-large", "mujoco-large"])
def test_deepc_settles_on_plants_far_from_the_papers(plant, params):
    # DeePC collects its own data on each plant and settles (2 % band).  (The
    # small beam on MuJoCo needs a 1 ms physics step and 11 s: left out.)
    traj = run(plant, "deepc", "nominal", params=params, duration=150.0)
    assert metrics.settling_time(traj) is not None
    assert traj.settings["data"]["params"]["J"] == params.J
    assert traj.settings["solver_failures"] == 0
