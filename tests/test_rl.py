"""The flexsat environments with Stable-Baselines3 (the ``rl`` extra).

Skipped where stable-baselines3 (and torch) are not installed; CI runs this
module in the RL environment (see the README's Gymnasium section).
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest

sb3 = pytest.importorskip(
    "stable_baselines3", reason="stable-baselines3 is not installed (pip install mjsat[rl])"
)
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402

import mjsat  # noqa: E402, F401
from mjsat.errors import ParameterError  # noqa: E402
from mjsat.params import Params  # noqa: E402
from mjsat.registration import GYM_IDS, SCALED_GYM_IDS  # noqa: E402
from mjsat.suite.sb3 import FlexSatVecEnv, make_sb3_vec_env  # noqa: E402
from tests.support import PATHS, assert_same_table, run_headless  # noqa: E402

#: A light, soft plant whose tip passes L/2 within a few steps of full torque.
DIVERGING = Params(EI=2.0, J=1.0, rho=2.0)
IDS = [GYM_IDS["slew"], GYM_IDS["track"], SCALED_GYM_IDS["slew"]]


@pytest.mark.parametrize("backend", ["fe", "mujoco"])
@pytest.mark.parametrize("env_id", [*GYM_IDS.values(), *SCALED_GYM_IDS.values()])
def test_sb3_check_env_passes_without_warnings(env_id, backend):
    env = gymnasium.make(env_id, backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def lockstep(adapter, reference, actions):
    """Step both with the same actions and compare every output."""
    obs, obs_r = adapter.reset(), reference.reset()
    # Kind 2 (tests/support.py): the batched plant against single plants, ~1e-12 apart (the
    # matrix product rounds differently), so PATHS on these order-one float64 signals;
    # rewards are float32 in both (DummyVecEnv's buffers): one float32 ulp apart at most.
    np.testing.assert_allclose(obs, obs_r, rtol=PATHS, atol=PATHS)
    assert adapter.reset_infos == reference.reset_infos
    ended = 0
    for a in actions:
        obs, rewards, dones, infos = adapter.step(a)
        obs_r, rewards_r, dones_r, infos_r = reference.step(a)
        np.testing.assert_allclose(obs, obs_r, rtol=PATHS, atol=PATHS)
        assert rewards.dtype == rewards_r.dtype == np.float32
        np.testing.assert_allclose(rewards, rewards_r, rtol=2e-7, atol=1e-12)
        np.testing.assert_array_equal(dones, dones_r)
        for info, info_r in zip(infos, infos_r, strict=True):
            assert info.keys() == info_r.keys()
            assert info["TimeLimit.truncated"] == info_r["TimeLimit.truncated"]
            for key in ("cost", "torque"):
                assert info[key] == pytest.approx(info_r[key], rel=1e-9, abs=1e-9)
            if "terminal_observation" in info:
                np.testing.assert_allclose(
                    info["terminal_observation"], info_r["terminal_observation"], 1e-9, 1e-9
                )
                # r is rounded to 6 digits by both: equal, or one rounding step apart.
                assert info["episode"]["r"] == pytest.approx(info_r["episode"]["r"], abs=1.1e-6)
                assert info["episode"]["l"] == info_r["episode"]["l"]
                assert info["episode"]["t"] >= 0.0
                ended += 1
    return ended


@pytest.mark.parametrize("backend", ["fe", "mujoco"])
@pytest.mark.parametrize("env_id", IDS)
def test_adapter_equals_make_vec_env_step_for_step(env_id, backend):
    """Seeds, observations, rewards, dones, infos (TimeLimit.truncated,
    terminal_observation, Monitor's episode) as SB3's own DummyVecEnv of
    Monitor-wrapped single envs of the backend, over several truncated episodes."""
    kwargs = {"backend": backend, "max_episode_steps": 7}
    adapter = make_sb3_vec_env(env_id, n_envs=5, seed=3, env_kwargs=kwargs)
    reference = make_vec_env(env_id, n_envs=5, seed=3, env_kwargs=kwargs)
    actions = np.random.default_rng(4).uniform(-1, 1, (30, 5, 1)).astype(np.float32)
    assert lockstep(adapter, reference, actions) == 5 * (30 // 7)


@pytest.mark.parametrize("backend", ["fe", "mujoco"])
def test_adapter_equals_make_vec_env_when_rows_terminate(backend):
    """Rows that diverge (terminated, TimeLimit.truncated False) beside rows
    that are truncated, both restarting at once."""
    kwargs = {"backend": backend, "max_episode_steps": 12, "params": DIVERGING}
    adapter = make_sb3_vec_env(GYM_IDS["slew"], n_envs=4, seed=0, env_kwargs=kwargs)
    reference = make_vec_env(GYM_IDS["slew"], n_envs=4, seed=0, env_kwargs=kwargs)
    actions = np.zeros((30, 4, 1), dtype=np.float32)
    actions[:, :2] = 1.0  # full torque: rows 0 and 1 diverge
    lockstep(adapter, reference, actions)
    adapter.reset()
    terminated = truncated = 0
    for a in actions:
        _, _, dones, infos = adapter.step(a)
        for info in (info for info, done in zip(infos, dones, strict=True) if done):
            truncated += info["TimeLimit.truncated"]
            terminated += not info["TimeLimit.truncated"]
    assert terminated > 0 and truncated > 0


def test_seeds_pass_through_to_the_sub_environments():
    """seed(s) then reset gives sub-environment i the episode of seed s + i
    (track draws its reference from the seed)."""
    adapter = make_sb3_vec_env(GYM_IDS["track"], n_envs=3)
    adapter.seed(10)
    obs = adapter.reset()
    for i in range(3):
        single, _ = gymnasium.make(GYM_IDS["track"], backend="fe").reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], single)
    again = adapter.reset()  # no seed now: the generators go on
    assert not np.array_equal(again[:, -1], obs[:, -1])


def test_adapter_reports_monitor_wrapping_and_evaluates_without_warnings():
    adapter = make_sb3_vec_env(GYM_IDS["slew"], n_envs=2, env_kwargs={"max_episode_steps": 5})
    assert adapter.env_is_wrapped(Monitor) == [True, True]
    assert adapter.env_is_wrapped(gymnasium.wrappers.TimeLimit) == [False, False]

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 1), dtype=np.float32), None

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        returns, lengths = evaluate_policy(
            Zero(), adapter, n_eval_episodes=4, return_episode_rewards=True
        )
    # Zero torque from rest at e = 0.1 rad: c = 10 every step, r = 0.75.
    assert lengths == [5, 5, 5, 5]
    assert returns == pytest.approx([3.75] * 4, abs=1e-6)


def test_adapter_rejects_other_vector_envs():
    sync = gymnasium.make_vec(GYM_IDS["slew"], num_envs=2, vectorization_mode="sync")
    with pytest.raises(ParameterError, match="FlexSatVectorEnv"):
        FlexSatVecEnv(sync)
    venv = gymnasium.make_vec(
        GYM_IDS["slew"], num_envs=2, vectorization_mode="vector_entry_point", backend="fe"
    )
    with pytest.raises(ParameterError, match="same_step"):
        FlexSatVecEnv(venv)


def test_ppo_learns_next_to_mjsat_without_a_crash():
    """The reported crash: an FE env made first, then PPO (whose optimizer
    imports torch._dynamo, and triton where it is installed), without
    MUJOCO_GL, in a fresh process: it must exit 0, not die of signal 11."""
    code = (
        "import gymnasium, mjsat\n"
        "from stable_baselines3 import PPO\n"
        "from mjsat.suite.sb3 import make_sb3_vec_env\n"
        "env = gymnasium.make('mjsat/FlexSat-Slew-v0', backend='fe')\n"
        "PPO('MlpPolicy', env, n_steps=64, batch_size=64, n_epochs=1, seed=0).learn(128)\n"
        "venv = make_sb3_vec_env('mjsat/FlexSat-SlewScaled-v0', n_envs=4, seed=0)\n"
        "PPO('MlpPolicy', venv, n_steps=32, batch_size=64, n_epochs=1, seed=0).learn(256)\n"
        "print('learned')\n"
    )
    result = run_headless(code, timeout=600)
    assert result.returncode == 0, (result.returncode, result.stderr[-2000:])
    assert result.stdout.strip().endswith("learned")


#: The stored costs of the trained policy (result_seed0.json, made on the machine that trained
#: it) against this machine's: the policy is a float32 torch MLP, and another CPU's kernels
#: round its 64-wide sums differently (float32's eps is 1.2e-7), which the closed loop carries
#: into the cost. Measured: 1.3e-8 relative on an AMD EPYC against the Intel Xeon's value.
FLOAT32_RTOL = 1e-6


def test_the_trained_policy_runs_as_a_controller_with_the_training_scripts_cost(monkeypatch):
    """examples/rl's PPO policy through ``mjsat run`` (mjsat.suite.gym_policy, scaled
    observations, actions held 10 periods) against the training script's own evaluation of
    it on the Gymnasium env, on this machine: the same episode by another path, so the cost
    agrees to rounding (kind 2; measured 3e-16 relative on FE). The training script's value
    also matches the stored one (result_seed0.json) to float32 rounding."""
    import json
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "examples" / "rl"
    if not (folder / "ppo_slew.zip").exists():
        pytest.skip("examples/rl is not beside the tests")
    monkeypatch.syspath_prepend(str(folder))
    import policy
    import train_ppo

    expected = json.loads((folder / "result_seed0.json").read_text())
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path])}
    for plant in ("fe", "mujoco"):
        here = train_ppo.evaluate(policy.POLICY, plant, k=expected["repeat"])["cost"]
        assert here == pytest.approx(expected[plant]["cost"], rel=FLOAT32_RTOL), plant
        result = subprocess.run(
            [sys.executable, "-m", "mjsat", "run", "--spec", str(folder / "ppo_controller.json"),
             "--plant", plant, "--json"],
            capture_output=True, text=True, timeout=600, env=env,
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        cost = json.loads(result.stdout)["cost"]
        assert cost == pytest.approx(here, rel=PATHS), plant


def test_the_trained_policys_leaderboard_row_is_recomputed(tmp_path):
    """The PPO policy's row of docs/leaderboard.md's quick table, recomputed through
    ``mjsat evaluate`` (the policy-as-controller path) on the same episodes: every column
    but the timings, which differ from run to run."""
    from pathlib import Path

    from mjsat.evaluate import leaderboard

    root = Path(__file__).resolve().parents[1]
    folder, page = root / "examples" / "rl", root / "docs" / "leaderboard.md"
    if not (folder / "ppo_slew.zip").exists() or not page.exists():
        pytest.skip("examples/rl and docs/leaderboard.md are not beside the tests")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path])}
    result = subprocess.run(
        [sys.executable, "-m", "mjsat", "leaderboard", "--track", "quick", "--out",
         str(tmp_path), "--extra", str(folder / "ppo_controller.json"), "--write",
         str(tmp_path / "page.md"), "--json"],
        capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    heading = "quick@1 on fe"

    def ppo(text):
        return [r for r in leaderboard.parse_table(text, heading) if "ppo" in r["controller"]]

    recomputed, shown = ppo((tmp_path / "page.md").read_text()), ppo(page.read_text())
    assert_same_table(recomputed, shown, drop=leaderboard.TIMING_COLUMNS)
