"""Domain ``flexsat``: the flexible spacecraft as dm_control tasks.

Modelled on ``dm_control/suite/cartpole.py``: a :class:`Physics` with named
accessors built on the generated MuJoCo model (:mod:`mjsat.mjcf`), tasks
(:class:`Slew`, :class:`Stabilize`, :class:`Track`: the task core of
:mod:`mjsat.suite.tasks` as dm_control ``base.Task`` objects), factories
registered in ``SUITE``, each returning a ``control.Environment``.  The same tasks run on
the FE plant (:mod:`mjsat.suite.fe_env`) when ``environment_kwargs`` holds
``plant="fe"``: the task logic only talks to the physics through the small
backend interface of :mod:`mjsat.suite.backend`, which both physics classes
implement.  The same tasks are Gymnasium environments too
(:mod:`mjsat.suite.gym_env`).  The tasks, their scenarios and the
conventions every task shares (action, observations, reward, randomness,
rendering) are described in :mod:`mjsat.suite.tasks`.
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

import mujoco as mj
import numpy as np
from dm_env import specs

with warnings.catch_warnings():
    # Without MUJOCO_GL and without a display, dm_control's import probes GLFW,
    # which warns that DISPLAY is missing; the physics needs no renderer, and
    # render() below says what to set when a frame is asked for.
    warnings.filterwarnings("ignore", message=r".*DISPLAY")
    from dm_control import mujoco
    from dm_control.mujoco import wrapper
    from dm_control.rl import control
    from dm_control.suite import base
    from dm_control.utils import containers

from mjsat.errors import ParameterError, choice_error
from mjsat.params import Params
from mjsat.plants.base import check_torque
from mjsat.plants.mujoco import MujocoPlant
from mjsat.suite import tasks
from mjsat.suite.backend import gl_error
from mjsat.suite.fe_env import FEBackend
from mjsat.suite.mujoco_access import MujocoAccessors

# The task core's names, so that the domain module offers them as before.
from mjsat.suite.tasks import (  # noqa: F401  (re-exported)
    COST_MARGIN,
    DEFAULT_TIME_LIMIT,
    DOMAIN,
    ERROR_MARGIN,
    MAX_TORQUE,
    OBSERVATIONS,
    PLANTS,
    SLEW_REFERENCE,
    STABILIZE_TIP_DEFLECTION,
    STABILIZE_TIP_RATE,
    TASKS,
    TRACK_REFERENCE_RANGE,
    _check_time_limit,
    reward_from_cost,
    rewards_from_costs,
    stage_cost,
)

SUITE = containers.TaggedTasks()


# -- the physics --------------------------------------------------------------
class Physics(MujocoAccessors, mujoco.Physics):
    """The generated MuJoCo model with the flexsat accessors.

    Build it with :meth:`from_params`.  It runs on the ``MjData`` of a
    :class:`~mjsat.plants.mujoco.MujocoPlant` (shared, not copied), and takes
    from that plant its initial states (``MujocoPlant.reset``), its loads
    (how a torque and a :class:`Disturbance` are applied) and its measurement
    and beam points (:class:`~mjsat.suite.mujoco_access.MujocoAccessors`, which
    the Gymnasium environment's MuJoCo backend shares), so the suite and the
    plant agree by construction.  Stepping is dm_control's (``mj_step``
    with the model's ``timestep``, the plant's resolved ``mujoco_timestep``,
    and ``control_dt / timestep`` sub-steps per action).
    """

    @classmethod
    def from_params(cls, params: Params | None = None) -> Physics:
        """The physics of the model :func:`mjsat.mjcf.build_model` makes."""
        return cls._on(MujocoPlant(params or Params()))

    @classmethod
    def _on(cls, plant: MujocoPlant) -> Physics:
        """The physics running on ``plant``'s MjData."""
        physics = cls(wrapper.MjData(plant.data))
        physics._plant = plant
        return physics

    def copy(self, share_model: bool = False) -> Physics:
        """An independent physics in the same state: its own MjData and
        MujocoPlant, on the same MjModel with ``share_model`` (as
        dm_control's ``Physics.copy``), else on a model built afresh."""
        if share_model:
            plant = copy.copy(self.plant)
            plant.data = mj.MjData(self.plant.model)
        else:
            plant = MujocoPlant(self.params)
        mj.mj_copyData(plant.data, plant.model, self.plant.data)
        return type(self)._on(plant)

    def render(self, *args, **kwargs) -> np.ndarray:
        """dm_control's ``Physics.render``; a SimulationError naming
        MUJOCO_GL when no OpenGL backend works here."""
        try:
            return super().render(*args, **kwargs)
        except (ParameterError, ValueError):
            raise  # bad camera or size: the caller's, not the machine's
        except Exception as error:
            raise gl_error(error) from error


class FEPhysics(FEBackend, control.Physics):
    """The FE plant (:class:`~mjsat.suite.fe_env.FEBackend`) as dm_control's
    ``control.Physics``: ``control.Environment(FEPhysics(params), task)`` is
    a ``dm_env.Environment`` with the specs of the MuJoCo-backed one."""

    def set_control(self, control_input) -> None:
        """Set the hub torque [N·m] (as MuJoCo's ``ctrl`` of ``hub_torque``)."""
        self._torque = check_torque(np.asarray(control_input, dtype=float).reshape(-1)[0])

    def control(self) -> np.ndarray:
        """The held hub torque [N·m] as a (1,) array."""
        return np.array([self._torque])


# -- tasks --------------------------------------------------------------------
class Slew(tasks.Slew, base.Task):
    """:class:`mjsat.suite.tasks.Slew` as a dm_control ``base.Task``."""

    def __init__(self, *args, **kwargs) -> None:
        tasks.Slew.__init__(self, *args, **kwargs)
        self._visualize_reward = False

    def initialize_episode(self, physics) -> None:
        tasks.Slew.initialize_episode(self, physics)
        base.Task.initialize_episode(self, physics)

    def action_spec(self, physics) -> specs.BoundedArray:
        """One normalized hub torque in [−1, 1] (× ``max_torque`` N·m)."""
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0, name="torque")


class Stabilize(tasks.Stabilize, Slew):
    """:class:`mjsat.suite.tasks.Stabilize` as a dm_control ``base.Task``."""


class Track(tasks.Track, Slew):
    """:class:`mjsat.suite.tasks.Track` as a dm_control ``base.Task``."""


#: The suite's task classes, for :func:`mjsat.suite.tasks.make_task`.
KINDS: dict[str, type[tasks.Slew]] = {"slew": Slew, "stabilize": Stabilize, "track": Track}


# -- factories ----------------------------------------------------------------
def make_physics(plant: str, params: Params):
    """The physics of ``plant`` (``mujoco`` or ``fe``) for ``params``."""
    if plant == "mujoco":
        return Physics.from_params(params)
    if plant == "fe":
        return FEPhysics(params)
    raise choice_error("plant", plant, PLANTS)


def make_environment(
    task: Slew,
    params: Params | None,
    time_limit: float,
    environment_kwargs: dict | None,
) -> control.Environment:
    """A ``control.Environment`` of ``task`` on the plant named by
    ``environment_kwargs["plant"]`` (default ``mujoco``) with ``params``; the
    other keys go to ``control.Environment`` (e.g. ``flat_observation``).
    A task built without a scenario gets the nominal world of ``params``
    (:func:`mjsat.suite.tasks.scenario_for`)."""
    kwargs = dict(environment_kwargs or {})
    plant = kwargs.pop("plant", "mujoco")
    params = params or Params()
    if not isinstance(params, Params):
        raise ParameterError(f"params={params!r} must be an mjsat Params")
    task.scenario = tasks.scenario_for(task, params)
    kwargs.setdefault("control_timestep", params.control_dt)
    physics = make_physics(plant, params)
    return control.Environment(physics, task, time_limit=_check_time_limit(time_limit), **kwargs)


def make_task(
    name: str,
    time_limit: float = DEFAULT_TIME_LIMIT,
    random: Any = None,
    params: Params | None = None,
) -> Slew:
    """:func:`mjsat.suite.tasks.make_task` with the suite's task classes."""
    task = tasks.make_task(name, time_limit, random, params, KINDS)
    assert isinstance(task, Slew)
    return task


def _environment(name, time_limit, random, params, environment_kwargs):
    task = make_task(name, time_limit, random, params)
    assert task.scenario is not None
    return make_environment(task, task.scenario.plant_params, time_limit, environment_kwargs)


@SUITE.add("benchmarking")
def slew(time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None):
    """The paper's task: tip angle from rest at 0 to 0.1 rad (deterministic)."""
    return _environment("slew", time_limit, random, params, environment_kwargs)


@SUITE.add("benchmarking")
def slew_heavy(time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None):
    """``slew`` with the appendage density ρ and the hub inertia J doubled
    (the plant of the paper's uncertainty scenario)."""
    return _environment("slew_heavy", time_limit, random, params, environment_kwargs)


@SUITE.add("benchmarking")
def slew_noisy(time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None):
    """``slew`` under the ``noise`` scenario's process noise (one random
    realization per episode, from ``random``)."""
    return _environment("slew_noisy", time_limit, random, params, environment_kwargs)


@SUITE.add("benchmarking")
def slew_sensor_noise(
    time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None
):
    """``slew`` observed through the ``sensor_noise`` scenario's noisy
    sensors (one random realization per episode, from ``random``); the
    reward is the true one."""
    return _environment("slew_sensor_noise", time_limit, random, params, environment_kwargs)


@SUITE.add("benchmarking")
def stabilize(time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None):
    """Damp a random initial vibration and hold the tip at angle 0."""
    return _environment("stabilize", time_limit, random, params, environment_kwargs)


@SUITE.add("benchmarking")
def track(time_limit=DEFAULT_TIME_LIMIT, random=None, params=None, environment_kwargs=None):
    """Slew to a random reference per episode (|r| in 0.05–0.15 rad)."""
    return _environment("track", time_limit, random, params, environment_kwargs)
