import numpy as np
import pytest

from mjsat import metrics, scenarios
from mjsat.errors import ParameterError
from mjsat.experiment import run as run_spec
from mjsat.params import Params
from mjsat.scenarios import Scenario, make_scenario, process_noise, sensor_noise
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


def test_a_scenario_is_its_spec_s_world():
    spec = make_spec(scenario="saturation", params=Params(EI=60.0), seed=7)
    world = Scenario.from_spec(spec)
    assert world == make_scenario("saturation", Params(EI=60.0), None, 7)
    assert (world.name, world.seed, world.torque_limit) == ("saturation", 7, 0.5)
    limited = Scenario.from_spec(make_spec(scenario="noise", torque_limit=0.3))
    assert limited.torque_limit == 0.3 and limited.noisy


@pytest.mark.parametrize(
    "purpose, noise, sensor",
    [
        ("run", scenarios.STREAM_RUN_NOISE, scenarios.STREAM_RUN_SENSOR),
        ("data", scenarios.STREAM_DATA_NOISE, scenarios.STREAM_DATA_SENSOR),
        ("period", scenarios.STREAM_PERIOD_NOISE, scenarios.STREAM_PERIOD_SENSOR),
    ],
)
def test_a_scenario_s_noise_is_the_noise_model_s_stream(purpose, noise, sensor):
    noisy, sensed = make_scenario("noise", seed=5), make_scenario("sensor_noise", seed=5)
    assert np.array_equal(noisy.disturbances(30, purpose), process_noise(30, 5, noise))
    assert np.array_equal(sensed.sensor_errors(31, purpose), sensor_noise(31, 5, sensor))
    assert noisy.sensor_errors(30, purpose) is None and sensed.disturbances(30, purpose) is None
    quiet = make_scenario("nominal", seed=5)
    assert quiet.disturbances(30, purpose) is None and quiet.sensor_errors(30, purpose) is None
    # the noise model written out: numpy's generator seeded [seed, stream], times the stds
    rng = np.random.default_rng([5, noise])
    expected = rng.standard_normal((30, 2)) * [
        scenarios.NOISE_HUB_TORQUE,
        scenarios.NOISE_BEAM_LOAD,
    ]
    assert np.array_equal(noisy.disturbances(30, purpose), expected)
    # an episode's draws together are the same numbers as drawn one by one
    for world in (noisy, sensed, quiet):
        pair = world.draws(31, purpose)
        alone = (world.disturbances(31, purpose), world.sensor_errors(31, purpose))
        for together, single in zip(pair, alone, strict=True):
            assert (together is None and single is None) or np.array_equal(together, single)


def test_a_scenario_refuses_an_unknown_purpose_or_a_bad_seed():
    with pytest.raises(ParameterError, match="'rehearsal'"):
        make_scenario("noise").disturbances(10, "rehearsal")
    with pytest.raises(ParameterError, match="seed=-2"):
        make_scenario("noise", seed=-2)
    with pytest.raises(ParameterError, match="'elsewhere'"):
        make_scenario("noise").for_data("elsewhere")


@pytest.mark.parametrize("name", ["nominal", "uncertainty", "noise", "saturation", "sensor_noise"])
def test_the_data_world(name):
    """``own``: the run's world; ``nominal``: the assumed plant, no noise,
    no limit, the same seed."""
    world = make_scenario(name, Params(EI=60.0), seed=3)
    assert world.for_data("own") == world
    nominal = world.for_data("nominal")
    assert nominal.plant_params == nominal.assumed_params == world.assumed_params
    assert not nominal.noisy and not nominal.sensed and nominal.torque_limit is None
    assert nominal.seed == 3
    assert nominal.disturbances(10, "data") is None and nominal.sensor_errors(10, "data") is None


def test_a_run_builds_its_world_once(monkeypatch):
    """run builds the Scenario from the spec once and hands it down: the
    context, DeePC's data collection and its auto sample period get it."""
    calls = []
    original = Scenario.from_spec.__func__

    def counted(cls, spec):
        calls.append(spec)
        return original(cls, spec)

    monkeypatch.setattr(Scenario, "from_spec", classmethod(counted))
    spec = make_spec(plant="fe", controller="deepc", scenario="noise", duration=2.0, seed=11)
    spec = make_spec(spec, **QUICK)
    run_spec(spec)
    assert calls == [spec]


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
