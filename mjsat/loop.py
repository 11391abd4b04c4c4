"""The one closed-loop driver: a plant stepped with a policy's torque.

Every single-episode loop in mjsat goes through :func:`drive`: closed-loop
runs (:mod:`mjsat.experiment`), DeePC's data collection
(:mod:`mjsat.collection`) and the pulse response (:mod:`mjsat.pulse`),
validation runs and the suite's policies (:mod:`mjsat.suite.policies`,
through :func:`drive_steps`, the same loop over any step function).

At control step k the policy maps the measurement m_k to a torque τ_k, the
plant holds it over one control period (with disturbance w_k, if any) and
gives m_{k+1}; observers see (k, m_k, τ_k, m_{k+1}) after every step.  A
batched plant (``plant.batched``, B episodes) goes through the same loop:
its measurements, torques and disturbances carry a leading episode axis.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from mjsat.errors import MjsatError, SimulationError
from mjsat.plants.base import MEASUREMENT_FIELDS, Disturbance, Measurement, Plant

#: A run whose tip angle leaves ±DIVERGED [rad] has diverged.
DIVERGED = 1e3
#: ... and so has one whose tip deflection exceeds DEFLECTION_LIMIT · L: far
#: outside the small-deflection beam theory both plants rest on.
DEFLECTION_LIMIT = 0.5

#: Points along the appendage a recorded trajectory keeps per step.
BEAM_POINTS = 21

Policy = Callable[[Measurement, float], float]


class Observer(Protocol):
    """Called after every control step, with positional arguments (the
    observers name them differently)."""

    def __call__(self, k: int, before: Any, action: Any, after: Any, /) -> None: ...


def drive_steps(
    first: Any,
    step: Callable[[int, Any], Any],
    policy: Callable[[Any], Any],
    steps: int | None,
    observers: Sequence[Observer] = (),
    done: Callable[[Any], bool] | None = None,
) -> Any:
    """The loop itself, over any step function: from observation ``first``,
    ``action = policy(obs)``, ``nxt = step(k, action)``, observers, until
    ``steps`` steps or ``done(nxt)``.  Returns the last observation."""
    obs = first
    k = 0
    while steps is None or k < steps:
        action = policy(obs)
        nxt = step(k, action)
        for observe in observers:
            observe(k, obs, action, nxt)
        obs = nxt
        k += 1
        if done is not None and done(nxt):
            break
    return obs


def drive(
    plant: Plant,
    policy: Policy,
    steps: int,
    *,
    observers: Sequence[Observer] = (),
    reference: float = 0.0,
    impulse: float = 0.0,
    disturbances: np.ndarray | None = None,
    check: bool = True,
    timings: list[int] | None = None,
    asked: list[float] | None = None,
) -> Measurement:
    """Step ``plant`` (already reset) ``steps`` control periods under ``policy``.

    Args:
        policy: ``policy(measurement, reference) -> torque`` [N·m] (any
            :class:`~mjsat.control.base.Controller`).
        observers: Called as ``observer(k, m_k, τ_k, m_{k+1})``, τ_k the
            torque the plant held (saturated by its actuator limit, impulse
            included).
        reference: Tip-angle reference [rad] given to the policy.
        impulse: Extra hub torque [N·m] in the first control period: an
            unmeasured disturbance, given to the plant with the process
            noise (so an actuator limit does not clip it); the observers'
            torque includes it.
        disturbances: Optional (steps, 2) process noise per step (hub torque
            [N·m], uniform beam load [N/m]).
        check: Raise a SimulationError naming the time when the policy's
            torque is not finite or the state leaves the physical bounds
            (:data:`DIVERGED`, :data:`DEFLECTION_LIMIT`).
        timings: If given, the wall time of every policy call [ns]
            (``time.perf_counter_ns`` around the call alone) is appended.
        asked: If given, every torque the policy asked for [N·m] is
            appended, before the actuator's limit (the observers see the
            torque held).

    Returns the last measurement.
    """
    act = _actor(policy, reference, check, timings, asked)
    step = _stepper(plant, impulse, disturbances, check)
    observed = list(observers)
    if impulse or plant.torque_limit is not None:
        # Observers see the torque the plant held: the actuator's (saturated)
        # torque, impulse included.
        observed = [_as_held(o, plant, impulse) for o in observed]
    # Overflows end in a non-finite state, detected by check_state and the
    # plants; numpy's warnings would only add lines to stderr.
    with np.errstate(over="ignore", invalid="ignore"):
        return drive_steps(plant.measure(), step, act, steps, observed)


def _actor(
    policy: Policy,
    reference: float,
    check: bool,
    timings: list[int] | None = None,
    asked: list[float] | None = None,
) -> Callable[[Measurement], float]:
    """The policy's torque [N·m] for a measurement, checked to be finite
    (and the call timed into ``timings`` [ns], if given); an exception the
    policy raises (a plug-in's bug) becomes a SimulationError naming the time."""
    name = getattr(policy, "name", "policy")
    clock, record = time.perf_counter_ns, None if timings is None else timings.append
    keep = None if asked is None else asked.append

    def act(meas: Measurement) -> float:
        try:
            if record is None:
                tau = policy(meas, reference)
            else:
                start = clock()
                tau = policy(meas, reference)
                record(clock() - start)
        except MjsatError:
            raise
        except Exception as exc:  # noqa: BLE001 - a controller's failure is the run's
            raise SimulationError(
                f"{name} failed at t={meas.time:.3f} s: {type(exc).__name__}: {exc}"
            ) from exc
        if check and not _finite(tau):
            raise SimulationError(
                f"{name} torque {tau!r} is not finite at "
                f"t={meas.time:.3f} s: the closed loop diverged"
            )
        if keep is not None:
            keep(tau)
        return tau

    return act


def _finite(tau: Any) -> bool:
    """Whether the torque (a float, or a batch's (B,) array) is finite."""
    return math.isfinite(tau) if isinstance(tau, float) else bool(np.isfinite(tau).all())


def _stepper(
    plant: Plant, impulse: float, disturbances: np.ndarray | None, check: bool
) -> Callable[[int, float], Measurement]:
    """One control period of ``plant`` under torque τ_k, with step k's
    disturbance (and the impulse at k = 0), its state checked."""
    params: Any = plant.params  # a batch's: one Params per episode
    if plant.batched:
        limit: Any = DEFLECTION_LIMIT * np.array([p.L for p in params])
    else:
        limit = DEFLECTION_LIMIT * params.L
    noise: Any = disturbances
    # A batch's (B, K, 2) noise: step k's rows, transposed to (hub, load).
    at = (lambda k: noise[:, k].T) if plant.batched else (lambda k: noise[k])

    def step(k: int, tau: float) -> Measurement:
        dist = None if disturbances is None else Disturbance(*at(k))
        if k == 0 and impulse:
            # The impulse is a disturbance: it acts beside the actuator and
            # its limit.
            dist = Disturbance(
                impulse + (dist.hub_torque if dist else 0.0), dist.beam_load if dist else 0.0
            )
        meas = plant.step(tau, dist)
        if check:
            check_state(meas, limit)
        return meas

    return step


def _as_held(observer: Observer, plant: Plant, impulse: float) -> Observer:
    def observe(k: int, before: Any, tau: float, after: Any) -> None:
        held = plant.actuator_torque(tau)
        observer(k, before, held + impulse if k == 0 else held, after)

    return observe


def check_state(meas: Measurement, limit: Any) -> None:
    """A SimulationError naming the time if ``meas`` shows a diverged run
    (also when a value is NaN: the comparisons are then False); a batch's
    (B,) fields against its (B,) deflection limits [m]."""
    if not isinstance(meas.tip_angle, float):
        _check_episodes(meas, limit)
    elif not (abs(meas.tip_angle) <= DIVERGED and abs(meas.tip_deflection) <= limit):
        raise SimulationError(
            f"the closed loop diverged at t={meas.time:.2f} s: tip angle "
            f"{meas.tip_angle:.3g} rad, tip deflection {meas.tip_deflection:.3g} m "
            f"(limits {DIVERGED:g} rad, {limit:g} m)"
        )


def _check_episodes(meas: Measurement, limit: np.ndarray) -> None:
    """:func:`check_state` for a batch, naming the diverged episodes."""
    ok = (np.abs(meas.tip_angle) <= DIVERGED) & (np.abs(meas.tip_deflection) <= limit)
    if not ok.all():
        bad = np.flatnonzero(~ok)[:5].tolist()
        raise SimulationError(
            f"the closed loop diverged at t={meas.time:.2f} s in episodes {bad} "
            f"(limits {DIVERGED:g} rad on the tip angle and the deflection limits)"
        )


class Recorder:
    """An observer keeping the trajectory's columns: every measured field at
    step k, the torque held over it and ``points`` beam points (from
    ``plant.beam_points``, taken before the step; none for ``points`` = 0).
    A batch's columns are (B, steps) and its beam points (B, steps, points,
    3); time is (steps,)."""

    def __init__(self, plant: Plant, steps: int, points: int = BEAM_POINTS) -> None:
        self.plant, self._points = plant, points
        rows = (plant.episodes,) if plant.batched else ()
        # Kept step-major (row k is step k's, a scalar or a batch's (B,)), so that
        # one step writes one row, as cheaply for one plant as for a batch.
        self._steps = {name: np.empty((steps, *rows)) for name in MEASUREMENT_FIELDS}
        self._steps["torque"] = np.empty((steps, *rows))
        self._steps["time"] = np.empty(steps)
        self._fields = [(name, self._steps[name]) for name in MEASUREMENT_FIELDS]
        self._beam = np.empty((steps, *rows, points, 3))
        self._points_now = plant.beam_points(points) if points else None

    def __call__(self, k: int, before: Measurement, torque: float, after: Measurement) -> None:
        for name, column in self._fields:
            column[k] = getattr(before, name)
        self._steps["torque"][k] = torque
        if self._points:
            self._beam[k] = self._points_now
            self._points_now = self.plant.beam_points(self._points)

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """The recorded columns by field name (and ``torque``, ``time``)."""
        return {name: np.moveaxis(c, 0, -1).copy() for name, c in self._steps.items()}

    @property
    def beam_points(self) -> np.ndarray:
        """The recorded beam points [m]: (steps, points, 3), a batch's (B, steps, points, 3)."""
        return np.moveaxis(self._beam, 0, -3).copy() if self.plant.batched else self._beam


class ProgressObserver:
    """An observer calling ``progress(k + 1, total)`` after every step, with
    ``offset`` steps already done (several runs sharing one bar)."""

    def __init__(self, progress: Callable[[int, int], None], total: int, offset: int = 0) -> None:
        self.progress, self.total, self.offset = progress, total, offset

    def __call__(self, k: int, before: Any, action: Any, after: Any) -> None:
        self.progress(self.offset + k + 1, self.total)
