"""The flexsat tasks as native Gymnasium environments, on either plant.

```python
import gymnasium, mjsat
env = gymnasium.make("mjsat/FlexSat-Slew-v0")                 # MuJoCo
env = gymnasium.make("mjsat/FlexSat-Slew-v0", backend="fe")   # FE
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
```

:class:`FlexSatEnv` drives the task core (:mod:`mjsat.suite.tasks`) on
the plant's backend (:mod:`mjsat.suite.fe_env`, :mod:`mjsat.suite.mujoco_env`)
call for call as the dm_control suite's environment does
(:mod:`mjsat.suite.flexsat`), so dynamics, actions and rewards are the
suite's, bit for bit, without importing dm_control, and without any OpenGL
library unless a MuJoCo frame is rendered:

- Action: Box [−1, 1] of shape (1,), float32 (as Gymnasium's MuJoCo
  environments); float64 actions are accepted as well; hub torque
  a · 10 N·m, clipped outside [−1, 1].  Any other shape is a
  ParameterError (the message of :func:`check_actions`, as the vector env's).
- Stepping before the first ``reset`` raises ``gymnasium.error.ResetNeeded``.
- Observation: Box of shape (7,), float64, the suite's observations in the
  order of ``tasks.OBSERVATIONS`` (tip_angle, hub_angle, hub_rate,
  tip_deflection, root_curvature, root_curvature_rate, reference), bounded
  by :func:`observation_bounds`.
- Reward: the suite's, 1 − c_k / 40 clipped at 0 (c_k the paper's stage
  cost); ``info`` holds ``cost`` (c_k) and ``torque`` [N·m] of the step.
- ``scaled=True`` (the ids ``mjsat/FlexSat-SlewScaled-v0`` and
  ``-TrackScaled-v0``, made for learning): the same episodes, observed and
  rewarded on scales of order one: the observation divided by
  ``tasks.OBSERVATION_SCALE`` (its box likewise) and the reward
  ``tasks.scaled_rewards`` of c_k: −c_k / 10 = 4 (r − 1) where the suite's r
  is not clipped, falling on linearly in the error beyond (a full episode
  that stays within the clip has the suite's return 3000 + R / 4, R the
  scaled return).  Termination, truncation, ``info`` and the dynamics are
  those of ``-v0``.
- Episodes: truncated after 3000 steps (150 s) by the registration's
  ``max_episode_steps`` (Gymnasium's TimeLimit); terminated when the run
  diverges, i.e. when an observation leaves the observation box (the limits
  below).  The terminal observation of a diverged run is clipped into the
  box.  Within the limits an episode is the suite's episode, and so is its
  return.
- Seeding: ``reset(seed=...)`` seeds ``self.np_random``; the task draws its
  random numbers (initial vibration, reference, noise seeds) from that
  generator's bit generator, so a seed fixes the episode, and episodes
  after a seeded reset continue its stream.
- Rendering (``render_mode="rgb_array"``): the MuJoCo plant renders its
  camera (``top`` or ``oblique``) through dm_control, offscreen: set
  MUJOCO_GL=egl or osmesa (mjsat never sets it; without a working backend
  the error says so); the FE
  plant has no MuJoCo model, and draws the same ``top`` view in NumPy
  (:mod:`mjsat.suite.render`), which needs no OpenGL.

Observation limits (every one finite; beyond any of them the run has
diverged and the episode terminates):

====================  =======================  ==========================================
observation           bound                    why
====================  =======================  ==========================================
tip_angle, hub_angle  ±ANGLE_LIMIT (1e3 rad)   the divergence criterion of mjsat's
                                               closed-loop runs
hub_rate              ±RATE_LIMIT (1e4 rad/s)  the MuJoCo plant's divergence criterion
                                               on every joint velocity
tip_deflection        ±L/2 [m]                 far outside the small-deflection beam
                                               theory both plants rest on
root_curvature        ±1/l [1/m]               a bend of 1 rad over one element (or one
                                               link's hinge), l = L / segments
root_curvature_rate   ±RATE_LIMIT/l            that element bending at RATE_LIMIT
                      [1/(m·s)]
reference             ±0.15 rad                the largest reference of any task, so
                                               every task has the same space
====================  =======================  ==========================================
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from mjsat.errors import ParameterError, check_choice
from mjsat.params import Params
from mjsat.scenarios import Scenario
from mjsat.suite import tasks
from mjsat.suite.fe_env import FEBackend
from mjsat.suite.render import check_size, top_view

#: Tip- and hub-angle limit [rad] (closed-loop runs call this diverged).
ANGLE_LIMIT = 1e3
#: Hub-rate limit [rad/s]: the MuJoCo plant's joint-velocity criterion,
#: ``mjsat.plants.mujoco.VELOCITY_LIMIT`` (not imported: that module loads
#: MuJoCo, which an FE environment does not need; tests/test_gym.py checks).
RATE_LIMIT = 1e4
#: Tip-deflection limit as a fraction of L [-].
DEFLECTION_FRACTION = 0.5
#: Bend of one element at the root-curvature limit [rad].
ELEMENT_BEND = 1.0
#: Reference limit [rad]: the largest |reference| of any task.
REFERENCE_LIMIT = max(tasks.SLEW_REFERENCE, tasks.TRACK_REFERENCE_RANGE[1])
#: Cameras by backend (the FE plant draws the top view only).
CAMERAS = {"mujoco": ("top", "oblique"), "fe": ("top",)}
#: Beam points drawn in an FE frame.
RENDER_POINTS = 41
#: dtype of the action space (observations stay float64).
ACTION_DTYPE = np.float32


def observation_bounds(params: Params) -> np.ndarray:
    """The (7,) upper bounds of the observations (the lower are their
    negatives) for a plant with ``params``, in the order of OBSERVATIONS."""
    element = params.element_length
    high = {
        "tip_angle": ANGLE_LIMIT,
        "hub_angle": ANGLE_LIMIT,
        "hub_rate": RATE_LIMIT,
        "tip_deflection": DEFLECTION_FRACTION * params.L,
        "root_curvature": ELEMENT_BEND / element,
        "root_curvature_rate": RATE_LIMIT / element,
        "reference": REFERENCE_LIMIT,
    }
    return np.array([high[name] for name in tasks.OBSERVATIONS], dtype=np.float64)


def spaces_for(params: Params, scaled: bool = False) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one environment (``scaled``:
    the scaled observation's box)."""
    high = observation_bounds(params)
    if scaled:
        high = tasks.scale_observation(high)
    return (
        spaces.Box(-high, high, dtype=np.float64),
        spaces.Box(-1.0, 1.0, shape=(1,), dtype=ACTION_DTYPE),
    )


def check_actions(actions: Any, num_envs: int | None = None) -> np.ndarray:
    """``actions`` as a float64 array of shape (num_envs,), or (1,) for one
    environment (``num_envs`` None); a ParameterError with one message on
    every backend for any other shape than (num_envs, 1) or (num_envs,)
    (for one environment: (1,) or a scalar)."""
    a = np.asarray(getattr(actions, "continuous_actions", actions), dtype=float)
    n = 1 if num_envs is None else num_envs
    allowed = [(), (1,)] if num_envs is None else [(n, 1), (n,)]
    if a.shape not in allowed:
        want = "(1,)" if num_envs is None else f"({n}, 1)"
        raise ParameterError(
            f"actions of shape {a.shape} must have shape {want}: one normalized hub torque "
            f"per {'environment' if num_envs is None else 'sub-environment'}"
        )
    return a.reshape(n)


def diverged(observation: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Whether an observation (or each row of a batch) lies outside ±high
    (NaN counts as outside)."""
    return ~np.all(np.abs(observation) <= high, axis=-1)


def check_options(options: dict | None) -> None:
    """Reset takes no options; a ParameterError names any given."""
    if options:
        raise ParameterError(
            f"reset options {sorted(options)!r} are not supported "
            "(the flexsat environments take none)"
        )


def check_flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool, else a ParameterError naming it."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}={value!r} must be True or False")
    return bool(value)


def check_render(render_mode: str | None, backend: str, camera: str) -> None:
    """A ParameterError for an unknown render mode or camera."""
    if render_mode is not None:
        check_choice("render_mode", render_mode, FlexSatEnv.metadata["render_modes"])
    check_choice(f"camera for backend {backend!r}", camera, CAMERAS[backend])


def make_backend(backend: str, params: Params):
    """The physics of ``backend`` (``fe`` or ``mujoco``) behind the flexsat
    backend interface; MuJoCo is imported only for ``mujoco``."""
    if backend == "fe":
        return FEBackend(params)
    from mjsat.suite.mujoco_env import MujocoBackend  # loads MuJoCo (no OpenGL)

    return MujocoBackend(params)


class FlexSatEnv(gymnasium.Env):
    """One flexsat task as a Gymnasium environment (module doc: spaces,
    reward, termination, seeding, rendering).

    Args:
        task: One of ``tasks.TASKS``.
        backend: ``mujoco`` (default) or ``fe``.
        params: Nominal :class:`Params` of the task (default the paper's).
        render_mode: None or ``rgb_array``.
        width: Frame width [px].
        height: Frame height [px].
        camera: ``top`` or (MuJoCo only) ``oblique``.
        scaled: Observations and rewards on the learning scales (module doc).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str = "slew",
        backend: str = "mujoco",
        params: Params | None = None,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "top",
        scaled: bool = False,
    ) -> None:
        check_choice("task", task, tasks.TASKS)
        self.scaled = check_flag("scaled", scaled)
        check_choice("backend", backend, tasks.PLANTS)
        check_render(render_mode, backend, camera)
        self._size = check_size(width, height)
        self.task_name, self.backend, self.render_mode, self._camera = (
            task,
            backend,
            render_mode,
            camera,
        )
        self.task = tasks.make_task(task, math.inf, None, params)
        self.physics = make_backend(backend, self.scenario.plant_params)
        self.params = self.physics.params
        self.observation_space, self.action_space = spaces_for(self.params, self.scaled)
        self._high = observation_bounds(self.params)
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.params.control_dt}
        self._bound_random: np.random.Generator | None = None
        self._needs_reset = True

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        check_options(options)
        if self._bound_random is not self.np_random:
            self.task.set_random(self.np_random)
            self._bound_random = self.np_random
        # control.Environment.reset: the physics' reset context around the task's.
        self.physics.reset()
        self.task.initialize_episode(self.physics)
        self.physics.after_reset()
        self._needs_reset = False
        return self._scaled(self._observation()), {}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._needs_reset:
            raise ResetNeeded("FlexSatEnv.step called before reset")
        check_actions(action)
        # control.Environment.step: the task, one control period, the task.
        self.task.before_step(action, self.physics)
        self.physics.step()
        reward = self.task.get_reward(self.physics)
        obs = self._observation()
        terminated = bool(diverged(obs, self._high))
        if terminated:
            obs = np.clip(obs, -self._high, self._high)
        if self.scaled:
            obs = tasks.scale_observation(obs)
            reward = tasks.scaled_rewards(self.task.last_cost)
        return (
            obs,
            float(reward),
            terminated,
            False,
            {"cost": float(self.task.last_cost or 0.0), "torque": float(self.task.torque)},
        )

    @property
    def scenario(self) -> Scenario:
        """The task's world (:class:`mjsat.scenarios.Scenario`): its plant's
        and its nominal parameters, its noise and sensors."""
        scenario = self.task.scenario
        assert scenario is not None  # make_task gives every task one
        return scenario

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3) of the current state, or None
        without ``render_mode``."""
        if self.render_mode is None:
            return None
        width, height = self._size
        if self.backend == "mujoco":
            return self.physics.render(height, width, self._camera)
        return top_view(
            self.physics.beam_points(RENDER_POINTS),
            self.params.L,
            width,
            height,
            reference=self.task.reference,
            hub_angle=self.physics.hub_angle(),
        )

    def _scaled(self, obs: np.ndarray) -> np.ndarray:
        return tasks.scale_observation(obs) if self.scaled else obs

    def _observation(self) -> np.ndarray:
        observation = self.task.get_observation(self.physics)
        return np.array([observation[name][0] for name in tasks.OBSERVATIONS], dtype=np.float64)
