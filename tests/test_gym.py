"""The flexsat tasks as Gymnasium environments, single and batched.

Independent references: Gymnasium's own env checker; the dm_control suite
environment seeded with the same generator (equal step by step); random
draws recomputed from a fresh generator with the same seed; the analytic
return of a zero-torque slew; the FE plant driven by the study's noise
model; MuJoCo's renderer for the NumPy-drawn FE frames; and, for the vector
environment, Gymnasium's SyncVectorEnv of single environments (the
step-by-step version of the batched path).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")  # no display: never GLFW

import gymnasium
import numpy as np
import pytest
import scipy.ndimage
from gymnasium.utils import seeding
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import mjsat
from mjsat import metrics, scenarios, suite
from mjsat.errors import ParameterError, SimulationError
from mjsat.params import Params
from mjsat.plants.base import Disturbance
from mjsat.plants.fe import FEPlant
from mjsat.registration import GYM_IDS, MAX_EPISODE_STEPS, SCALED_GYM_IDS
from mjsat.scenarios import process_noise
from mjsat.suite import flexsat, gym_env, gym_vector, tasks
from tests.support import OTHER_PARAMS, PATHS

TASKS = list(GYM_IDS)
BACKENDS = ["fe", "mujoco"]
#: A light, soft plant whose tip passes L/2 within a few steps of full torque.
DIVERGING = Params(EI=2.0, J=1.0, rho=2.0)


def make(task, backend="fe", **kwargs):
    return gymnasium.make(GYM_IDS[task], backend=backend, **kwargs)


def rollout(env, actions, seed):
    """(observations, rewards, terminated, truncated) of one episode."""
    obs, _ = env.reset(seed=seed)
    out = [(obs, None, False, False)]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(np.array([a]))
        out.append((obs, reward, terminated, truncated))
        if terminated or truncated:
            break
    return out


# -- registration ------------------------------------------------------------------
def test_ids_are_registered_with_the_suite_episode_length():
    assert set(GYM_IDS) == set(flexsat.TASKS)
    assert MAX_EPISODE_STEPS == round(flexsat.DEFAULT_TIME_LIMIT / Params().control_dt)
    for task, env_id in GYM_IDS.items():
        spec = gymnasium.spec(env_id)
        assert env_id.startswith("mjsat/FlexSat-")
        assert spec.max_episode_steps == 3000 and spec.kwargs == {"task": task}
        assert spec.vector_entry_point is not None


@pytest.mark.parametrize("first", ["mjsat", "gymnasium"])
def test_import_mjsat_registers_in_either_order_without_heavy_imports(first):
    """``import mjsat`` loads none of numpy, gymnasium, mujoco, dm_control
    (the CLI sets BLAS threads before numpy loads); the ids appear in
    gymnasium's registry whichever is imported first."""
    heavy = "('numpy', 'gymnasium', 'mujoco', 'dm_control')"
    code = (
        "import sys\n"
        + (
            "import mjsat\n"
            f"heavy = [m for m in {heavy} if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "import gymnasium\n"
            if first == "mjsat"
            else "import gymnasium, mjsat\n"
        )
        + "ids = sorted(k for k in gymnasium.registry if k.startswith('mjsat/'))\n"
        "assert 'mujoco' not in sys.modules and 'dm_control' not in sys.modules\n"
        "print(','.join(ids))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        cwd=os.path.dirname(os.path.dirname(mjsat.__file__)),
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().split(",") == sorted([*GYM_IDS.values(), *SCALED_GYM_IDS.values()])


# -- the single environment ----------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_env_checker_passes_without_warnings(task, backend):
    env = make(task, backend, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


@pytest.mark.parametrize("params", [Params()] + OTHER_PARAMS)
def test_spaces_are_the_documented_bounds(params):
    env = make("track", params=params).unwrapped
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
    space = env.observation_space
    assert space.dtype == np.float64 and space.shape == (len(flexsat.OBSERVATIONS),)
    l = params.L / params.segments
    expected = {
        "tip_angle": 1e3,
        "hub_angle": 1e3,
        "hub_rate": 1e4,
        "tip_deflection": params.L / 2,
        "root_curvature": 1 / l,
        "root_curvature_rate": 1e4 / l,
        "reference": 0.15,
    }
    np.testing.assert_allclose(space.high, [expected[n] for n in flexsat.OBSERVATIONS], rtol=1e-15)
    np.testing.assert_array_equal(space.low, -space.high)
    assert env.metadata["render_fps"] == pytest.approx(1 / params.control_dt)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_episode_equals_the_suite_episode_with_the_same_generator(task, backend):
    """reset(seed=s) seeds np_random; the task draws from it: the suite
    environment given that generator yields the same episode exactly."""
    actions = np.random.default_rng(3).uniform(-1.2, 1.2, 12)
    steps = rollout(make(task, backend), actions, seed=11)
    reference = suite.load(
        "flexsat",
        task,
        task_kwargs={"random": seeding.np_random(11)[0], "time_limit": 10.0},
        environment_kwargs={"plant": backend},
    )
    expected = [reference.reset()] + [reference.step([a]) for a in actions]
    for (obs, reward, terminated, truncated), ts in zip(steps, expected, strict=True):
        np.testing.assert_array_equal(
            obs, [ts.observation[name][0] for name in flexsat.OBSERVATIONS]
        )
        assert reward == ts.reward and not terminated and not truncated


@pytest.mark.parametrize("task", ["stabilize", "track"])
def test_seeded_reset_draws_from_np_random(task):
    """Initial vibration and reference of two consecutive episodes after
    reset(seed) are the next draws of np_random(seed)'s bit generator."""
    env = make(task)
    first = env.reset(seed=21)[0]
    second = env.reset()[0]
    draws = np.random.RandomState(seeding.np_random(21)[0].bit_generator)
    index = flexsat.OBSERVATIONS.index
    for obs in (first, second):
        if task == "stabilize":
            delta = draws.uniform(
                -flexsat.STABILIZE_TIP_DEFLECTION, flexsat.STABILIZE_TIP_DEFLECTION
            )
            draws.uniform(-flexsat.STABILIZE_TIP_RATE, flexsat.STABILIZE_TIP_RATE)
            assert obs[index("tip_deflection")] == pytest.approx(delta, rel=1e-12)
            assert obs[index("reference")] == 0.0
        else:
            magnitude = draws.uniform(*flexsat.TRACK_REFERENCE_RANGE)
            sign = 1.0 if draws.rand() < 0.5 else -1.0
            assert obs[index("reference")] == sign * magnitude
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(env.reset(seed=21)[0], first)


def test_noisy_slew_applies_the_noise_seeded_from_np_random():
    env = make("slew_noisy")
    steps = rollout(env, np.zeros(30), seed=4)
    draws = np.random.RandomState(seeding.np_random(4)[0].bit_generator)
    noise_seed = draws.randint(0, 2**31 - 1)
    plant = FEPlant(Params())
    expected = [
        plant.step(0.0, Disturbance(*row)).tip_angle for row in process_noise(30, int(noise_seed))
    ]
    got = [obs[flexsat.OBSERVATIONS.index("tip_angle")] for obs, *_ in steps[1:]]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_full_zero_torque_slew_truncates_at_3000_with_the_analytic_return():
    """Zero torque leaves the tip at 0 with reference 0.1 rad: every step
    costs Q · 0.01, so the return is 3000 (1 − Q · 0.01 / COST_MARGIN)."""
    steps = rollout(make("slew"), np.zeros(4000), seed=0)
    assert len(steps) == 3001
    assert [s[3] for s in steps[1:]] == [False] * 2999 + [True]
    assert not any(s[2] for s in steps)
    total = sum(s[1] for s in steps[1:])
    assert total == pytest.approx(
        3000 * (1 - metrics.COST_Q * 0.01 / flexsat.COST_MARGIN), rel=1e-12
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_divergence_terminates_with_the_observation_clipped_into_the_box(backend):
    """Full torque on a light, soft plant: the step whose tip deflection
    passes L/2 (per the suite's unclipped observation) terminates; the
    steps before it are the suite's; the terminal observation is clipped."""
    env = make("slew", backend, params=DIVERGING)
    reference = suite.load(
        "flexsat", "slew", task_kwargs={"params": DIVERGING}, environment_kwargs={"plant": backend}
    )
    env.reset(seed=0)
    reference.reset()
    high = env.observation_space.high
    steps = 0
    for k in range(100):
        steps = k + 1
        obs, reward, terminated, truncated, info = env.step(np.array([1.0]))
        ts = reference.step([1.0])
        raw = np.array([ts.observation[name][0] for name in flexsat.OBSERVATIONS])
        outside = np.abs(raw) > high
        assert terminated == outside.any() and not truncated and reward == ts.reward
        assert info["torque"] == 10.0 and info["cost"] == reference.task.last_cost
        if terminated:
            break
    assert terminated and steps > 1
    np.testing.assert_array_equal(obs, np.clip(raw, -high, high))
    assert obs in env.observation_space


def test_info_holds_the_stage_cost_of_the_step():
    env = make("track")
    obs, _ = env.reset(seed=2)
    _, reward, _, _, info = env.step(np.array([0.3]))
    error = obs[0] - obs[flexsat.OBSERVATIONS.index("reference")]
    assert info["cost"] == pytest.approx(
        metrics.COST_Q * error**2 + metrics.COST_R * 3.0**2, rel=1e-14
    )
    assert info["torque"] == pytest.approx(3.0, rel=1e-15)
    assert reward == pytest.approx(1 - info["cost"] / flexsat.COST_MARGIN, rel=1e-14)


def _beam(frame):
    """Pixels of the appendage: bright and orange (not the floor, the hub,
    the white hub axis or the green reference)."""
    rgb = frame.astype(int)
    return (rgb[..., 0] > 180) & (rgb[..., 0] - rgb[..., 2] > 60)


def _dark_floor(frame):
    """Pixels of the floor's dark squares (blue, dim)."""
    rgb = frame.astype(int)
    return (rgb[..., 2] > rgb[..., 0] + 50) & (rgb.sum(axis=2) < 315)


def test_fe_frames_match_mujoco_frames():
    """The NumPy-drawn FE top view and MuJoCo's top camera show the same
    appendage: every beam pixel of one lies within 3 px of a beam pixel of
    the other (a deflected, rotated state); and the same floor squares."""
    frames = []
    for backend in BACKENDS:
        env = make("stabilize", backend, render_mode="rgb_array", width=200, height=150)
        env.reset(seed=3)
        for _ in range(40):
            env.step(np.array([1.0]))
        frames.append(env.render())
    for frame in frames:
        assert frame.shape == (150, 200, 3) and frame.dtype == np.uint8
    a, b = (_beam(f) for f in frames)
    assert a.sum() > 50 and b.sum() > 50
    for one, other in ((a, b), (b, a)):
        distance = scipy.ndimage.distance_transform_edt(~other)
        assert distance[one].max() <= 3.0
    dark = [_dark_floor(f) for f in frames]
    assert 0.3 < dark[0].mean() < 0.6
    assert np.mean(dark[0] == dark[1]) > 0.95


def test_render_without_render_mode_is_none():
    env = make("slew")
    env.reset(seed=0)
    assert env.render() is None


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"backend": "ode"}, ["'ode'", "fe", "mujoco"]),
        ({"task": "swingup"}, ["'swingup'", "slew", "track"]),
        ({"render_mode": "human"}, ["'human'", "rgb_array"]),
        ({"backend": "fe", "camera": "oblique"}, ["'oblique'", "top"]),
        ({"width": 0}, ["width=0"]),
    ],
)
def test_bad_arguments_are_rejected_naming_the_value(kwargs, words):
    with pytest.raises(ParameterError) as info:
        gym_env.FlexSatEnv(**kwargs)
    for word in words:
        assert word in str(info.value)


def test_bad_actions_and_options_are_rejected():
    env = make("slew").unwrapped
    with pytest.raises(ParameterError, match="options"):
        env.reset(options={"state": 1})
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="finite"):
        env.step(np.array([np.nan]))


# -- the vector environment ------------------------------------------------------------
#: Rows of the equality tests by backend: MuJoCo's single envs build a model each.
ROWS = {"fe": 64, "mujoco": 6}


def make_pair(task, num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, backend="fe", **kwargs):
    vector = gymnasium.make_vec(
        GYM_IDS[task],
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        backend=backend,
        autoreset_mode=autoreset_mode,
        **kwargs,
    )
    sync = gymnasium.make_vec(
        GYM_IDS[task],
        num_envs=num_envs,
        vectorization_mode="sync",
        backend=backend,
        vector_kwargs={"autoreset_mode": autoreset_mode},
        **kwargs,
    )
    return vector, sync


def assert_same_info(info, info_s, tol):
    """Batched infos equal: arrays to ``tol``, dtypes exactly, nested
    ``final_info`` dicts key by key, ``final_obs`` object arrays row by row."""
    assert info.keys() == info_s.keys()
    for key in info:
        if isinstance(info[key], dict):
            assert_same_info(info[key], info_s[key], tol)
        elif key == "final_obs":
            assert [x is None for x in info[key]] == [x is None for x in info_s[key]]
            for x, y in zip(info[key], info_s[key], strict=True):
                if x is not None:
                    np.testing.assert_allclose(x, y, rtol=tol, atol=tol)
        else:
            assert info[key].dtype == info_s[key].dtype, key
            np.testing.assert_allclose(info[key], info_s[key], rtol=tol, atol=tol)


# Kind 2 of the tolerance policy (tests/support.py): the vector env's rows against single
# envs; the FE matrix product rounds differently from the single plant's step, by ~1e-12,
# MuJoCo's vectorized measurement from the single one's, by ~1e-16 (same mj_step calls).
# The observations and rewards are of order one or less, so PATHS both relative and absolute
# is PATHS of their range or tighter.
def assert_same_step(got, expected, tol=PATHS):
    obs, rewards, terminated, truncated, info = got
    obs_s, rewards_s, terminated_s, truncated_s, info_s = expected
    np.testing.assert_allclose(obs, obs_s, rtol=tol, atol=tol)
    np.testing.assert_allclose(rewards, rewards_s, rtol=tol, atol=tol)
    np.testing.assert_array_equal(terminated, terminated_s)
    np.testing.assert_array_equal(truncated, truncated_s)
    assert_same_info(info, info_s, tol)


def run_pair(vector, sync, actions, seed):
    """Step both in lockstep; returns the numbers of terminations,
    truncations and autoresets (with autoreset disabled, the rows that
    ended are reset by reset_mask before the next step, in both)."""
    obs_v, info_v = vector.reset(seed=seed)
    obs_s, info_s = sync.reset(seed=seed)
    np.testing.assert_allclose(obs_v, obs_s, rtol=PATHS, atol=PATHS)
    assert info_v == info_s == {}
    mode = vector.metadata["autoreset_mode"]
    assert sync.metadata["autoreset_mode"] == mode
    counts = np.zeros(3, dtype=int)
    pending = np.zeros(vector.num_envs, dtype=bool)
    for a in actions:
        if mode == AutoresetMode.DISABLED and pending.any():
            options = {"reset_mask": pending.copy()}
            obs_v, _ = vector.reset(options=dict(options))
            obs_s, _ = sync.reset(options=dict(options))
            np.testing.assert_allclose(obs_v, obs_s, rtol=PATHS, atol=PATHS)
        got, expected = vector.step(a), sync.step(a)
        assert_same_step(got, expected)
        if mode == AutoresetMode.SAME_STEP:
            assert ("final_obs" in got[4]) == (got[2] | got[3]).any()
        counts += [got[2].sum(), got[3].sum(), pending.sum()]
        pending = got[2] | got[3]
    return tuple(counts)


MODES = list(AutoresetMode)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("task", TASKS)
def test_vector_env_equals_64_single_envs_over_several_episodes(task, mode, backend):
    """Same seed, same actions (some beyond ±1): the batched environment
    gives what SyncVectorEnv of 64 FlexSatEnvs gives (MuJoCo: 6), autoresets
    included, over more than two episodes per row, in every autoreset mode."""
    n = ROWS[backend]
    vector, sync = make_pair(task, n, max_episode_steps=9, autoreset_mode=mode, backend=backend)
    actions = np.random.default_rng(5).uniform(-1.3, 1.3, (25, n, 1))
    # next_step spends a step on each autoreset: 25 steps end 2 episodes per
    # row; the other modes reset within the step (or between): 2 episodes too.
    assert run_pair(vector, sync, actions, seed=100) == (0, 2 * n, 2 * n)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("mode", MODES)
def test_scaled_vector_env_equals_single_scaled_envs(mode, backend):
    """The scaled id batched equals its single environments, divergences and
    autoresets included (the scaled reward beyond the clip too)."""
    n = 16 if backend == "fe" else 4
    kwargs = {"backend": backend, "max_episode_steps": 30, "params": DIVERGING}
    vector = gymnasium.make_vec(
        SCALED_GYM_IDS["slew"],
        num_envs=n,
        vectorization_mode="vector_entry_point",
        autoreset_mode=mode,
        **kwargs,
    )
    sync = gymnasium.make_vec(
        SCALED_GYM_IDS["slew"],
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )
    actions = np.random.default_rng(12).uniform(-0.6, 0.6, (40, n, 1))
    terminated, truncated, _ = run_pair(vector, sync, actions, seed=2)
    assert terminated > 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_equals_single_envs_across_sensor_noise_stretches(monkeypatch, backend):
    """With sensor-noise stretches of 5 observations (a 0.2 s default
    duration), rows cross several stretches and autoresets: still equal."""
    monkeypatch.setattr(scenarios, "STRETCH_DURATION", 0.2)
    vector, sync = make_pair("slew_sensor_noise", 8, max_episode_steps=9, backend=backend)
    assert vector.unwrapped._sensor_rows.size == 5
    actions = np.random.default_rng(8).uniform(-1, 1, (25, 8, 1))
    assert run_pair(vector, sync, actions, seed=3) == (0, 2 * 8, 2 * 8)


def test_sensor_noise_env_observes_the_truth_plus_the_drawn_errors():
    """The Gymnasium env's observations are slew's plus the errors of the
    seed drawn from np_random; rewards and info are slew's exactly."""
    actions = np.random.default_rng(1).uniform(-1, 1, 20)
    noisy, true = rollout(make("slew_sensor_noise"), actions, 7), rollout(make("slew"), actions, 7)
    seed = np.random.RandomState(seeding.np_random(7)[0].bit_generator).randint(0, 2**31 - 1)
    errors = scenarios.sensor_noise(21, int(seed))
    columns = [flexsat.OBSERVATIONS.index(name) for name in scenarios.SENSED]
    for k, ((obs, reward, *_), (obs_t, reward_t, *_)) in enumerate(zip(noisy, true, strict=True)):
        np.testing.assert_allclose(obs[columns] - obs_t[columns], errors[k], rtol=1e-9, atol=1e-15)
        assert obs[-1] == obs_t[-1] and reward == reward_t


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_equals_single_envs_when_rows_diverge_at_different_steps(backend):
    n = 64 if backend == "fe" else 8
    vector, sync = make_pair(
        "stabilize", n, max_episode_steps=12, params=DIVERGING, backend=backend
    )
    actions = np.sign(np.random.default_rng(6).uniform(-1, 1, (40, n, 1))) * np.random.default_rng(
        7
    ).uniform(0.5, 1.0, (40, n, 1))
    terminated, truncated, resets = run_pair(vector, sync, actions, seed=1)
    assert terminated >= n // 3 and truncated >= n // 3
    assert resets >= terminated + truncated - n


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_partial_reset_and_seed_lists_match_sync(backend):
    vector, sync = make_pair("track", 8, max_episode_steps=50, backend=backend)
    seeds = [3, None, 5, 7, None, 1, 2, 9]
    mask = np.array([True, False, True, True, False, False, True, True])
    actions = np.random.default_rng(8).uniform(-1, 1, (6, 8, 1))
    vector.reset(seed=0)
    sync.reset(seed=0)
    for a in actions[:3]:
        assert_same_step(vector.step(a), sync.step(a))
    options = {"reset_mask": mask}
    obs_v, _ = vector.reset(seed=seeds, options=dict(options))
    obs_s, _ = sync.reset(seed=seeds, options=dict(options))
    np.testing.assert_allclose(obs_v, obs_s, rtol=PATHS, atol=PATHS)
    for a in actions[3:]:
        assert_same_step(vector.step(a), sync.step(a))


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_spaces_metadata_and_default_episode_length(backend):
    envs = gymnasium.make_vec(
        GYM_IDS["slew"], num_envs=3, vectorization_mode="vector_entry_point", backend=backend
    )
    single = make("slew", backend).unwrapped
    assert envs.unwrapped.params == single.params
    assert envs.metadata["render_fps"] == single.metadata["render_fps"]
    assert envs.num_envs == 3 and envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == batch_space(single.observation_space, 3)
    assert envs.action_space == batch_space(single.action_space, 3)
    assert envs.unwrapped.max_episode_steps == MAX_EPISODE_STEPS
    envs.reset(seed=0)
    truncated = [envs.step(np.zeros((3, 1)))[3] for _ in range(MAX_EPISODE_STEPS)]
    assert not np.any(truncated[:-1]) and np.all(truncated[-1])


def test_vector_env_frames_are_the_single_env_frames():
    vector = gymnasium.make_vec(
        GYM_IDS["stabilize"],
        num_envs=2,
        vectorization_mode="vector_entry_point",
        backend="fe",
        render_mode="rgb_array",
        width=120,
        height=90,
    )
    vector.reset(seed=4)
    for _ in range(10):
        vector.step(np.full((2, 1), 0.7))
    frames = vector.render()
    for i, frame in enumerate(frames):
        single = make("stabilize", render_mode="rgb_array", width=120, height=90)
        single.reset(seed=4 + i)
        for _ in range(10):
            single.step(np.array([0.7]))
        assert np.mean(np.any(frame != single.render(), axis=2)) < 0.002


def test_vector_entry_point_batches_mujoco_by_default():
    """Without backend (MuJoCo, as for make) the vector entry point gives the
    batched env on MuJoCo, equal to the sync mode's MuJoCo envs."""
    envs = gymnasium.make_vec(GYM_IDS["track"], num_envs=2, max_episode_steps=3)
    assert isinstance(envs, gym_vector.FlexSatVectorEnv) and envs.backend == "mujoco"
    sync = gymnasium.make_vec(
        GYM_IDS["track"], num_envs=2, max_episode_steps=3, vectorization_mode="sync"
    )
    actions = np.random.default_rng(9).uniform(-1, 1, (7, 2, 1))
    terminated, truncated, resets = run_pair(envs, sync, actions, seed=3)
    assert (terminated, truncated, resets) == (0, 4, 2)
    envs.close()
    with pytest.raises(SimulationError, match="close"):
        envs.unwrapped._batch.step(0.0)


def test_mujoco_vector_env_frames_are_the_fe_drawing_of_its_beam():
    """The MuJoCo rows draw the NumPy top view of their own beam: at rest it
    is the FE drawing; after a slew it has turned as the single env's hub."""
    kwargs = {"render_mode": "rgb_array", "width": 120, "height": 90}
    frames = {
        b: gymnasium.make_vec(
            GYM_IDS["slew"],
            num_envs=2,
            vectorization_mode="vector_entry_point",
            backend=b,
            **kwargs,
        )
        for b in BACKENDS
    }
    for envs in frames.values():
        envs.reset(seed=0)
    fe, mj = (frames[b].render() for b in BACKENDS)
    assert len(mj) == 2 and mj[0].shape == (90, 120, 3)
    assert np.mean(np.any(fe[0] != mj[0], axis=2)) < 0.002


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_passes_the_gymnasium_checks_on_its_single_env(backend):
    """The vector env's single spaces are those of a single env that passes
    Gymnasium's check_env; its batched spaces contain what it returns."""
    envs = gymnasium.make_vec(
        GYM_IDS["track"], num_envs=3, vectorization_mode="vector_entry_point", backend=backend
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(make("track", backend).unwrapped)
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    obs, rewards, *_ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs) and rewards.dtype == np.float64


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"backend": "ode"}, ["'ode'", "fe", "mujoco"]),
        ({"num_envs": 0}, ["num_envs=0"]),
        ({"max_episode_steps": 0}, ["max_episode_steps=0"]),
        ({"backend": "mujoco", "max_episode_steps": 0}, ["max_episode_steps=0"]),
        ({"backend": "mujoco", "threads": 0}, ["threads=0"]),
        ({"backend": "fe", "threads": 2}, ["threads=2", "FE"]),
    ],
)
def test_vector_env_rejects_bad_arguments(kwargs, words):
    with pytest.raises(ParameterError) as info:
        gymnasium.make_vec(
            GYM_IDS["slew"],
            vectorization_mode="vector_entry_point",
            **{"num_envs": 2, "backend": "fe", **kwargs},
        )
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_vector_env_rejects_non_finite_actions_of_stepping_rows(backend):
    envs = gymnasium.make_vec(
        GYM_IDS["slew"], num_envs=2, vectorization_mode="vector_entry_point", backend=backend
    )
    envs.reset(seed=0)
    with pytest.raises(ParameterError, match=r"sub-environments \[1\]"):
        envs.step(np.array([[0.0], [math.inf]]))


# -- Gymnasium conventions ------------------------------------------------------------
def test_float64_actions_are_accepted_and_give_the_same_torque():
    """The action space is float32; a float64 action not representable in
    float32 is used as given (torque = 10 N·m · a, to the last bit)."""
    env = make("slew").unwrapped
    assert env.action_space.dtype == np.float32
    env.reset(seed=0)
    a = 0.1  # not a float32 number
    _, _, _, _, info = env.step(np.array([a], dtype=np.float64))
    assert info["torque"] == a * flexsat.MAX_TORQUE


def test_rate_limit_is_the_mujoco_plants_velocity_limit():
    from mjsat.plants.mujoco import VELOCITY_LIMIT

    assert gym_env.RATE_LIMIT == VELOCITY_LIMIT


@pytest.mark.parametrize("backend", BACKENDS)
def test_stepping_before_reset_raises_reset_needed(backend):
    single = gym_env.FlexSatEnv("slew", backend)
    with pytest.raises(gymnasium.error.ResetNeeded):
        single.step(np.zeros(1, dtype=np.float32))
    vector = gymnasium.make_vec(
        GYM_IDS["slew"], num_envs=2, vectorization_mode="vector_entry_point", backend=backend
    )
    with pytest.raises(gymnasium.error.ResetNeeded):
        vector.step(np.zeros((2, 1), dtype=np.float32))


@pytest.mark.parametrize("backend", BACKENDS)
def test_disabled_autoreset_needs_a_reset_of_the_rows_that_ended(backend):
    envs = gymnasium.make_vec(
        GYM_IDS["slew"],
        num_envs=3,
        vectorization_mode="vector_entry_point",
        backend=backend,
        max_episode_steps=2,
        autoreset_mode="disabled",
    )
    assert envs.metadata["autoreset_mode"] is AutoresetMode.DISABLED
    envs.reset(seed=0)
    envs.step(np.zeros((3, 1)))
    assert envs.step(np.zeros((3, 1)))[3].all()
    with pytest.raises(gymnasium.error.ResetNeeded, match=r"\[0, 1, 2\]"):
        envs.step(np.zeros((3, 1)))
    envs.reset(options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(gymnasium.error.ResetNeeded, match=r"\[1\]"):
        envs.step(np.zeros((3, 1)))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", [(1, 3), (2, 1), (3, 2), (3, 1, 1)])
def test_action_shapes_are_checked_with_one_message_on_both_backends(backend, shape):
    envs = gymnasium.make_vec(
        GYM_IDS["slew"], num_envs=3, vectorization_mode="vector_entry_point", backend=backend
    )
    envs.reset(seed=0)
    with pytest.raises(ParameterError) as info:
        envs.step(np.zeros(shape))
    assert str(info.value) == (
        f"actions of shape {shape} must have shape (3, 1): one normalized hub torque "
        "per sub-environment"
    )
    envs.step(np.zeros(3))  # (num_envs,) is accepted too


def test_single_env_rejects_actions_of_another_shape():
    env = make("slew").unwrapped
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=r"shape \(1, 1\) must have shape \(1,\)"):
        env.step(np.zeros((1, 1)))


def test_bad_autoreset_mode_is_rejected_naming_the_modes():
    with pytest.raises(ParameterError) as info:
        gymnasium.make_vec(
            GYM_IDS["slew"],
            num_envs=2,
            vectorization_mode="vector_entry_point",
            backend="fe",
            autoreset_mode="later",
        )
    assert "'later'" in str(info.value) and "same_step" in str(info.value)


# -- the learning variant (scaled) --------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_scaled_env_is_the_v0_episode_on_scales_of_order_one(backend):
    """the scaled id observes v0's observation / OBSERVATION_SCALE and is rewarded
    −c/10 = 4 (r − 1) within the clip (to the rounding of one subtraction and
    one product, < 1e-14 on rewards of order one), with v0's dynamics."""
    v0, v1 = make("slew", backend), gymnasium.make(SCALED_GYM_IDS["slew"], backend=backend)
    scale = np.array(tasks.OBSERVATION_SCALE)
    obs0, _ = v0.reset(seed=1)
    obs1, _ = v1.reset(seed=1)
    np.testing.assert_array_equal(obs1, obs0 / scale)
    assert v1.observation_space.high.tolist() == (v0.observation_space.high / scale).tolist()
    for a in np.random.default_rng(2).uniform(-1, 1, 30):
        obs0, r0, *_, info0 = v0.step(np.array([a], np.float32))
        obs1, r1, *_, info1 = v1.step(np.array([a], np.float32))
        np.testing.assert_array_equal(obs1, obs0 / scale)
        assert info1 == info0
        assert r1 == pytest.approx(tasks.REWARD_GAIN * (r0 - 1.0), abs=1e-14)
        assert r1 == pytest.approx(-info0["cost"] / 10.0, rel=1e-14)


def test_scaled_reward_falls_on_linearly_beyond_the_clip():
    """Huber of √(c/C): continuous at c = C (−4), then −4 (2x − 1)."""
    C = flexsat.COST_MARGIN
    assert tasks.scaled_rewards(C) == -4.0
    assert tasks.scaled_rewards(4 * C) == pytest.approx(-12.0, rel=1e-15)
    costs = np.array([0.0, 10.0, C, 9 * C])
    np.testing.assert_allclose(tasks.scaled_rewards(costs), [0.0, -1.0, -4.0, -20.0], rtol=1e-15)
