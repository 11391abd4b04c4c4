"""Controller plug-ins: resolution by entry point and import path, configs, keys, errors,
the example package through `mjsat run` and a sweep, and the Gymnasium policy adapter."""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mjsat import experiment, plugins
from mjsat.control.base import Controller
from mjsat.control.protocol import controller_factory
from mjsat.errors import ParameterError, SimulationError
from mjsat.plants.base import Measurement
from mjsat.spec import RunSpec, make_spec
from mjsat.sweep import driver
from tests.support import run_mjsat

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_SRC = ROOT / "examples" / "controller_plugin" / "src"
EXAMPLE_PATH = "mjsat_tip_pd.control:make"


def fake_distribution(folder: Path, version: str) -> Path:
    """A ``*.dist-info`` of the example package in ``folder`` (what pip would
    install), which importlib.metadata reads from sys.path."""
    info = folder / f"mjsat_tip_pd-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: mjsat-tip-pd\nVersion: {version}\n"
    )
    (info / "entry_points.txt").write_text(f"[{plugins.GROUP}]\ntip-pd = {EXAMPLE_PATH}\n")
    (info / "top_level.txt").write_text("mjsat_tip_pd\n")
    return folder


@pytest.fixture
def example(monkeypatch):
    """The example package importable (its src on sys.path), caches fresh."""
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    plugins.clear_cache()
    yield
    plugins.clear_cache()


@pytest.fixture
def installed(example, monkeypatch, tmp_path):
    """The example 'installed' as version 0.1.0 (a fake dist-info on sys.path)."""
    monkeypatch.syspath_prepend(str(fake_distribution(tmp_path / "site", "0.1.0")))
    plugins.clear_cache()
    return tmp_path / "site"


def cli(*args: str, path: list[Path]) -> subprocess.CompletedProcess:
    """``python -m mjsat ARGS`` with ``path`` in front of PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, path), env.get("PYTHONPATH", "")])
    return run_mjsat(*args, env=env)


# -- resolution -------------------------------------------------------------------
def test_mjsat_declares_its_own_controllers_as_entry_points_with_the_fallback_table():
    if (ROOT / "pyproject.toml").exists():  # a checkout: what it declares
        with open(ROOT / "pyproject.toml", "rb") as handle:
            declared = tomllib.load(handle)["project"]["entry-points"][plugins.GROUP]
    else:  # an installed wheel: what it was built with
        points = importlib.metadata.distribution("mjsat").entry_points
        declared = {e.name: e.value for e in points if e.group == plugins.GROUP}
    assert declared == plugins.BUILTIN


def test_builtins_resolve_through_the_registry_and_keep_their_keys():
    for name in ("none", "pd", "lyapunov", "deepc"):
        plugin = plugins.resolve(name)
        assert plugin.builtin and plugin.path == plugins.BUILTIN[name]
    # The default key is pinned in tests/test_spec.py: no identity was added to it.
    assert RunSpec().key == "8a0caa123a8b8b3f"


def test_entry_point_form_resolves_with_its_distribution_and_version(installed):
    plugin = plugins.resolve("tip-pd")
    assert (plugin.path, plugin.distribution, plugin.version) == (
        EXAMPLE_PATH,
        "mjsat-tip-pd",
        "0.1.0",
    )
    assert "tip-pd" in plugins.known_names()


def test_import_path_form_without_distribution_is_keyed_by_its_source(monkeypatch, tmp_path):
    # A copy of the example under a module name no distribution provides (the example
    # itself may be installed, then its distribution and version key it).
    source = (EXAMPLE_SRC / "mjsat_tip_pd" / "control.py").read_text()
    keys = []
    for text in (source, source + "\n# a new revision\n"):
        folder = tmp_path / str(len(keys))
        folder.mkdir()
        (folder / "loose_tip_pd.py").write_text(text)
        monkeypatch.syspath_prepend(str(folder))
        sys.modules.pop("loose_tip_pd", None)
        plugins.clear_cache()
        plugin = plugins.resolve("loose_tip_pd:make")
        assert plugin.distribution is None and plugin.version.startswith("sha256:")
        spec = make_spec(controller="loose_tip_pd:make", duration=1.0)
        assert RunSpec.from_json(spec.to_json()).key == spec.key
        keys.append(spec.key)
    sys.modules.pop("loose_tip_pd", None)
    plugins.clear_cache()
    assert keys[0] != keys[1]  # another source, another key


def test_two_versions_never_share_a_key(example, monkeypatch, tmp_path):
    keys = []
    for version in ("0.1.0", "0.2.0"):
        monkeypatch.syspath_prepend(str(fake_distribution(tmp_path / version, version)))
        plugins.clear_cache()
        keys.append(make_spec(controller="tip-pd").key)
    assert keys[0] != keys[1]


def test_config_is_validated_by_the_plugins_dataclass_and_in_the_key(installed):
    spec = make_spec(controller="tip-pd", **{"config.kp": 5.0})
    assert spec.config.kp == 5.0 and spec.to_dict()["config"] == {"kp": 5.0, "kd": 200.0}
    assert spec.key != make_spec(controller="tip-pd").key
    with pytest.raises(ParameterError, match=r"tip-pd config field 'kpp'.*did you mean 'kp'"):
        make_spec(controller="tip-pd", **{"config.kpp": 5.0})
    with pytest.raises(ParameterError, match=r"kp=-1.0 must be"):
        make_spec(controller="tip-pd", **{"config.kp": -1.0})


def test_data_spec_is_in_the_key_only_of_controllers_that_collect(installed):
    # The example declares uses_data=False, like pd.
    plain = make_spec(controller="tip-pd")
    assert make_spec(plain, **{"data.samples": 100}).key == plain.key


@pytest.mark.parametrize(
    "name, message",
    [
        ("tip_pdd", r"unknown controller 'tip_pdd'; valid choices: none, pd"),
        ("lqgg", r"did you mean 'lqg'"),
        ("no_such_module:make", r"'no_such_module:make' cannot be imported: module "),
        ("mjsat.control.pd:nothing", r"has no attribute 'nothing'"),
        ("mjsat.control.pd:PD", r"is not a controller factory"),
    ],
)
def test_unknown_or_unimportable_plugins_are_named_with_the_reason(name, message):
    with pytest.raises(ParameterError, match=message):
        make_spec(controller=name)


def test_cli_names_an_unimportable_plugin_in_one_line_exit_2():
    out = cli("run", "--controller", "no_such_module:make", "--duration", "1", path=[])
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "no_such_module" in lines[0] and "ModuleNotFoundError" in lines[0]


# -- running --------------------------------------------------------------------
def tip_pd_reference(spec: RunSpec) -> float:
    """The example law's cost, run as a plain Python loop on a fresh plant
    (an independent reference for what `mjsat run` reports)."""
    from mjsat.plants import make_plant

    plant = make_plant("fe", spec.params)
    plant.reset()
    meas, cost = plant.measure(), 0.0
    kp, kd = spec.config.kp, spec.config.kd
    for _ in range(spec.steps):
        tau = -kp * (meas.tip_angle - spec.reference) - kd * meas.hub_rate
        cost += 1000.0 * (meas.tip_angle - spec.reference) ** 2 + 0.25e-3 * tau**2
        meas = plant.step(tau)
    return cost


def test_mjsat_run_runs_the_example_by_import_path_and_by_entry_point(installed):
    site = installed
    results = []
    for name in (EXAMPLE_PATH, "tip-pd"):
        out = cli(
            "run", "--controller", name, "--duration", "20", "--json", path=[EXAMPLE_SRC, site]
        )
        assert out.returncode == 0, out.stderr
        results.append(json.loads(out.stdout))
    expected = tip_pd_reference(make_spec(controller="tip-pd", duration=20.0))
    for result in results:
        # Same plant, same law: the cost agrees to round-off of the sums.
        assert result["cost"] == pytest.approx(expected, rel=1e-9)
        assert result["spec"]["controller"] in (EXAMPLE_PATH, "tip-pd")
    assert results[0]["key"] != results[1]["key"]  # another path, another key
    assert results[0]["controller_step_us"] > 0 and results[0]["data_samples"] == 0


def test_table_takes_a_controller_list_with_baselines_and_plugins(installed):
    from mjsat import table

    base = make_spec(duration=10.0)
    result = table.table(["fe"], base, ["nominal"], controllers=["lqg", "tip-pd"], workers=1)
    rows = {r["controller"]: r for r in result["rows"]}
    assert set(rows) == {"lqg", "tip-pd"}
    alone = experiment.run(make_spec(base, controller="lqg"))
    assert rows["lqg"]["cost"] == alone.metrics["cost"]
    assert rows["lqg"]["paper_cost"] is None
    with pytest.raises(ParameterError, match="name a controller twice"):
        table.table_specs(["fe"], base, controllers=["lqg", "lqg"])


def test_sweep_of_four_episodes_runs_the_plugin_in_pool_workers(installed, tmp_path):
    site = installed
    study = EXAMPLE_SRC.parent / "sweep.toml"  # the study CI runs on the installed plug-in
    out = cli(
        "sweep",
        str(study),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "2",
        "--json",
        path=[EXAMPLE_SRC, site],
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert (result["episodes"], result["ran"], result["failed"]) == (4, 4, 0)
    assert sorted(row["spec"]["config"]["kp"] for row in result["rows"]) == [5.0, 5.0, 10.0, 10.0]
    for row in result["rows"]:
        assert row["status"] == "ok"
        spec = make_spec(
            controller="tip-pd", duration=5.0, **{"config.kp": row["spec"]["config"]["kp"]}
        )
        # No noise: the seed changes nothing; each row is the law's own loop.
        assert row["metrics"]["cost"] == pytest.approx(tip_pd_reference(spec), rel=1e-9)


def test_ray_workers_import_the_plugin_by_its_path(example, tmp_path):
    pytest.importorskip("ray")
    study = tmp_path / "ray.toml"
    study.write_text(
        f'[base]\nplant = "fe"\nduration = 2.0\ncontroller = "{EXAMPLE_PATH}"\n'
        '[grid]\n"config.kp" = [5.0, 10.0]\n'
    )
    # The local cluster's workers inherit PYTHONPATH, as pool workers do.
    out = cli(
        "sweep",
        str(study),
        "--out",
        str(tmp_path / "o"),
        "--engine",
        "ray",
        "--workers",
        "2",
        "--json",
        path=[EXAMPLE_SRC],
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert (result["ran"], result["failed"]) == (2, 0)
    for row in result["rows"]:
        spec = make_spec(
            controller=EXAMPLE_PATH, duration=2.0, **{"config.kp": row["spec"]["config"]["kp"]}
        )
        assert row["metrics"]["cost"] == pytest.approx(tip_pd_reference(spec), rel=1e-9)


def test_every_run_carries_its_time_per_step_and_data_samples():
    result = experiment.run(make_spec(controller="pd", duration=5.0))
    d = result.diagnostics
    assert 0 < d["controller_step_us"] <= d["controller_step_p99_us"]
    assert d["data_samples"] == 0
    deepc = experiment.run(
        make_spec(
            controller="deepc",
            duration=5.0,
            **{"data.samples": 400, "data.pulse_duration": 60.0},
        )
    )
    assert deepc.diagnostics["data_samples"] == 400


def test_step_times_are_the_median_and_99th_percentile_in_microseconds():
    times = experiment.step_times(list(range(1000, 101000, 1000)))  # 1 .. 100 µs
    assert times["controller_step_us"] == pytest.approx(50.5)
    assert times["controller_step_p99_us"] == pytest.approx(np.percentile(np.arange(1, 101), 99))


# -- a Gymnasium policy as a controller -----------------------------------------
def test_policy_controller_sees_the_gym_observation_and_acts_as_the_env_does():
    gym_env = pytest.importorskip("mjsat.suite.gym_env")
    from mjsat.suite.gym_policy import PolicyController
    from mjsat.suite.policies import measurement_from_observation

    env = gym_env.FlexSatEnv("slew", backend="fe")
    seen = []

    def policy(obs):
        seen.append(obs)
        return np.array([0.3 - 2.0 * obs[0]])

    controller = PolicyController(policy)
    obs, _ = env.reset(seed=1)
    for k in range(5):
        dm_obs = env.task.get_observation(env.physics)
        meas = measurement_from_observation(dm_obs, k * 0.05)
        torque = controller(meas, float(dm_obs["reference"][0]))
        np.testing.assert_array_equal(seen[-1], obs)  # the env's observation vector
        obs, _, _, _, info = env.step(policy(obs))
        assert torque == pytest.approx(info["torque"], rel=0, abs=1e-12)


def test_policy_controller_scales_and_holds_as_the_learning_envs_do():
    from mjsat.suite.gym_policy import PolicyController
    from mjsat.suite.tasks import scale_observation

    seen = []
    controller = PolicyController(
        lambda obs: seen.append(obs) or np.array([0.5]), scaled=True, hold=3
    )
    meas = Measurement(0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06)
    torques = [controller(meas, 0.1) for _ in range(7)]
    assert torques == [5.0] * 7 and len(seen) == 3  # asked at periods 0, 3 and 6
    np.testing.assert_array_equal(
        seen[0], scale_observation(np.array([0.04, 0.01, 0.02, 0.03, 0.05, 0.06, 0.1]))
    )
    controller.reset()
    controller(meas, 0.1)
    assert len(seen) == 4  # a new episode asks at once


def test_policy_controller_runs_through_mjsat_run_by_its_config(example):
    spec = make_spec(
        controller="mjsat.suite.gym_policy:factory",
        duration=2.0,
        **{"config.policy": "tests.test_plugins:saturating_policy"},
    )
    result = experiment.run(spec)
    # The policy asks for action 5 (clipped to 1): 10 N·m at every step.
    np.testing.assert_allclose(result.trajectory.torque, 10.0)


def test_a_policy_s_version_is_in_its_spec_s_key(monkeypatch, tmp_path):
    # The policy module's __version__ (examples/rl names its weights' hash there), else
    # its source's hash: a retrained policy never shares a key with the one before.
    keys = []
    for n, header in enumerate(("__version__ = 'a'\n", "__version__ = 'b'\n", "", "# 2\n")):
        folder = tmp_path / str(n)
        folder.mkdir()
        (folder / "loose_policy.py").write_text(header + "def act(obs):\n    return [0.0]\n")
        monkeypatch.syspath_prepend(str(folder))
        sys.modules.pop("loose_policy", None)
        spec = make_spec(
            controller="mjsat.suite.gym_policy:factory",
            duration=1.0,
            **{"config.policy": "loose_policy:act"},
        )
        identity = plugins.resolve(spec.controller).identity_of(spec.config)
        version = identity["config"]["policy"]
        assert version == ("a", "b")[n] if n < 2 else version.startswith("sha256:")
        assert RunSpec.from_json(spec.to_json()).key == spec.key
        keys.append(spec.key)
    sys.modules.pop("loose_policy", None)
    assert len(set(keys)) == 4


def saturating_policy(observation: np.ndarray) -> np.ndarray:
    assert observation.shape == (7,) and observation.dtype == np.float64
    return np.array([5.0])


def test_measurement_fields_map_to_the_observation_order():
    from mjsat.suite.flexsat import OBSERVATIONS
    from mjsat.suite.gym_policy import observation_of

    meas = Measurement(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    obs = observation_of(meas, 7.0)
    expected = [getattr(meas, n) if n != "reference" else 7.0 for n in OBSERVATIONS]
    assert obs.tolist() == expected


def test_run_sweep_accepts_plugins_in_process(installed, tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('[base]\nduration = 2.0\ncontroller = "tip-pd"\n[grid]\nseed = [0]\n')
    result = driver.run_sweep(
        str(study), str(tmp_path / "o"), launch=driver.Launch(workers=1, progress=False)
    )
    assert result["ran"] == 1 and result["failed"] == 0


@controller_factory(uses_data=False)
def broken_factory(context, config):
    raise RuntimeError("no license server")


class _Raises(Controller):
    def __call__(self, measurement, reference):
        if measurement.time > 0.5:
            raise KeyError("gain")
        return 0.0


@controller_factory(uses_data=False)
def raising_factory(context, config):
    return _Raises()


def test_a_plugin_that_fails_to_build_or_to_run_is_named():
    with pytest.raises(
        ParameterError, match=r"'tests.test_plugins:broken_factory' failed to build"
    ):
        experiment.run(make_spec(controller="tests.test_plugins:broken_factory", duration=1.0))
    with pytest.raises(SimulationError, match=r"failed at t=0.550 s: KeyError"):
        experiment.run(make_spec(controller="tests.test_plugins:raising_factory", duration=1.0))


def test_plugin_controls_the_suites_environment_as_it_controls_a_run(example):
    from mjsat import metrics
    from mjsat.params import Params
    from mjsat.plants import make_plant
    from mjsat.suite import load, policies

    env = load(
        "flexsat", "slew", task_kwargs={"time_limit": 40.0}, environment_kwargs={"plant": "fe"}
    )
    controller = policies.make_controller(EXAMPLE_PATH, env)
    assert controller.name == "tip-pd"
    episode = policies.evaluate(env, policies.ControllerPolicy.for_environment(controller, env))
    plant = make_plant("fe", Params())
    plant.reset()
    run = experiment.simulate(plant, controller, 40.0, reference=0.1)
    # The same law on the same FE physics: the paper's cost agrees to round-off.
    assert episode["cost"] == pytest.approx(metrics.cost(run), rel=1e-10)


def test_cli_table_takes_controllers():
    out = cli(
        "table",
        "--plants",
        "fe",
        "--scenarios",
        "nominal",
        "--controllers",
        "lqg",
        "--json",
        path=[],
    )
    assert out.returncode == 0, out.stderr
    (row,) = json.loads(out.stdout)["rows"]
    assert row["controller"] == "lqg"
    assert row["cost"] == pytest.approx(experiment.run(make_spec(controller="lqg")).metrics["cost"])
    bad = cli("table", "--plants", "fe", "--controllers", "lqg,hinf", path=[])
    assert bad.returncode == 2 and "unknown controller 'hinf'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
