"""A Gymnasium policy as an mjsat Controller (the inverse of
:class:`mjsat.suite.policies.ControllerPolicy`).

A policy maps the Gymnasium environment's observation vector to its action
(:mod:`mjsat.suite.gym_env`): a callable ``policy(observation) -> action``
or an object with ``predict(observation, deterministic=True) -> (action,
state)`` such as a trained Stable-Baselines3 model.  :class:`PolicyController`
builds the observation from the :class:`~mjsat.plants.base.Measurement` and
the reference in the order of ``flexsat.OBSERVATIONS`` (float64), and turns
the action into the hub torque as the environment does: the single value
clipped to [−1, 1], times ``max_torque`` [N·m].  So a policy trained on
``mjsat/FlexSat-*`` runs through ``mjsat run`` and ``mjsat sweep``
(``--controller mjsat.suite.gym_policy:factory`` with
``config.policy = "package.module:attribute"``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from mjsat.control.base import Controller
from mjsat.control.protocol import Context, controller_factory
from mjsat.errors import ParameterError
from mjsat.plants.base import Measurement
from mjsat.suite.tasks import MAX_TORQUE, OBSERVATIONS, _action_value, scale_observation


def observation_of(measurement: Measurement, reference: float) -> np.ndarray:
    """The Gymnasium observation (7,) float64 of ``measurement`` and the
    reference [rad], in the order of ``flexsat.OBSERVATIONS``."""
    values = {"reference": reference}
    return np.array(
        [values[n] if n in values else getattr(measurement, n) for n in OBSERVATIONS],
        dtype=np.float64,
    )


class PolicyController(Controller):
    """A Gymnasium policy (observation → action) as a Controller.

    Args:
        policy: ``policy(observation) -> action``, or an object with
            ``predict(observation, deterministic=True)`` (SB3).
        max_torque: The torque at action ±1 [N·m] (the environment's).
        reset: Called at every :meth:`reset`, if given (a recurrent policy's
            state).
        scaled: Give the policy the observation scaled as the ``*Scaled-v0``
            environments do (:func:`mjsat.suite.tasks.scale_observation`).
        hold: Ask the policy every ``hold`` control periods and hold its
            action in between (a policy trained with held actions).
    """

    name = "gym_policy"

    def __init__(
        self,
        policy: Any,
        max_torque: float = MAX_TORQUE,
        reset: Callable[[], None] | None = None,
        scaled: bool = False,
        hold: int = 1,
    ) -> None:
        if hasattr(policy, "predict"):
            model = policy
            self._act: Callable[[np.ndarray], Any] = lambda obs: model.predict(
                obs, deterministic=True
            )[0]
        elif callable(policy):
            self._act = policy
        else:
            raise ParameterError(f"policy {policy!r} is neither callable nor has predict()")
        if not max_torque > 0:
            raise ParameterError(f"max_torque={max_torque!r} must be > 0 (N·m)")
        if isinstance(hold, bool) or not isinstance(hold, int) or hold < 1:
            raise ParameterError(f"hold={hold!r} must be an integer >= 1 (control periods)")
        self.max_torque = float(max_torque)
        self.scaled, self.hold = bool(scaled), hold
        self._reset = reset
        self._calls, self._torque = 0, 0.0

    def reset(self) -> None:
        self._calls, self._torque = 0, 0.0
        if self._reset is not None:
            self._reset()

    def __call__(self, measurement: Measurement, reference: float) -> float:
        if self._calls % self.hold == 0:
            obs = observation_of(measurement, reference)
            action = self._act(scale_observation(obs) if self.scaled else obs)
            self._torque = _action_value(action) * self.max_torque
        self._calls += 1
        return self._torque

    def settings(self) -> dict:
        return {
            "controller": self.name,
            "max_torque": self.max_torque,
            "scaled": self.scaled,
            "hold": self.hold,
        }


@dataclasses.dataclass(frozen=True)
class GymPolicyConfig:
    """Attributes:
    policy: Import path ``package.module:attribute`` of the policy (a
        callable observation → action, or an object with ``predict``).
    max_torque: Torque at action ±1 [N·m] (the environments' 10).
    scaled: Scaled observations, as the ``*Scaled-v0`` environments give.
    hold: Control periods each action is held (1: a new action every period).
    """

    policy: str = ""
    max_torque: float = MAX_TORQUE
    scaled: bool = False
    hold: int = 1


def policy_identity(config: GymPolicyConfig) -> dict[str, str | None]:
    """The policy's version for a spec's key (:func:`mjsat.plugins.version_of`:
    its module's ``__version__``, its distribution's, or its source's hash),
    so that results of two trainings never share a key."""
    from mjsat.plugins import version_of

    return {"policy": version_of("gym_policy", config.policy) if config.policy else None}


@controller_factory(GymPolicyConfig, uses_data=False, identity=policy_identity)
def factory(context: Context, config: GymPolicyConfig) -> Controller:
    """The policy ``config.policy`` names, as a controller."""
    from mjsat.plugins import import_object

    if not config.policy:
        raise ParameterError("gym_policy needs config.policy = 'package.module:attribute'")
    return PolicyController(
        import_object("gym_policy", config.policy),
        config.max_torque,
        scaled=config.scaled,
        hold=config.hold,
    )
