"""Many flexsat episodes on either plant as one Gymnasium vector environment.

```python
import gymnasium, mjsat
envs = gymnasium.make_vec("mjsat/FlexSat-Track-v0", num_envs=64,
                          vectorization_mode="vector_entry_point", backend="fe")
obs, info = envs.reset(seed=0)            # sub-environment i is seeded seed + i
obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
```

:class:`FlexSatVectorEnv` steps its ``num_envs`` episodes together as rows
of one batched plant: on the FE plant an :class:`~mjsat.plants.fe.FEPlant` of B rows (one
control period is one matrix product), on MuJoCo a
:class:`~mjsat.plants.mujoco.MujocoBatch` (one ``mujoco.rollout`` call per
control period, on ``threads`` threads).  The two backends differ in that
object only (reset rows, step rows with torques and disturbances, measure
rows); the task core here is shared.  It reproduces, row by row,
``num_envs`` single environments (:class:`~mjsat.suite.gym_env.FlexSatEnv`
of the same backend) in a ``SyncVectorEnv`` with the same seeds and
actions: observations, rewards, terminations, truncations, infos and
autoresets (FE to the rounding of the matrix product, ~1e-12; MuJoCo to the
rounding of the vectorized measurement, ~1e-16: the physics steps are the
same ``mj_step`` calls; tests/test_gym.py).  Each row owns a task object
and a generator seeded as the single environment's, and draws the same
numbers in the same order (reference, initial state, noise seeds; a
sensor-noise seed at the observation that first needs its stretch).

Autoreset (``autoreset_mode=``, a ``gymnasium.vector.AutoresetMode`` or its
value, declared in ``metadata["autoreset_mode"]``), each as ``SyncVectorEnv``
does it:

- ``next_step`` (the default): the step after a row terminates or truncates
  resets that row (its action is ignored; reward 0, not terminated, not
  truncated, no info);
- ``same_step``: the step that ends a row's episode resets it at once and
  returns the new episode's first observation; ``info["final_obs"]`` (an
  object array, None in the other rows) and ``info["final_info"]`` hold the
  last observation and info of the episode that ended;
- ``disabled``: no row is reset by ``step``; stepping a row whose episode
  has ended raises ``gymnasium.error.ResetNeeded`` until
  ``reset(options={"reset_mask": mask})`` resets it.

``reset(options={"reset_mask": mask})`` resets only the masked rows in every
mode.  Truncation after ``max_episode_steps`` steps (``make_vec`` passes the
registration's 3000).  Stepping before the first reset raises
``gymnasium.error.ResetNeeded``; actions must have shape (num_envs, 1) or
(num_envs,) (:func:`~mjsat.suite.gym_env.check_actions`, on both backends).

The ids' vector entry point is :func:`make_vector_env`, this class on
either backend (``mujoco`` the default, as for ``gymnasium.make``).  Speed
(``benchmarks/gym_vector.py``, 64 envs against ``SyncVectorEnv``; figures
in benchmarks/README.md): the FE rows amortize Python over one product, the
MuJoCo rows share one rollout call on several threads and one Python step.
A MuJoCo row diverging far enough for MuJoCo to reset it (its warnings)
is not reported as the single environment's SimulationError; rows end by
leaving the observation box long before.  Rendering
(``render_mode="rgb_array"``) gives one NumPy-drawn top view per row on
both backends (:mod:`mjsat.suite.render`; camera ``top`` only).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mjsat.errors import ParameterError, check_choice, check_integer
from mjsat.params import Params
from mjsat.scenarios import Scenario, sensed_columns
from mjsat.suite import tasks
from mjsat.suite.gym_env import (
    RENDER_POINTS,
    check_actions,
    check_flag,
    check_options,
    check_render,
    diverged,
    observation_bounds,
    spaces_for,
)
from mjsat.suite.render import check_size, top_view

#: The state arguments of ``reset_state`` (and the batches' reset_episodes).
_STATE = ("hub_angle", "hub_rate", "tip_deflection", "tip_rate")


def _check_steps(value: Any) -> int | None:
    """max_episode_steps: None (or -1, as gymnasium.make) for no limit."""
    if value is None or (isinstance(value, int) and value == -1):
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(f"max_episode_steps={value!r} must be an integer >= 1 or None")
    return int(value)


def check_autoreset_mode(value: Any) -> AutoresetMode:
    """``value`` as an AutoresetMode (given as one, as its value, e.g.
    ``"SameStep"``, or as its lower-case name, ``"same_step"``), or a
    ParameterError listing the modes."""
    if isinstance(value, AutoresetMode):
        return value
    modes = {mode.name.lower(): mode for mode in AutoresetMode}
    modes.update({mode.value: mode for mode in AutoresetMode})
    check_choice("autoreset_mode", value, list(modes))
    return modes[value]


def make_vector_env(
    num_envs: int = 1,
    backend: str = "mujoco",
    max_episode_steps: int | None = None,
    autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
    **kwargs: Any,
) -> VectorEnv:
    """The vector entry point of the mjsat ids (``gymnasium.make_vec``): a
    :class:`FlexSatVectorEnv` on ``backend`` (``mujoco`` or ``fe``).

    Args:
        num_envs: Number of sub-environments.
        backend: ``mujoco`` (default, as for ``gymnasium.make``) or ``fe``.
        max_episode_steps: Truncation length [steps]; None (or -1): never.
        autoreset_mode: ``next_step`` (default), ``same_step`` or ``disabled``.
        **kwargs: The other arguments of :class:`FlexSatVectorEnv` (task,
            params, render_mode, width, height, camera, scaled, threads).
    """
    return FlexSatVectorEnv(
        num_envs,
        backend=backend,
        max_episode_steps=max_episode_steps,
        autoreset_mode=autoreset_mode,
        **kwargs,
    )


def make_batch(backend: str, params: Params, num_envs: int, threads: int | None):
    """The batched plant of ``backend``: its rows are the episodes.  Both
    have ``params`` (a tuple, one per row, as simulated), ``reset_episodes``,
    ``step(torque, hub_torque, beam_load)``, ``measure`` and
    ``beam_points``; MuJoCo is imported only for ``mujoco``."""
    if backend == "fe":
        if threads is not None:
            raise ParameterError(f"threads={threads!r}: the FE backend steps on one thread")
        from mjsat.plants.fe import FEPlant

        return FEPlant(params, episodes=num_envs)
    from mjsat.plants.mujoco import MujocoBatch  # loads MuJoCo

    return MujocoBatch(params, num_envs, threads)


class FlexSatVectorEnv(VectorEnv):
    """``num_envs`` flexsat episodes of one task on a batched plant.

    Args:
        num_envs: Number of sub-environments (rows).
        task: One of ``tasks.TASKS``.
        backend: ``fe`` (default here; :func:`make_vector_env`'s is
            ``mujoco``) or ``mujoco``.
        params: Nominal :class:`Params` of the task (default the paper's).
        max_episode_steps: Steps after which a row is truncated; None (or
            -1) for never.
        autoreset_mode: ``next_step`` (default), ``same_step`` or
            ``disabled`` (module doc).
        scaled: Observations and rewards on the scaled scales
            (:mod:`mjsat.suite.gym_env`).
        render_mode: None or ``rgb_array``.
        width: Frame width [px].
        height: Frame height [px].
        camera: ``top``.
        threads: MuJoCo only: rollout threads (default one per core, at
            most ``num_envs``).
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 20,
    }

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "slew",
        params: Params | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "top",
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        scaled: bool = False,
        backend: str = "fe",
        threads: int | None = None,
    ) -> None:
        check_choice("backend", backend, tasks.PLANTS)
        check_render(render_mode, "fe", camera)  # both draw the NumPy top view
        self.scaled = check_flag("scaled", scaled)
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self.num_envs = check_integer("num_envs", num_envs)
        self.max_episode_steps = _check_steps(max_episode_steps)
        self.render_mode, self._size = render_mode, check_size(width, height)
        self._tasks = [tasks.make_task(task, math.inf, None, params) for _ in range(self.num_envs)]
        self.backend = backend
        plant_params = self.scenario.plant_params
        self._batch = make_batch(backend, plant_params, self.num_envs, threads)
        self.params = self._batch.params[0]  # as simulated (MuJoCo's time step resolved)
        self.single_observation_space, self.single_action_space = spaces_for(
            self.params, self.scaled
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {
            **self.metadata,
            "render_fps": 1.0 / self.params.control_dt,
            "autoreset_mode": self.autoreset_mode,
        }
        self._high = observation_bounds(self.params)
        self._max_torque = self._tasks[0].max_torque
        n = self.num_envs
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._reference = np.zeros(n)
        self._tip = np.zeros(n)  # unclipped tip angle of each row's state [rad]
        self._obs = np.zeros((n, len(tasks.OBSERVATIONS)))
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)  # next_step: reset at the next step
        self._ended = np.ones(n, dtype=bool)  # no episode under way: step needs a reset
        # Each row's process noise and sensor errors, by its step (_elapsed).
        self._noise_rows, self._sensor_rows = self._tasks[0].noise_rows(self.params, n)

    @property
    def scenario(self) -> Scenario:
        """The task's world (:class:`mjsat.scenarios.Scenario`): its plant's
        and its nominal parameters, its noise and sensors."""
        scenario = self._tasks[0].scenario
        assert scenario is not None  # make_task gives every task one
        return scenario

    # -- reset ----------------------------------------------------------
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Reset every row (or those of ``options["reset_mask"]``); ``seed``
        an int (row i gets seed + i), a list of per-row seeds, or None."""
        seeds = self._seeds(seed)
        options = dict(options or {})
        mask = self._reset_mask(options.pop("reset_mask", None))
        check_options(options)
        rows = np.flatnonzero(mask)
        self._reset_rows(rows, seeds)
        self._autoreset[rows] = False
        self._ended[rows] = False
        return self._output(self._obs), {}

    def _seeds(self, seed) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ParameterError(f"{len(seeds)} seeds given for num_envs={self.num_envs}")
        return seeds

    def _reset_mask(self, mask) -> np.ndarray:
        if mask is None:
            return np.ones(self.num_envs, dtype=bool)
        if not (
            isinstance(mask, np.ndarray)
            and mask.dtype == np.bool_
            and mask.shape == (self.num_envs,)
            and mask.any()
        ):
            raise ParameterError(
                f"reset_mask={mask!r} must be a bool array of shape "
                f"({self.num_envs},) with at least one True"
            )
        return mask

    def _reset_rows(self, rows: np.ndarray, seeds: list[int | None]) -> None:
        """Start a new episode in ``rows``, drawing as FlexSatEnv.reset does."""
        states = {name: np.zeros(rows.size) for name in _STATE}
        for j, i in enumerate(rows):
            task = self._tasks[i]
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
                task.set_random(self._rngs[i])
            start = task.start_episode(self._noise_rows, self._sensor_rows, int(i))
            self._reference[i] = task.reference
            for name, value in start.items():
                states[name][j] = value
        self._batch.reset_episodes(rows, **states)
        self._elapsed[rows] = 0
        obs = self._observe(self._batch.measure())
        self._tip[rows] = obs[rows, 0]
        self._sense(obs, rows)
        self._obs[rows] = obs[rows]

    # -- step -----------------------------------------------------------
    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = check_actions(actions, self.num_envs)
        self._check_started()
        stepping = ~self._autoreset
        everyone = bool(stepping.all())
        torque = self._torques(a, None if everyone else stepping)
        cost = tasks.stage_cost(self._tip - self._reference, torque)
        rewards = tasks.rewards_from_costs(cost)
        if not everyone:
            cost, rewards = np.where(stepping, cost, 0.0), np.where(stepping, rewards, 0.0)
        hub, load = self._noise(stepping)
        obs = self._observe(self._batch.step(torque, hub, load))
        self._tip = obs[:, 0].copy()  # the true tip angle: the reward's
        self._elapsed += stepping
        self._sense(obs, np.flatnonzero(stepping))
        terminated = stepping & diverged(obs, self._high)
        if terminated.any():
            obs[terminated] = np.clip(obs[terminated], -self._high, self._high)
        truncated = (
            np.zeros(self.num_envs, dtype=bool)
            if self.max_episode_steps is None
            else stepping & (self._elapsed >= self.max_episode_steps)
        )
        self._obs = obs
        if not everyone:
            self._reset_rows(np.flatnonzero(~stepping), [None] * self.num_envs)
        ended = terminated | truncated
        info = self._step_info(stepping, cost, torque, ended)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = ended
        else:
            self._ended |= ended
            if self.autoreset_mode == AutoresetMode.SAME_STEP and ended.any():
                self._reset_rows(np.flatnonzero(ended), [None] * self.num_envs)
                self._ended[ended] = False
        if self.scaled:  # rows that did not step keep reward 0, as in SyncVectorEnv
            rewards = np.where(stepping, tasks.scaled_rewards(cost), 0.0)
        return self._output(self._obs), rewards, terminated, truncated, info

    def _output(self, obs: np.ndarray) -> np.ndarray:
        """A copy of ``obs`` as returned: scaled for ``scaled``."""
        return tasks.scale_observation(obs) if self.scaled else obs.copy()

    def _check_started(self) -> None:
        """ResetNeeded if a row has no episode under way (never reset, or
        ended under ``autoreset_mode="disabled"``)."""
        if self._ended.any():
            rows = np.flatnonzero(self._ended)
            raise ResetNeeded(
                f"sub-environments {rows[:5].tolist()} need a reset before step "
                "(reset(), or reset(options={'reset_mask': mask}))"
            )

    def _step_info(
        self, stepping: np.ndarray, cost: np.ndarray, torque: np.ndarray, ended: np.ndarray
    ) -> dict:
        """The step's info as SyncVectorEnv batches the single envs' infos:
        ``cost`` and ``torque`` of the rows that stepped; with same-step
        autoreset, the rows that ended carry theirs (and their last
        observation) in ``final_info`` (``final_obs``) instead."""
        if self.autoreset_mode != AutoresetMode.SAME_STEP or not ended.any():
            if not stepping.any():
                return {}
            return {"cost": cost, "_cost": stepping, "torque": torque, "_torque": stepping.copy()}
        info: dict[str, Any] = {}
        for i in np.flatnonzero(ended):
            final = {"cost": float(cost[i]), "torque": float(torque[i])}
            info = self._add_info(
                info, {"final_obs": self._output(self._obs[i]), "final_info": final}, int(i)
            )
        live = stepping & ~ended
        if live.any():
            info["cost"], info["_cost"] = np.where(live, cost, 0.0), live
            info["torque"], info["_torque"] = np.where(live, torque, 0.0), live.copy()
        return info

    def _torques(self, a: np.ndarray, stepping: np.ndarray | None) -> np.ndarray:
        """Hub torques [N·m]: the (num_envs,) actions ``a`` clipped to
        [−1, 1] and scaled, as the task's ``before_step``; 0 in the rows not
        ``stepping`` (None: all step)."""
        if stepping is not None:
            a = np.where(stepping, a, 0.0)
        bad = ~np.isfinite(a)
        if bad.any():
            raise ParameterError(
                f"actions of sub-environments {np.flatnonzero(bad)[:5].tolist()} must be finite"
            )
        return np.clip(a, -1.0, 1.0) * self._max_torque

    def _noise(self, stepping: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """This step's (hub torque [N·m], beam load [N/m]) per row, 0 where
        not stepping; (None, None) without process noise."""
        if self._noise_rows is None:
            return None, None
        rows = np.flatnonzero(stepping)
        d = np.zeros((self.num_envs, 2))
        d[rows] = self._noise_rows.at(rows, self._elapsed[rows])
        return d[:, 0], d[:, 1]

    def _sense(self, obs: np.ndarray, rows: np.ndarray) -> None:
        """Add to ``obs``'s measured signals in ``rows`` the sensor errors of
        each row's step (its ``_elapsed``); nothing with exact sensors."""
        if self._sensor_rows is not None:
            errors = self._sensor_rows.at(rows, self._elapsed[rows])
            obs[rows] = sensed_columns(obs[rows], errors, tasks.OBSERVATIONS)

    def _observe(self, m) -> np.ndarray:
        """(num_envs, 7) observations from the batch's measurement ``m``."""
        return np.stack(
            [
                self._reference if name == "reference" else getattr(m, name)
                for name in tasks.OBSERVATIONS
            ],
            axis=1,
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the MuJoCo batch's rollout threads."""
        close = getattr(getattr(self, "_batch", None), "close", None)  # also half-built
        if close is not None:
            close()

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per row (FlexSatEnv.render's top view of the FE
        plant, drawn from this backend's beam), or None without
        ``render_mode``."""
        if self.render_mode is None:
            return None
        width, height = self._size
        points = self._batch.beam_points(RENDER_POINTS)
        hub = np.asarray(self._batch.measure().hub_angle)
        return tuple(
            top_view(p, self.params.L, width, height, reference=float(r), hub_angle=float(h))
            for p, r, h in zip(points, self._reference, hub, strict=True)
        )
