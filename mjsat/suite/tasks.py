"""The flexsat tasks without a simulator or dm_control: what every front end shares.

The task logic (reference, initial states, process and sensor noise, the
reward) talks to a physics only through the backend interface of
:mod:`mjsat.suite.backend`, so one :class:`Slew` (and its subclasses) runs in
the dm_control suite (:mod:`mjsat.suite.flexsat`, which adds dm_control's
``base.Task`` on top), in the Gymnasium environment on either plant
(:mod:`mjsat.suite.gym_env`) and, row by row, in the batched vector
environment (:mod:`mjsat.suite.gym_vector`).  This module imports NumPy and
mjsat's physics-free modules only: neither MuJoCo, nor dm_control, nor any
OpenGL library (so a Gymnasium FE environment loads none of them).  Each
task is built from its scenario (:data:`TASK_SCENARIOS`,
:mod:`mjsat.scenarios`) and carries it (``task.scenario``).

Tasks (all tagged ``benchmarking``; time limit 150 s = 3000 control steps of
0.05 s unless ``time_limit`` is given):

=================  =================================================  ============  =============
task               what                                               scenario      random
=================  =================================================  ============  =============
slew               tip angle from rest at 0 to 0.1 rad (the paper's)  nominal       nothing
slew_heavy         slew with ρ and J doubled (the uncertainty plant)  uncertainty   nothing
slew_noisy         slew under the study's process noise               noise         noise
slew_sensor_noise  slew seen through the study's noisy sensors        sensor_noise  sensor noise
stabilize          damp a random vibration, hold the tip at 0 rad     nominal       initial state
track              slew from rest to a random reference               nominal       reference
=================  =================================================  ============  =============

Conventions, the same in every task:

- Action: one number a in [−1, 1]; the hub torque is τ = a · ``MAX_TORQUE``
  (10 N·m), clipped outside [−1, 1].  Chosen from the peak torques the
  study's controllers ask for over full episodes of every task on both
  plants (``python -m mjsat.suite.policies --task TASK --controllers
  pd,lyapunov,deepc``, preset ``reproduce``, seed 0; its ``peak_torque``):
  Lyapunov ≤ 1.59 N·m, DeePC ≤ 3.69 N·m, PD ≤ 2.1 N·m, so none saturates
  (``saturated_steps`` 0); 10 N·m leaves a margin of about 3 without making
  uniform random actions needlessly violent.  (The ``as_written`` Lyapunov
  law diverges and then saturates at any bound.)
- Observations (an OrderedDict of float64 arrays of shape (1,)): the
  measurement's ``tip_angle``, ``hub_angle``, ``hub_rate``,
  ``tip_deflection``, ``root_curvature``, ``root_curvature_rate`` and the
  ``reference`` tip angle; SI units ([rad], [rad/s], [m], [1/m], [1/(m·s)]).
  In ``slew_sensor_noise`` the six measured signals carry the scenario's
  measurement errors (:class:`mjsat.scenarios.ScenarioSensors`); the
  reward, like the plant, stays the true one.
- Reward for the step from state s_k under torque τ_k, with e_k the tip
  angle error in s_k and c_k = Q e_k² + R τ_k² the paper's stage cost
  (Q = 1000, R = 0.25e-3, :mod:`mjsat.metrics`):

      r_k = 1 − c_k / C   (0 once c_k ≥ C),   C = Q · ERROR_MARGIN²,

  built with ``rewards.tolerance(√c_k, margin=√C, sigmoid="quadratic",
  value_at_margin=0)``.  So an episode of K steps that keeps c_k < C (tip
  angle error below ERROR_MARGIN) returns exactly K − J / C, J the paper's
  cost of that episode (``metrics.cost`` of its trajectory): a lower paper
  cost is a higher return.  Only steps with c_k ≥ C (far off the reference)
  are clipped at 0.
- Control timestep ``params.control_dt`` (0.05 s); discount 1.
- Randomness comes only from the task's ``random`` (a seed, a RandomState
  or a Generator); the MuJoCo and FE environments draw the same numbers.
- The ``reference`` observation is constant within an episode (so
  dm_control's "no constant observation" check does not apply to it).
- Rendering (``physics.render``) needs an OpenGL backend, chosen by
  dm_control from ``MUJOCO_GL`` (mjsat never sets it): without a display set
  ``MUJOCO_GL=egl`` (GPU or Mesa) or ``MUJOCO_GL=osmesa`` (software) before
  starting Python; a frame that cannot be rendered raises a
  :class:`~mjsat.errors.SimulationError` saying so.
"""

from __future__ import annotations

import collections
import math
import operator
from typing import Any

import numpy as np

from mjsat import metrics
from mjsat.errors import ParameterError, check_choice, check_number
from mjsat.params import Params
from mjsat.plants.base import Disturbance
from mjsat.scenarios import (
    STRETCH_DURATION,
    Scenario,
    ScenarioNoise,
    ScenarioSensors,
    Stretches,
    make_scenario,
    sensed_columns,
)

DOMAIN = "flexsat"
PLANTS = ("mujoco", "fe")

#: Episode length of every task [s]: one stretch of the scenario's episode
#: noise, so that a default episode draws its noise in one piece.
DEFAULT_TIME_LIMIT = STRETCH_DURATION
#: Torque at action ±1 [N·m] (how it was chosen: the module docstring).
MAX_TORQUE = 10.0
#: Tip-angle error at which the reward reaches 0 with zero torque [rad].
ERROR_MARGIN = 0.2
#: Stage cost at which the reward reaches 0, Q · ERROR_MARGIN² [-].
COST_MARGIN = metrics.COST_Q * ERROR_MARGIN**2

#: The paper's tracking step: the tip angle goes from 0 to this [rad].
SLEW_REFERENCE = 0.1
#: Stabilize: initial tip deflection and tip rate are uniform in ±these
#: ([m], [m/s]); the held angle is the initial hub angle, 0.
STABILIZE_TIP_DEFLECTION = 0.25
STABILIZE_TIP_RATE = 0.15
#: Track: |reference| is uniform in this range [rad], its sign is random.
TRACK_REFERENCE_RANGE = (0.05, 0.15)

#: The observations of the scaled Gymnasium ids (``scaled=True``,
#: ``mjsat.registration.SCALED_GYM_IDS``):
#: each signal divided by a typical magnitude of a slew (the PD law's peaks on
#: the paper's slew: |tip angle| 0.111 rad, |hub rate| 0.0068 rad/s,
#: |tip deflection| 0.075 m, |root curvature| 0.011 1/m and its rate
#: 0.0053 1/(m·s)), so that every input of a policy network is of order one.
#: In the order of OBSERVATIONS; units as theirs.
OBSERVATION_SCALE = (0.1, 0.1, 0.01, 0.1, 0.01, 0.01, 0.1)
#: The scaled reward of the scaled ids, from the stage cost c_k:
#: r = −REWARD_GAIN · h(√(c_k / COST_MARGIN)), h the Huber function
#: (h(x) = x² for x ≤ 1, 2x − 1 beyond).  Where the suite's reward r⁰ is not
#: clipped (c_k < COST_MARGIN) this is REWARD_GAIN · (r⁰ − 1) = −c_k / 10: 0
#: on the reference, −1 per step at the slew's start (e = 0.1 rad, no
#: torque); beyond, where r⁰ is a flat 0, it keeps falling (linearly in the
#: error), so that a policy far off the reference still learns which way to
#: go.  An episode of K steps with every c_k < COST_MARGIN has the suite's
#: return K + R / REWARD_GAIN, R its scaled return.
REWARD_GAIN = 4.0

#: The task names, as in ``SUITE``.
TASKS = ("slew", "slew_heavy", "slew_noisy", "slew_sensor_noise", "stabilize", "track")
#: The scenario (:data:`mjsat.spec.SCENARIOS`) each task's world is: its
#: plant, what a model-based controller is told, its noise and sensors.
TASK_SCENARIOS = {
    "slew": "nominal",
    "slew_heavy": "uncertainty",
    "slew_noisy": "noise",
    "slew_sensor_noise": "sensor_noise",
    "stabilize": "nominal",
    "track": "nominal",
}

OBSERVATIONS = (
    "tip_angle",
    "hub_angle",
    "hub_rate",
    "tip_deflection",
    "root_curvature",
    "root_curvature_rate",
    "reference",
)

#: The observations a measurement gives (all but the last, the reference),
#: read in one call.
_measured = operator.attrgetter(*OBSERVATIONS[:-1])


# -- the reward ---------------------------------------------------------------
def stage_cost(error, torque):
    """The paper's stage cost Q e² + R τ² for tip-angle error e [rad] and
    torque τ [N·m] (floats, or arrays elementwise)."""
    return metrics.COST_Q * error**2 + metrics.COST_R * torque**2


def scale_observation(observation: np.ndarray) -> np.ndarray:
    """An observation (or a batch, last axis OBSERVATIONS) divided by
    OBSERVATION_SCALE (the scaled ids' observation)."""
    return observation / np.asarray(OBSERVATION_SCALE)


def scaled_rewards(costs):
    """The scaled ids' reward of a stage cost or an array of them (float or
    array): −REWARD_GAIN · h(√(c / COST_MARGIN)), h the Huber function."""
    x = np.sqrt(np.asarray(costs, dtype=float) / COST_MARGIN)
    value = -REWARD_GAIN * np.where(x <= 1.0, x * x, 2.0 * x - 1.0)
    return float(value) if np.isscalar(costs) else value


def reward_from_cost(cost: float) -> float:
    """1 − cost / COST_MARGIN, clipped at 0 (dm_control's ``rewards.tolerance``)."""
    return float(rewards_from_costs(cost))


def rewards_from_costs(costs):
    """:func:`reward_from_cost` of a stage cost or an array of them, by the
    same arithmetic (the vector environment's rewards)."""
    # dm_control's rewards.tolerance(√c, bounds=(0, 0), margin=√C,
    # sigmoid="quadratic", value_at_margin=0), written out with its own
    # operations in its own order (so the values are its values, bit for bit;
    # tests/test_suite.py compares them) without importing dm_control.
    x = np.sqrt(costs)
    in_bounds = np.logical_and(0.0 <= x, x <= 0.0)
    d = np.where(x < 0.0, 0.0 - x, x - 0.0) / math.sqrt(COST_MARGIN)
    scaled = d * np.sqrt(1.0 - 0.0)
    value = np.where(in_bounds, 1.0, np.where(abs(scaled) < 1, 1 - scaled**2, 0.0))
    return float(value) if np.isscalar(costs) else value


# -- tasks --------------------------------------------------------------------
def _random_state(random: Any) -> np.random.RandomState:
    """A RandomState from a seed, None, a RandomState or a Generator (which
    then shares its bit generator)."""
    if isinstance(random, np.random.Generator):
        return np.random.RandomState(random.bit_generator)
    if isinstance(random, np.random.RandomState):
        return random
    if random is None or (isinstance(random, (int, np.integer)) and not isinstance(random, bool)):
        return np.random.RandomState(random)
    raise ParameterError(
        f"random={random!r} must be None, an integer seed, a numpy RandomState or a numpy Generator"
    )


def _action_value(action: Any) -> float:
    """The single action entry as a float in [−1, 1] (clipped), or a
    ParameterError for a wrong shape or a non-finite value."""
    action = getattr(action, "continuous_actions", action)
    value = np.asarray(action, dtype=float)
    if value.size != 1:
        raise ParameterError(
            f"action {action!r} must hold exactly one value (the normalized hub torque)"
        )
    a = float(value.reshape(-1)[0])
    if not math.isfinite(a):
        raise ParameterError(f"action {action!r} must be finite")
    return min(1.0, max(-1.0, a))


class Slew:
    """Turn the tip angle from rest at 0 to ``reference`` [rad] and hold it.

    Args:
        reference: Tip-angle reference [rad] (the paper's 0.1).
        noise: Optional process noise, a
            :class:`mjsat.scenarios.ScenarioNoise` (its ``rows`` hold a
            disturbance per control step); None for none.
        sensors: Optional measurement noise, a
            :class:`mjsat.scenarios.ScenarioSensors` (its ``rows`` hold the
            errors per control step); None for exact observations.
        max_torque: Torque at action ±1 [N·m].
        random: Seed, RandomState or Generator: the only source of randomness.
        scenario: The task's world (:func:`make_task` gives it; the
            environment factory gives a task built without one the nominal
            world of its plant, :func:`scenario_for`).
    """

    def __init__(
        self,
        reference: float = SLEW_REFERENCE,
        noise: ScenarioNoise | None = None,
        max_torque: float = MAX_TORQUE,
        random: Any = None,
        sensors: ScenarioSensors | None = None,
        scenario: Scenario | None = None,
    ) -> None:
        check_number("reference", reference)
        if check_number("max_torque", max_torque) <= 0:
            raise ParameterError(f"max_torque={max_torque!r} must be > 0 (N·m)")
        self._random = _random_state(random)
        self._base_reference = float(reference)
        self._reference = float(reference)
        self._max_torque = float(max_torque)
        self._noise = noise
        self._sensors = sensors
        #: The task's world: its plant's and its nominal parameters, its noise.
        self.scenario = scenario
        # The episode's noise (one row) and the steps it has taken.
        self._rows: tuple[Stretches | None, Stretches | None] = (None, None)
        self._step = 0
        self._last_cost: float | None = None
        self._torque = 0.0

    @property
    def nominal_params(self) -> Params | None:
        """What a model-based controller is told the plant is (the
        scenario's assumed parameters), or None without a scenario."""
        return None if self.scenario is None else self.scenario.assumed_params

    @property
    def random(self) -> np.random.RandomState:
        """The task's RandomState: the source of all its random numbers."""
        return self._random

    @property
    def reference(self) -> float:
        """The tip-angle reference of the current episode [rad]."""
        return self._reference

    def set_random(self, random: Any) -> None:
        """Draw every later random number from ``random`` (a seed, a
        RandomState or a Generator, whose bit generator is then shared)."""
        self._random = _random_state(random)

    @property
    def max_torque(self) -> float:
        """Torque at action ±1 [N·m]."""
        return self._max_torque

    # Hooks for the other tasks.
    def episode_reference(self) -> float:
        """The reference [rad] for a new episode."""
        return self._base_reference

    def initial_state(self) -> dict[str, float]:
        """Keyword arguments of ``reset_state`` for a new episode."""
        return {}

    def noise_rows(
        self, params: Params, count: int = 1
    ) -> tuple[Stretches | None, Stretches | None]:
        """(process noise, sensor errors) of ``count`` episodes of this task
        on a plant of ``params`` (None for what the task lacks): the rows
        :meth:`start_episode` restarts."""
        noise = None if self._noise is None else self._noise.rows(params, count)
        sensors = None if self._sensors is None else self._sensors.rows(params, count)
        return noise, sensors

    def start_episode(
        self, noise: Stretches | None, sensors: Stretches | None, row: int = 0
    ) -> dict[str, float]:
        """Start an episode, drawing from :attr:`random` in the one order
        every front end follows: the reference [rad] (then
        :attr:`reference`), the initial state (returned: ``reset_state``'s
        keyword arguments); ``row`` of the ``noise`` and ``sensors`` rows
        (:meth:`noise_rows`) restarts, to draw its seeds later, when its
        first step (process noise) or observation (sensors) needs them."""
        self._reference = self.episode_reference()
        state = self.initial_state()
        for rows in (noise, sensors):
            if rows is not None:
                rows.restart(row, self.random)
        return state

    def initialize_episode(self, physics) -> None:
        self._rows = self.noise_rows(physics.params)
        physics.reset_state(**self.start_episode(*self._rows))
        physics.show_reference(self._reference)
        self._step = 0
        self._last_cost = None
        self._torque = 0.0

    def before_step(self, action, physics) -> None:
        self._torque = _action_value(action) * self._max_torque
        error = physics.measurement().tip_angle - self._reference
        self._last_cost = stage_cost(error, self._torque)
        noise, disturbance = self._rows[0], None
        if noise is not None:
            hub_torque, beam_load = noise.value(0, self._step)
            disturbance = Disturbance(float(hub_torque), float(beam_load))
        self._step += 1
        physics.apply(self._torque, disturbance)

    @property
    def noisy(self) -> bool:
        """Whether process noise acts in this task."""
        return self._noise is not None

    @property
    def noise(self) -> ScenarioNoise | None:
        """The task's process noise, or None."""
        return self._noise

    @property
    def sensed(self) -> bool:
        """Whether the observations carry measurement noise."""
        return self._sensors is not None

    @property
    def sensor_noise(self) -> ScenarioSensors | None:
        """The task's measurement noise, or None."""
        return self._sensors

    @property
    def torque(self) -> float:
        """The torque [N·m] applied over the last step."""
        return self._torque

    @property
    def last_cost(self) -> float | None:
        """The stage cost c_k of the last step (None before the first)."""
        return self._last_cost

    def get_observation(self, physics) -> collections.OrderedDict:
        """OBSERVATIONS as fresh (1,) float64 arrays (the environment infers
        the observation spec from them, flat or not).

        With sensor noise the measured signals carry the errors of control
        step k = round(time / control_dt), so calling this again at the same
        time gives the same values (before the first episode: no errors).
        """
        m = physics.measurement()
        values = [*_measured(m), self._reference]
        sensors = self._rows[1]
        if sensors is not None:
            k = round(physics.time() / physics.params.control_dt)
            values = sensed_columns(np.array(values), sensors.value(0, k), OBSERVATIONS).tolist()
        return collections.OrderedDict(
            (name, np.array([value], dtype=np.float64))
            for name, value in zip(OBSERVATIONS, values, strict=True)
        )

    def get_reward(self, physics) -> float:
        """Reward of the last step: its state's error and its torque."""
        cost = self._last_cost
        if cost is None:  # before any step (reward visualization at reset)
            cost = stage_cost(physics.measurement().tip_angle - self._reference, 0.0)
        return reward_from_cost(cost)


class Stabilize(Slew):
    """Start from a random vibration (tip deflection and tip rate uniform in
    ±STABILIZE_TIP_DEFLECTION [m], ±STABILIZE_TIP_RATE [m/s], hub at rest at
    0) and bring the appendage to rest with the tip at the held angle 0.
    ``world``: Slew's ``noise``, ``sensors`` and ``scenario``."""

    def __init__(self, max_torque: float = MAX_TORQUE, random: Any = None, **world: Any) -> None:
        super().__init__(reference=0.0, max_torque=max_torque, random=random, **world)

    def initial_state(self) -> dict[str, float]:
        return {
            "tip_deflection": self.random.uniform(
                -STABILIZE_TIP_DEFLECTION, STABILIZE_TIP_DEFLECTION
            ),
            "tip_rate": self.random.uniform(-STABILIZE_TIP_RATE, STABILIZE_TIP_RATE),
        }


class Track(Slew):
    """Slew from rest to a reference drawn per episode: |r| uniform in
    TRACK_REFERENCE_RANGE [rad], random sign.  ``world``: Slew's ``noise``,
    ``sensors`` and ``scenario``."""

    def __init__(self, max_torque: float = MAX_TORQUE, random: Any = None, **world: Any) -> None:
        super().__init__(reference=SLEW_REFERENCE, max_torque=max_torque, random=random, **world)

    def episode_reference(self) -> float:
        low, high = TRACK_REFERENCE_RANGE
        magnitude = self.random.uniform(low, high)
        return float(magnitude if self.random.rand() < 0.5 else -magnitude)


# -- factories ----------------------------------------------------------------
def _check_time_limit(time_limit: Any) -> float:
    if not (
        isinstance(time_limit, (int, float))
        and not isinstance(time_limit, bool)
        and time_limit > 0
        and not math.isnan(time_limit)
    ):
        raise ParameterError(f"time_limit={time_limit!r} must be a number > 0 (seconds)")
    return float(time_limit)


#: The task classes :func:`make_task` builds by default.
KINDS: dict[str, type[Slew]] = {"slew": Slew, "stabilize": Stabilize, "track": Track}


def make_task(
    name: str,
    time_limit: float = DEFAULT_TIME_LIMIT,
    random: Any = None,
    params: Params | None = None,
    kinds: dict[str, type[Slew]] | None = None,
) -> Slew:
    """The task ``name`` (one of TASKS) without a physics, built from its
    scenario (:data:`TASK_SCENARIOS`) around the nominal ``params`` (default
    the paper's), which it carries as ``task.scenario``: the plant to run it
    on is ``task.scenario.plant_params``.

    ``kinds`` maps ``slew``, ``stabilize`` and ``track`` to the classes to
    build (default :data:`KINDS`, these; the dm_control suite passes its
    ``base.Task`` subclasses).
    """
    check_choice("task", name, TASKS)
    if params is not None and not isinstance(params, Params):
        raise ParameterError(f"params={params!r} must be an mjsat Params")
    limit = _check_time_limit(time_limit)
    scenario = make_scenario(TASK_SCENARIOS[name], params)
    kind = (KINDS if kinds is None else kinds)[name if name in KINDS else "slew"]
    return kind(
        random=random,
        noise=scenario.episode_noise(limit),
        sensors=scenario.episode_sensors(limit),
        scenario=scenario,
    )


def scenario_for(task: Slew, params: Params) -> Scenario:
    """The world of ``task`` on a plant of ``params``: its own scenario, or
    for a task built without one the nominal world around ``params`` with
    the task's own noise (process noise: ``noise``; sensor noise:
    ``sensor_noise``; else ``nominal``)."""
    if task.scenario is not None:
        return task.scenario
    name = "noise" if task.noisy else "sensor_noise" if task.sensed else "nominal"
    return make_scenario(name, params)
