"""Stable-Baselines3 on the batched vector environment, without glue code.

```python
import mjsat
from stable_baselines3 import PPO
from mjsat.suite.sb3 import make_sb3_vec_env

env = make_sb3_vec_env("mjsat/FlexSat-SlewScaled-v0", n_envs=64, seed=0)
PPO("MlpPolicy", env).learn(100_000)
```

:class:`FlexSatVecEnv` is an SB3 ``VecEnv`` over a
:class:`~mjsat.suite.gym_vector.FlexSatVectorEnv` run with same-step
autoreset, and gives what SB3's ``make_vec_env(id, n_envs, seed=...,
env_kwargs={"backend": ..., ...})`` gives (``DummyVecEnv`` of ``Monitor``-
wrapped single environments), step for step, on either backend (``fe``
unless ``env_kwargs`` names ``mujoco``; tests/test_rl.py):

- observations as a float64 (num_envs, 7) array, rewards as float32 (as
  ``DummyVecEnv``'s buffers), ``dones`` = terminated or truncated;
- ``infos``: a list of one dict per sub-environment, each with the step's
  ``cost`` and ``torque``, ``TimeLimit.truncated`` (truncated and not
  terminated), and, where an episode ended, ``terminal_observation`` (its
  last observation; the returned one is the next episode's first) and the
  Monitor's ``episode`` statistics (``r`` the return rounded to 6 digits,
  ``l`` the length, ``t`` the wall time [s] since the adapter was made);
- seeds: ``seed(s)`` (or ``make_sb3_vec_env(..., seed=s)``) seeds
  sub-environment i with s + i at the next ``reset``, as SB3 does;
- ``env_is_wrapped(Monitor)`` is True (the adapter adds what Monitor adds), so
  ``evaluate_policy`` reads the ``episode`` statistics.

Needs the ``rl`` extra (``pip install mjsat[rl]``: stable-baselines3 and torch).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode

# The rl extra's; mypy in the base environment does not have them.
from stable_baselines3.common.monitor import Monitor  # type: ignore[import-not-found,unused-ignore]
from stable_baselines3.common.vec_env import VecEnv  # type: ignore[import-not-found,unused-ignore]

from mjsat.errors import ParameterError
from mjsat.suite.gym_vector import FlexSatVectorEnv


def make_sb3_vec_env(
    env_id: str, n_envs: int = 1, seed: int | None = None, env_kwargs: dict | None = None
) -> FlexSatVecEnv:
    """The adapter over ``gymnasium.make_vec(env_id, n_envs,
    vectorization_mode="vector_entry_point", backend="fe", **env_kwargs)``
    with same-step autoreset (``env_kwargs={"backend": "mujoco"}`` for
    MuJoCo); arguments as SB3's ``make_vec_env``."""
    kwargs = {"backend": "fe", **(env_kwargs or {})}
    venv = gymnasium.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **kwargs,
    )
    env = FlexSatVecEnv(venv)  # type: ignore[arg-type]  # checked in __init__
    if seed is not None:
        env.seed(seed)
    return env


class FlexSatVecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a FlexSatVectorEnv (module doc).

    Args:
        venv: A :class:`FlexSatVectorEnv` with ``autoreset_mode="same_step"``.
    """

    def __init__(self, venv: FlexSatVectorEnv) -> None:
        if not isinstance(venv, FlexSatVectorEnv):
            raise ParameterError(
                f"venv={venv!r} must be a FlexSatVectorEnv (the batched vector env)"
            )
        if venv.metadata["autoreset_mode"] != AutoresetMode.SAME_STEP:
            raise ParameterError(
                f"venv's autoreset_mode={venv.metadata['autoreset_mode'].value!r} must be "
                "'same_step' (SB3 resets an ended episode in the step that ends it)"
            )
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        n = venv.num_envs
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(n)  # float64, summed step by step as Monitor sums them
        self._lengths = np.zeros(n, dtype=np.int64)
        self._t_start = time.time()

    # -- the VecEnv protocol ---------------------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every sub-environment with the seeds and options set for
        this reset (``seed``, ``set_options``); returns (num_envs, 7)."""
        options = self._options[0] if all(o == self._options[0] for o in self._options) else None
        if options is None:
            raise ParameterError("per-sub-environment reset options are not supported")
        obs, _ = self.venv.reset(seed=list(self._seeds), options=options or None)
        self.reset_infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Hold ``actions`` ((num_envs, 1) or (num_envs,)) for step_wait."""
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """Step every sub-environment: (obs, rewards, dones, infos)."""
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos = self._infos(info, terminated, truncated)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["episode"] = {
                "r": round(float(self._returns[i]), 6),
                "l": int(self._lengths[i]),
                "t": round(time.time() - self._t_start, 6),
            }
            self.reset_infos[i] = {}
        self._returns[dones] = 0.0
        self._lengths[dones] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def _infos(self, info: dict, terminated: np.ndarray, truncated: np.ndarray) -> list[dict]:
        """One info dict per row: the step's cost and torque (from
        ``final_info`` where the row's episode ended), TimeLimit.truncated."""
        final = info.get("final_info", {})
        n = self.num_envs
        cost, torque = _merged(info, final, "cost", n), _merged(info, final, "torque", n)
        limit = (truncated & ~terminated).tolist()
        return [
            {"cost": c, "torque": t, "TimeLimit.truncated": late}
            for c, t, late in zip(cost, torque, limit, strict=True)
        ]

    def close(self) -> None:
        """Close the vector environment."""
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per sub-environment (with ``render_mode="rgb_array"``)."""
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The vector env's attribute, once per index (the rows share it)."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector env (shared by every row)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: Any = None, **method_kwargs
    ) -> list[Any]:
        """Call a method of the vector env once and give its result per index."""
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: Any = None) -> list:
        """True for SB3's Monitor (whose statistics the adapter adds)."""
        wrapped = issubclass(Monitor, wrapper_class) and wrapper_class is not gymnasium.Wrapper
        return [wrapped for _ in self._get_indices(indices)]


def _merged(info: dict, final: dict, key: str, n: int) -> list[float]:
    """Per-row floats of ``key`` (n rows): the step info's where it has the
    row, the ended episode's (``final_info``) elsewhere."""
    values = np.zeros(n)
    if key in info:
        values = np.where(info["_" + key], info[key], values)
    if key in final:
        values = np.where(final["_" + key], final[key], values)
    return values.tolist()
