"""mjsat.suite: the flexsat tasks on both plants, held to dm_control's suite_test.

Independent references: the environments are compared step by step with the
plants they wrap, driven through ``experiment.simulate`` (same dynamics, so
equal to rounding); the return is checked against the paper's cost of the
same run (return = K − J / COST_MARGIN, exact while the tip error stays
within the margin); initial states and references against values drawn
from a fresh RandomState with the same seed.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # no display: never GLFW

import numpy as np
import pytest
from dm_control.rl import control

from mjsat import experiment, metrics, scenarios, suite
from mjsat.control.base import ZeroTorque
from mjsat.control.pd import PD
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Disturbance
from mjsat.suite import flexsat, policies

TASKS = [task for _, task in suite.ALL_TASKS]
PLANTS = list(suite.PLANTS)
SHORT = 2.5  # [s]: 50 control steps, enough to see every effect


def load(task, plant, seed=0, time_limit=SHORT, **env_kwargs):
    return suite.load(
        "flexsat",
        task,
        task_kwargs={"random": seed, "time_limit": time_limit},
        environment_kwargs={"plant": plant, **env_kwargs},
    )


def rollout(env, actions):
    """Time steps of one episode under the given action sequence."""
    steps = [env.reset()]
    for a in actions:
        steps.append(env.step(np.array([a])))
        if steps[-1].last():
            break
    return steps


def random_actions(seed, n=int(SHORT / 0.05)):
    return np.random.RandomState(seed).uniform(-1.0, 1.0, size=n)


# -- registry and names -------------------------------------------------------
def test_registry_lists_the_required_tasks():
    assert set(TASKS) >= {"slew", "slew_heavy", "slew_noisy", "stabilize", "track"}
    assert suite.ALL_TASKS == tuple(("flexsat", t) for t in suite.TASKS_BY_DOMAIN["flexsat"])
    assert set(suite.BENCHMARKING) <= set(suite.ALL_TASKS)
    assert set(PLANTS) == {"mujoco", "fe"}


@pytest.mark.parametrize(
    "args, kwargs, names",
    [
        (("cartpole", "slew"), {}, ["'cartpole'", "flexsat"]),
        (("flexsat", "swingup"), {}, ["'swingup'", "slew", "stabilize", "track"]),
        (("flexsat", "slew"), {"environment_kwargs": {"plant": "ode"}}, ["'ode'", "mujoco", "fe"]),
        (("flexsat", "slew"), {"task_kwargs": {"seed": 1}}, ["'seed'", "random", "time_limit"]),
        (("flexsat", "slew"), {"task_kwargs": {"time_limit": -1.0}}, ["time_limit=-1.0"]),
        (("flexsat", "slew"), {"task_kwargs": {"random": "x"}}, ["random='x'"]),
    ],
)
def test_bad_names_are_rejected_with_the_valid_choices(args, kwargs, names):
    with pytest.raises(ParameterError) as info:
        suite.load(*args, **kwargs)
    for name in names:
        assert name in str(info.value)


# -- specs (suite_test.test_task_conforms_to_spec) -------------------------------
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("task", TASKS)
def test_time_steps_conform_to_specs(task, plant):
    env = load(task, plant)
    action_spec = env.action_spec()
    assert action_spec.shape == (1,) and action_spec.dtype == np.float64
    assert action_spec.minimum == -1.0 and action_spec.maximum == 1.0
    obs_spec = env.observation_spec()
    assert "reference" in obs_spec
    previous = None
    for step in rollout(env, random_actions(1)):
        assert set(step.observation) == set(obs_spec)
        for name, spec in obs_spec.items():
            value = step.observation[name]
            assert value.shape == spec.shape and value.dtype == spec.dtype == np.float64
            assert np.all(np.isfinite(value)), name
            if previous is not None:
                assert not np.may_share_memory(value, previous[name])
        previous = step.observation
        if step.first():
            assert step.reward is None and step.discount is None
        else:
            assert isinstance(step.reward, float) and 0.0 <= step.reward <= 1.0
            assert isinstance(step.discount, float) and 0.0 <= step.discount <= 1.0


@pytest.mark.parametrize("task", TASKS)
def test_specs_are_identical_on_both_plants(task):
    fe, mj = load(task, "fe"), load(task, "mujoco")
    assert fe.action_spec() == mj.action_spec()
    assert fe.observation_spec() == mj.observation_spec()
    assert fe.control_timestep() == pytest.approx(mj.control_timestep(), abs=1e-15)
    assert fe.control_timestep() == pytest.approx(0.05, abs=1e-15)


def test_environment_kwargs_reach_control_environment():
    env = load("slew", "fe", flat_observation=True)
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}
    obs = env.reset().observation[control.FLAT_OBSERVATION_KEY]
    assert obs.shape == (len(flexsat.OBSERVATIONS),)


@pytest.mark.parametrize("plant", PLANTS)
def test_physics_accessors_agree_with_the_observation_and_the_geometry(plant):
    """Named accessors equal the observation; the last beam point is the tip,
    at the observed tip angle (atan2 of its inertial position) and, within
    the beam's shortening, at distance L from the hub axis."""
    env = load("stabilize", plant, seed=3)
    step = env.reset()
    for _ in range(7):
        step = env.step(np.array([0.3]))
    physics = env.physics
    for name in (
        "hub_angle",
        "hub_rate",
        "tip_angle",
        "tip_deflection",
        "root_curvature",
        "root_curvature_rate",
    ):
        assert getattr(physics, name)() == step.observation[name][0]
    points = physics.beam_points(11)
    assert points.shape == (11, 3)
    np.testing.assert_allclose(points[0], 0.0, atol=1e-12)
    tip = points[-1]
    assert math.atan2(tip[1], tip[0]) == pytest.approx(step.observation["tip_angle"][0], abs=1e-12)
    assert np.hypot(tip[0], tip[1]) == pytest.approx(Params().L, rel=5e-3)


def test_mujoco_physics_is_a_named_model_and_copies_independently():
    """dm_control's naming rule holds, and a copy steps on its own data."""
    env = load("slew", "mujoco")
    env.reset()
    model = env.physics.model
    for kind, size in (
        ("body", "nbody"),
        ("joint", "njnt"),
        ("geom", "ngeom"),
        ("site", "nsite"),
        ("actuator", "nu"),
        ("sensor", "nsensor"),
    ):
        assert all(model.id2name(i, kind) for i in range(getattr(model, size))), kind
    env.step(np.array([1.0]))
    twin = env.physics.copy()
    assert twin.measurement() == env.physics.measurement()
    twin.step(10)
    assert twin.hub_rate() != env.physics.hub_rate()
    assert twin.params == env.physics.params


# -- determinism and randomization ----------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("task", TASKS)
def test_same_seed_and_actions_give_identical_trajectories(task, plant):
    actions = random_actions(2)
    first, second = (
        rollout(load(task, plant, seed=7), actions),
        rollout(load(task, plant, seed=7), actions),
    )
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert a.step_type == b.step_type and a.reward == b.reward
        for name in a.observation:
            np.testing.assert_array_equal(a.observation[name], b.observation[name])


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("task", TASKS)
def test_different_seeds_differ_exactly_where_randomized(task, plant):
    """Initial states (stabilize), references (track), noise (slew_noisy)
    and observation errors (slew_sensor_noise, from the first observation
    on) change with the seed; the other tasks are the same for every seed."""
    zero = np.zeros(3)
    a, b = rollout(load(task, plant, seed=1), zero), rollout(load(task, plant, seed=2), zero)
    differs = [
        any(not np.array_equal(x.observation[k], y.observation[k]) for k in x.observation)
        for x, y in zip(a, b, strict=True)
    ]
    if task in ("stabilize", "track"):
        assert differs[0]
    elif task == "slew_sensor_noise":
        assert all(differs)
    elif task == "slew_noisy":
        assert not differs[0] and differs[-1]  # same rest state, different noise
    else:
        assert not any(differs)


@pytest.mark.parametrize("plant", PLANTS)
def test_consecutive_episodes_are_randomized(plant):
    env = load("stabilize", plant, seed=42)
    first, second = env.reset().observation, env.reset().observation
    assert first["tip_deflection"] != second["tip_deflection"]


@pytest.mark.parametrize("plant", PLANTS)
def test_stabilize_starts_from_the_drawn_vibration(plant):
    random = np.random.RandomState(5)
    delta = random.uniform(-flexsat.STABILIZE_TIP_DEFLECTION, flexsat.STABILIZE_TIP_DEFLECTION)
    rate = random.uniform(-flexsat.STABILIZE_TIP_RATE, flexsat.STABILIZE_TIP_RATE)
    obs = load("stabilize", plant, seed=5).reset().observation
    expected = make_plant(plant, Params()).reset(tip_deflection=delta, tip_rate=rate)
    assert obs["tip_deflection"][0] == pytest.approx(expected.tip_deflection, rel=1e-12)
    # Independent of the plant: the tip sits on the drawn deflection (the
    # MuJoCo links put their joints on the cantilever curve, 1e-3 close).
    assert obs["tip_deflection"][0] == pytest.approx(delta, rel=1e-3)
    assert obs["reference"][0] == 0.0 and obs["hub_angle"][0] == 0.0


def test_track_references_cover_the_documented_range():
    env = load("track", "fe", seed=3)
    refs = np.array([env.reset().observation["reference"][0] for _ in range(200)])
    low, high = flexsat.TRACK_REFERENCE_RANGE
    assert np.all((np.abs(refs) >= low) & (np.abs(refs) <= high))
    assert 0.3 < np.mean(refs > 0) < 0.7
    random = np.random.RandomState(3)
    magnitude = random.uniform(low, high)
    first = magnitude if random.rand() < 0.5 else -magnitude
    assert refs[0] == first


def test_random_accepts_a_generator_as_its_only_source():
    def draw(g):
        return load("track", "fe", seed=g).reset().observation["reference"][0]

    assert draw(np.random.default_rng(11)) == draw(np.random.default_rng(11))
    assert draw(np.random.default_rng(11)) != draw(np.random.default_rng(12))


# -- episode length -------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("task", TASKS)
def test_episode_length_is_time_limit_over_control_timestep(task, plant):
    steps = rollout(load(task, plant), np.zeros(1000))
    assert len(steps) - 1 == round(SHORT / 0.05) == 50
    assert steps[-1].last() and steps[-1].discount == 1.0
    assert all(s.mid() for s in steps[1:-1])


@pytest.mark.parametrize("plant", PLANTS)
def test_default_episode_is_150_s(plant):
    env = suite.load("flexsat", "slew", environment_kwargs={"plant": plant})
    total, steps = policies.run_episode(env, policies.zero_policy)
    assert steps == 3000
    assert env.physics.time() == pytest.approx(150.0, abs=1e-9)
    # At rest with zero torque the error stays −0.1 rad: r = 1 − Q·0.01/C.
    assert total == pytest.approx(3000 * (1.0 - metrics.COST_Q * 0.01 / flexsat.COST_MARGIN))


# -- the environments are their plants --------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
def test_environment_reproduces_its_plant_and_return_is_the_paper_cost(plant):
    """PD on the env and PD on the plant (experiment.simulate): same tip
    angles, and return = K − J/C with J the paper's cost of the plant run."""
    duration, controller = 20.0, PD(kp=20.0, kd=200.0)
    env = load("slew", plant, time_limit=duration)
    policy = policies.ControllerPolicy.for_environment(controller, env)
    step = env.reset()
    tips, total = [], 0.0
    while not step.last():
        tips.append(step.observation["tip_angle"][0])
        step = env.step(policy(step))
        total += step.reward
    sim = make_plant(plant, Params())
    sim.reset()
    traj = experiment.simulate(sim, PD(kp=20.0, kd=200.0), duration, reference=0.1)
    np.testing.assert_allclose(tips, traj.tip_angle, rtol=1e-9, atol=1e-12)
    assert policy.saturated_steps == 0
    assert total == pytest.approx(len(traj) - metrics.cost(traj) / flexsat.COST_MARGIN, rel=1e-12)


@pytest.mark.parametrize("plant", PLANTS)
def test_slew_heavy_doubles_rho_and_J(plant):
    params = load("slew_heavy", plant).physics.params
    assert (params.rho, params.J) == (2 * Params().rho, 2 * Params().J)
    nominal = load("slew", plant).physics.params
    # the MuJoCo physics records the step "auto" gave
    assert nominal.replace(mujoco_timestep="auto") == Params()
    assert nominal.mujoco_timestep == ("auto" if plant == "fe" else 0.005)


@pytest.mark.parametrize("plant", PLANTS)
def test_slew_noisy_applies_the_scenario_noise(plant):
    """The env's noisy run equals the plant driven by the study's noise model
    (scenarios.process_noise) with the seed the task draws from its random."""
    env = load("slew_noisy", plant, seed=9)
    steps = rollout(env, np.zeros(40))
    seed = np.random.RandomState(9).randint(0, 2**31 - 1)
    noise = (Disturbance(*row) for row in scenarios.process_noise(len(steps) - 1, seed))
    sim = make_plant(plant, Params())
    sim.reset()
    expected = [sim.step(0.0, next(noise)).tip_angle for _ in range(len(steps) - 1)]
    got = [s.observation["tip_angle"][0] for s in steps[1:]]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(np.array(got) - got[0])) > 0  # the noise moves it


def _observed_errors(task_steps, true_steps):
    """(K, 6) observation minus true measurement per step, columns in the
    order of scenarios.SENSED."""
    pairs = zip(task_steps, true_steps, strict=True)
    return np.array(
        [
            [a.observation[name][0] - b.observation[name][0] for name in scenarios.SENSED]
            for a, b in pairs
        ]
    )


def test_slew_sensor_noise_observes_the_scenario_errors_and_rewards_the_truth():
    """Under the same actions, slew_sensor_noise's observations are slew's
    (the true measurement) plus scenarios.sensor_noise of the seed the task
    draws from its random; its rewards are slew's exactly (true tip angle);
    both plants draw the same errors; asking for the observation spec
    mid-episode consumes no noise."""
    actions = random_actions(4)
    seed = np.random.RandomState(9).randint(0, 2**31 - 1)
    expected = scenarios.sensor_noise(len(actions) + 1, int(seed))
    for plant in PLANTS:
        env = load("slew_sensor_noise", plant, seed=9)
        assert env.task.sensed and not load("slew", plant).task.sensed
        steps = [env.reset()]
        for k, a in enumerate(actions):
            if k == 20:
                env.observation_spec()
            steps.append(env.step(np.array([a])))
        true = rollout(load("slew", plant, seed=9), actions)
        errors = _observed_errors(steps, true)
        np.testing.assert_allclose(errors, expected, rtol=1e-9, atol=1e-15)
        assert [s.reward for s in steps] == [s.reward for s in true]
        assert all(s.observation["reference"][0] == 0.1 for s in steps)
    assert np.max(np.abs(expected)) > 0


@pytest.mark.parametrize("plant", PLANTS)
def test_sensor_errors_continue_in_freshly_seeded_stretches(plant):
    """A stretch covers duration / control_dt + 1 observations; past it the
    next stretch has the next seed drawn from the task's random."""
    task = flexsat.Slew(sensors=scenarios.ScenarioSensors(duration=0.1), random=3)
    env = flexsat.make_environment(task, Params(), 0.5, {"plant": plant})
    steps = rollout(env, np.zeros(10))
    true = rollout(load("slew", plant), np.zeros(10))
    draws = np.random.RandomState(3)
    expected = np.concatenate(
        [scenarios.sensor_noise(3, int(draws.randint(0, 2**31 - 1))) for _ in range(4)]
    )[:11]
    np.testing.assert_allclose(_observed_errors(steps, true), expected, rtol=1e-9, atol=1e-15)
    with pytest.raises(ParameterError, match="step 0"):
        env.task._rows[1].value(0, 0)


def test_noise_rows_draw_each_rows_stretches_from_its_own_random_lazily():
    """Rows of process noise (stretches of 3 steps): row i at step k is row
    k % 3 of process_noise(3, seed) with the (k // 3)-th seed drawn from row
    i's random, drawn only when first asked for; the arrays of ``at`` equal
    ``value`` one row at a time; a step of a dropped stretch is refused."""
    params = Params()
    rows = scenarios.ScenarioNoise(duration=3 * params.control_dt).rows(params, 3)
    single = scenarios.ScenarioNoise(duration=3 * params.control_dt).rows(params, 1)
    randoms = [np.random.RandomState(seed) for seed in (4, 5, 6)]
    for i, random in enumerate(randoms):
        rows.restart(i, random)
    single.restart(0, np.random.RandomState(5))
    before = [r.get_state()[2] for r in randoms]
    rows.at(np.array([0]), np.array([0]))
    assert [r.get_state()[2] for r in randoms][1:] == before[1:]  # rows 1, 2 drew nothing
    seeds = np.random.RandomState(5)
    expected = np.concatenate(
        [scenarios.process_noise(3, int(seeds.randint(0, 2**31 - 1))) for _ in range(3)]
    )
    steps = np.array([0, 0, 0])
    for k in range(8):
        got = rows.at(np.array([2, 1]), steps[[2, 1]])
        assert np.array_equal(got[1], expected[k])
        assert np.array_equal(single.value(0, k), expected[k])
        steps[[1, 2]] += 1
    with pytest.raises(ParameterError, match="step 2 is gone"):
        rows.at(np.array([1]), np.array([2]))


@pytest.mark.parametrize("plant", PLANTS)
def test_suite_spec_maps_each_task_to_its_scenario(plant):
    """The scenario the spec names is the one the task's own world shows: its process
    noise, its sensors, its plant's parameters."""

    def shown_by(env) -> str:
        if env.task.noise is not None:
            return "noise"
        if env.task.sensor_noise is not None:
            return "sensor_noise"
        p, nominal = env.physics.params, Params()
        if (p.rho, p.J) != (nominal.rho, nominal.J):
            assert (p.rho, p.J) == (2 * nominal.rho, 2 * nominal.J)  # the paper's "twice"
            return "uncertainty"
        return "nominal"

    names = []
    for task in TASKS:
        env = load(task, plant)
        names.append(shown_by(env))
        assert policies.suite_spec("pd", env).scenario == names[-1]
    assert sorted(set(names)) == ["noise", "nominal", "sensor_noise", "uncertainty"]


@pytest.mark.parametrize("plant", PLANTS)
def test_each_task_carries_the_scenario_its_name_says(plant):
    """The task is built from its scenario: the plant runs its parameters,
    the controller is told its assumed ones, the noise is its noise."""
    params = Params(EI=60.0)
    for task, name in flexsat.tasks.TASK_SCENARIOS.items():
        env = suite.load(
            "flexsat", task, task_kwargs={"params": params}, environment_kwargs={"plant": plant}
        )
        world = env.task.scenario
        assert world == scenarios.make_scenario(name, params)
        assert env.task.nominal_params == world.assumed_params == params
        assert env.task.noisy == world.noisy and env.task.sensed == world.sensed
        physics = env.physics.params.replace(mujoco_timestep=params.mujoco_timestep)
        assert physics == world.plant_params


def test_a_task_built_without_a_scenario_gets_the_nominal_world_of_its_noise():
    for noise, sensors, name in [
        (None, None, "nominal"),
        (scenarios.ScenarioNoise(1.0), None, "noise"),
        (None, scenarios.ScenarioSensors(1.0), "sensor_noise"),
    ]:
        task = flexsat.Slew(noise=noise, sensors=sensors)
        env = flexsat.make_environment(task, Params(EI=60.0), 1.0, {"plant": "fe"})
        assert env.task.scenario == scenarios.make_scenario(name, Params(EI=60.0))
        assert policies.suite_spec("pd", env).scenario == name


def test_suite_spec_refuses_a_task_without_a_scenario():
    env = load("slew", "fe")
    env.task.scenario = None
    with pytest.raises(ParameterError, match="carries no scenario"):
        policies.suite_spec("pd", env)


# -- actions ---------------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
def test_actions_scale_and_clip_to_max_torque(plant):
    """Action a holds torque a·MAX_TORQUE [N·m]; beyond ±1 it is clipped."""
    over, one = rollout(load("slew", plant), [3.0]), rollout(load("slew", plant), [1.0])
    np.testing.assert_array_equal(over[1].observation["hub_rate"], one[1].observation["hub_rate"])
    env = load("slew", plant)
    assert env.task.max_torque == flexsat.MAX_TORQUE
    env.reset()
    env.step(np.array([0.5]))
    np.testing.assert_array_equal(env.physics.control(), [0.5 * flexsat.MAX_TORQUE])


@pytest.mark.parametrize("action", [[np.nan], [0.1, 0.2], []])
def test_bad_actions_are_rejected(action):
    env = load("slew", "fe")
    env.reset()
    with pytest.raises(ParameterError, match="action"):
        env.step(np.array(action))


# -- rewards and controllers --------------------------------------------------------
def test_reward_is_one_minus_the_normalized_stage_cost():
    C = flexsat.COST_MARGIN
    assert flexsat.reward_from_cost(0.0) == 1.0
    assert flexsat.reward_from_cost(0.25 * C) == pytest.approx(0.75, rel=1e-14)
    assert flexsat.reward_from_cost(C) == 0.0 and flexsat.reward_from_cost(3 * C) == 0.0
    assert flexsat.stage_cost(0.1, 200.0) == pytest.approx(1000 * 0.01 + 0.25e-3 * 200.0**2)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("name", ["lyapunov", "deepc"])
def test_paper_controllers_beat_zero_torque_and_random_actions_on_slew(name, plant):
    """The adapter runs the paper's controllers unchanged on either plant;
    both earn more than doing nothing and than uniform random actions, and
    stay within the action bound (not saturated)."""
    duration = 60.0
    env = load("slew", plant, time_limit=duration)
    adapter = policies.ControllerPolicy.for_environment(
        policies.make_controller(name, env, seed=0), env
    )
    ours = policies.evaluate(env, adapter)
    zero = policies.evaluate(env, policies.zero_policy)
    rand = policies.evaluate(env, policies.random_policy(0))
    assert ours["steps"] == zero["steps"] == rand["steps"] == 1200
    assert ours["return"] > zero["return"] > rand["return"]
    assert ours["cost"] < zero["cost"] < rand["cost"]
    assert adapter.saturated_steps == 0


@pytest.mark.parametrize("plant", PLANTS)
def test_reward_order_is_the_paper_cost_order(plant):
    """Several controllers on slew: sorting by return is sorting by cost."""
    duration = 40.0
    runs = {"zero": ZeroTorque()}
    for kp, kd in ((2.0, 50.0), (20.0, 200.0), (50.0, 400.0)):
        runs[f"pd{kp:g}"] = PD(kp=kp, kd=kd)
    runs["lyapunov"] = policies.make_controller("lyapunov", load("slew", plant))
    results = []
    for controller in runs.values():
        env = load("slew", plant, time_limit=duration)
        total, _ = policies.run_episode(
            env, policies.ControllerPolicy.for_environment(controller, env)
        )
        sim = make_plant(plant, Params())
        sim.reset()
        traj = experiment.simulate(sim, controller, duration, reference=0.1)
        results.append((metrics.cost(traj), total))
    costs, returns = zip(*results, strict=True)
    assert len(set(np.round(costs, 6))) == len(costs)  # distinct: the test can fail
    assert list(np.argsort(costs)) == list(np.argsort(returns)[::-1])


def test_controller_policy_needs_dict_observations_and_names_bad_controllers(capsys):
    env = load("slew", "fe", flat_observation=True)
    policy = policies.ControllerPolicy.for_environment(PD(), env)
    with pytest.raises(ParameterError, match="flat_observation"):
        policy(env.reset())
    assert policies.main(["--controllers", "bogus", "--plants", "fe", "--time-limit", "1"]) == 2
    assert "'bogus'" in capsys.readouterr().err


def test_returns_command_prints_one_json_object(capsys):
    import json

    assert policies.main(["--controllers", "none,pd", "--plants", "fe", "--time-limit", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["controller"]: r for r in out["rows"]}
    assert rows["none"]["steps"] == 20
    # At rest the error is −0.1 rad for all 20 steps: return 20·(1 − 10/C).
    assert rows["none"]["return"] == pytest.approx(20 * (1 - 10 / flexsat.COST_MARGIN))
    assert rows["pd"]["return"] == pytest.approx(20 - rows["pd"]["cost"] / flexsat.COST_MARGIN)


def test_suite_modules_import_each_other_without_cycles():
    """The backend interface sits below both physics modules: among the
    modules of mjsat.suite no import (module or function level) closes a
    cycle."""
    import ast
    import graphlib
    import pathlib

    folder = pathlib.Path(suite.__file__).parent
    names = {path.stem for path in folder.glob("*.py") if path.stem != "__init__"}
    graph = {}
    for name in names:
        tree = ast.parse((folder / f"{name}.py").read_text(encoding="utf-8"))
        imported = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                imported.add(node.module.removeprefix("mjsat.suite."))
                if node.module == "mjsat.suite":
                    imported.update(alias.name for alias in node.names)
            elif isinstance(node, ast.Import):
                imported.update(a.name.removeprefix("mjsat.suite.") for a in node.names)
        graph[name] = imported & names - {name}
    assert graph["flexsat"] >= {"backend", "fe_env"} and "flexsat" not in graph["fe_env"]
    tuple(graphlib.TopologicalSorter(graph).static_order())  # CycleError on a cycle


@pytest.mark.parametrize("share_model", [False, True])
def test_physics_copy_is_independent_and_shares_the_model_when_asked(share_model):
    env = load("slew", "mujoco")
    env.reset()
    for _ in range(5):
        env.step([0.3])
    physics = env.physics
    twin = physics.copy(share_model=share_model)
    assert (twin.model.ptr is physics.model.ptr) == share_model
    assert twin.data.ptr is not physics.data.ptr
    np.testing.assert_array_equal(twin.data.qpos, physics.data.qpos)
    assert twin.measurement() == physics.measurement()
    twin.apply(1.0)
    twin.step()
    assert twin.time() > physics.time() and twin.measurement() != physics.measurement()


def test_task_lists_are_the_suites():
    """The package lists its tasks without importing dm_control; they are
    SUITE's, and every one is tagged benchmarking."""
    pairs = tuple((flexsat.DOMAIN, name) for name in flexsat.SUITE.keys())
    assert suite.ALL_TASKS == pairs
    assert suite.BENCHMARKING == tuple(
        (flexsat.DOMAIN, name) for name in flexsat.SUITE.tagged("benchmarking").keys()
    )
    assert suite.TASKS_BY_DOMAIN == {flexsat.DOMAIN: tuple(flexsat.SUITE.keys())}


def test_rewards_are_dm_controls_tolerance_bit_for_bit():
    """The task core writes dm_control's rewards.tolerance out (so that it
    need not import dm_control): the same values to the last bit, scalars
    and arrays, on both sides of the margin."""
    from dm_control.utils import rewards

    costs = np.concatenate(
        [
            [0.0, 1e-300, flexsat.COST_MARGIN, np.nextafter(flexsat.COST_MARGIN, 0.0)],
            np.random.default_rng(0).uniform(0.0, 2 * flexsat.COST_MARGIN, 1000),
        ]
    )
    expected = rewards.tolerance(
        np.sqrt(costs),
        bounds=(0.0, 0.0),
        margin=math.sqrt(flexsat.COST_MARGIN),
        sigmoid="quadratic",
        value_at_margin=0.0,
    )
    np.testing.assert_array_equal(flexsat.rewards_from_costs(costs), expected)
    for cost, value in zip(costs[:50], expected[:50], strict=True):
        assert flexsat.reward_from_cost(float(cost)) == value
