"""One run from its spec: ``run(spec) -> RunResult``.

:func:`run` builds the plant (from the spec's parameters and scenario) and
the controller (from its config; DeePC from data :mod:`mjsat.datapolicy`
gathers once per data spec), steps them with the one driver
(:func:`mjsat.loop.drive`) and returns the trajectory, its metrics and the
run's diagnostics, apart from the spec that produced them.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mjsat import metrics, plugins
from mjsat.control import build_controller
from mjsat.control.base import Controller
from mjsat.control.builtin import deepc_config
from mjsat.control.deepc import DeePC
from mjsat.control.hankel import excitation_report
from mjsat.control.protocol import Context, build
from mjsat.datapolicy import run_data
from mjsat.errors import ParameterError
from mjsat.loop import BEAM_POINTS, ProgressObserver, Recorder, drive
from mjsat.plants import check_plant, make_plant
from mjsat.plants.base import Measurement, Plant
from mjsat.scenarios import Scenario
from mjsat.sensors import NoisySensors
from mjsat.spec import DeePCConfig, LyapunovConfig, NoneConfig, PDConfig, RunSpec, steps_for
from mjsat.trajectory import Trajectory

#: Relative margin over the actuator limit before an asked torque counts as
#: beyond it (:func:`over_limit_steps`): far above the error to which a QP
#: solver meets a bound (OSQP polished, as DeePC and MPC run it: 1e-6 or less),
#: far below any real excess.
OVER_LIMIT_RTOL = 1e-3


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What a run produced, kept apart from its inputs.

    Attributes:
        spec: The spec that was run.
        trajectory: The run on the control grid.
        metrics: :func:`mjsat.metrics.summary` of the trajectory.
        diagnostics: How it went: ``wall_time`` [s], the controller's time
            per control step (``controller_step_us``, the median, and
            ``controller_step_p99_us`` [µs]), the data samples it used
            (``data_samples``), the steps at which it asked for more than the
            actuator limit (``over_limit_steps``), what its ``diagnostics()`` adds; for DeePC the
            solver counts (``solver_failures``, ``solves``, ...), what was
            built (``rank_kept``, ``hankel_shape``, ``sample_period``) and
            how the data were made, with their excitation report (``data``).
    """

    spec: RunSpec
    trajectory: Trajectory
    metrics: dict[str, Any]
    diagnostics: dict[str, Any]


def simulate(
    plant: Plant,
    controller: Controller,
    duration: float,
    reference: float = 0.1,
    impulse: float = 0.0,
    disturbances: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
    settings: dict | None = None,
    timings: list[int] | None = None,
    asked: list[float] | None = None,
    points: int | None = None,
) -> Trajectory:
    """Run ``controller`` (reset here) on ``plant`` (already reset) for
    ``duration`` [s] and record the trajectory; on a batched plant (B
    episodes) one policy sees (B,) measurements and gives scalar or (B,)
    torques, and the trajectory has an episode axis.

    Args:
        reference: Tip-angle reference [rad], constant over the run.
        impulse: Extra hub torque [N·m] during the first control period:
            an unmeasured disturbance (the recorded torque includes it).
        disturbances: Optional (K, 2) array of (hub torque [N·m], uniform
            beam load [N/m]) per control step: process noise; a batch's
            (B, K, 2).
        progress: Called as ``progress(k, K)`` after every step.
        settings: Extra settings recorded in the trajectory.
        timings: If given, the time of every controller call [ns] is
            appended (:func:`mjsat.loop.drive`).
        asked: If given, every torque the controller asked for [N·m] is
            appended, before the actuator's limit (:func:`mjsat.loop.drive`).
        points: Beam points recorded per step (``beam_points``): default
            :data:`~mjsat.loop.BEAM_POINTS` for one plant and none for a batch,
            whose B·K·points·3 floats would be 150 MB at B = 100 and K = 3000
            (and their computation half of a batched step's time).
    """
    for name, value in (("reference", reference), ("impulse", impulse)):
        if not math.isfinite(value):
            raise ParameterError(f"{name}={value!r} must be finite")
    K = steps_for(duration, plant.control_dt)
    rows = (plant.episodes,) if plant.batched else ()
    if disturbances is not None and np.shape(disturbances) != (*rows, K, 2):
        raise ParameterError(
            f"disturbances of shape {np.shape(disturbances)} do not match {(*rows, K, 2)}"
        )
    controller.reset()
    if points is None:
        points = 0 if plant.batched else BEAM_POINTS
    recorder = Recorder(plant, K, points)
    observers = [recorder] + ([ProgressObserver(progress, K)] if progress else [])
    drive(
        plant,
        controller,
        K,
        reference=reference,
        impulse=impulse,
        disturbances=disturbances,
        observers=observers,
        timings=timings,
        asked=asked,
    )
    record = {
        "plant": plant.name,
        **controller.settings(),
        "duration": duration,
        "reference": reference,
        "impulse": impulse,
        **(settings or {}),
    }
    return Trajectory(
        **recorder.columns,
        reference=np.full((*rows, K), float(reference)),
        beam_points=recorder.beam_points,
        params=plant.params,
        settings=record,
    )


def run(spec: RunSpec, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """The closed-loop run ``spec`` describes.

    Args:
        progress: Called as ``progress(k, K)`` after every control step.

    Raises:
        SimulationError: When the run diverges (the time is in the message).
    """
    t0 = time.perf_counter()
    scenario = Scenario.from_spec(spec)
    # The world's draws first, then the pieces from the highest layer down:
    # each layer is entered once.
    disturbances, errors = scenario.draws(spec.steps)
    settings = _record(spec, scenario)
    controller, context = _build(spec, scenario)
    timings: list[int] = []
    timed = Timed(controller, timings)
    policy = timed if errors is None else NoisySensors(timed, errors)
    plant = make_plant(spec.plant, scenario.plant_params, scenario.torque_limit)
    plant.reset()
    asked: list[float] | None = [] if scenario.torque_limit is not None else None
    traj = simulate(
        plant,
        policy,
        spec.duration,
        reference=spec.reference,
        impulse=spec.impulse,
        disturbances=disturbances,
        progress=progress,
        settings=settings,
        asked=asked,
    )
    over = over_limit_steps(asked, scenario.torque_limit)
    diagnostics = _diagnostics(controller, context, timings, over)
    diagnostics["wall_time"] = time.perf_counter() - t0
    return RunResult(spec, traj, metrics.summary(traj), diagnostics)


class Timed(Controller):
    """``controller`` with the wall time of each of its calls [ns]
    (``time.perf_counter_ns`` around the call alone) appended to ``timings``:
    the controller's own time, also where a sensor model wraps this (the
    sensor noise of a scenario is the plant's, not the controller's)."""

    def __init__(self, controller: Controller, timings: list[int]) -> None:
        self.controller, self.timings = controller, timings
        self.name = controller.name

    def reset(self) -> None:
        self.controller.reset()

    def __call__(self, measurement: Measurement, reference: float) -> float:
        start = time.perf_counter_ns()
        tau = self.controller(measurement, reference)
        self.timings.append(time.perf_counter_ns() - start)
        return tau

    def settings(self) -> dict:
        return self.controller.settings()


def _diagnostics(
    controller: Controller, context: Context, timings: list[int], over: int
) -> dict[str, Any]:
    """A run's diagnostics but its wall time (:class:`RunResult`), from its
    controller, its context, the controller's times [ns] and the steps over
    the limit."""
    diagnostics: dict[str, Any] = {}
    own = getattr(controller, "diagnostics", None)
    if callable(own):
        diagnostics.update(own())
    if isinstance(controller, DeePC) and context.collected:
        data = context.collected[-1]
        diagnostics["data"] = {
            **data.settings,
            "excitation": excitation_report(data, controller.problem.depth),
        }
    diagnostics.update(
        step_times(timings), data_samples=context.data_samples, over_limit_steps=over
    )
    return diagnostics


def over_limit_steps(asked: list[float] | None, limit: float | None) -> int:
    """Control steps whose asked torque exceeded the actuator ``limit``
    [N·m] by more than :data:`OVER_LIMIT_RTOL` of it (0 without a limit):
    the torque the actuator then clipped.  The margin lets a controller that
    solves for a torque at the limit (MPC, DeePC with bounds, to a solver's
    tolerance) ask for exactly the limit."""
    if asked is None or limit is None:
        return 0
    return int(np.count_nonzero(np.abs(np.asarray(asked)) > limit * (1.0 + OVER_LIMIT_RTOL)))


def make_context(spec: RunSpec, scenario: Scenario | None = None) -> Context:
    """The plug-in context of the run ``spec`` (:mod:`mjsat.control.protocol`)
    in its world ``scenario`` (default :meth:`Scenario.from_spec` of ``spec``):
    its control period, the limit the controller is told, the reference, the
    assumed parameters, data collection on the true plant, a seeded generator
    (and the true parameters, for the oracle baselines alone)."""
    return _context(spec, scenario or Scenario.from_spec(spec))


def build_for(spec: RunSpec, scenario: Scenario | None = None) -> tuple[Controller, Context]:
    """(controller, its context) of the run ``spec`` in its world ``scenario``
    (default :meth:`Scenario.from_spec` of ``spec``), built by the
    controller's factory (:func:`mjsat.control.protocol.build`)."""
    return _build(spec, scenario or Scenario.from_spec(spec))


def _context(spec: RunSpec, scenario: Scenario) -> Context:
    """:func:`make_context` in the world ``scenario``."""
    return Context(
        control_period=scenario.assumed_params.control_dt,
        torque_limit=scenario.torque_limit,
        reference=spec.reference,
        assumed=scenario.assumed_params,
        plant=spec.plant,
        seed=spec.seed,
        data_spec=spec.data,
        collector=functools.partial(run_data, spec, scenario=scenario),
        truth=scenario.plant_params,
    )


def _build(spec: RunSpec, scenario: Scenario) -> tuple[Controller, Context]:
    """:func:`build_for` in the world ``scenario``."""
    context = _context(spec, scenario)
    return build(spec.controller, context, spec.config), context


def step_times(timings_ns: list[int]) -> dict[str, float | None]:
    """The median and 99th percentile of the controller's time per control
    step [µs] (``controller_step_us``, ``controller_step_p99_us``) from
    per-call times [ns]; None without calls."""
    if not timings_ns:
        return {"controller_step_us": None, "controller_step_p99_us": None}
    us = np.asarray(timings_ns, dtype=float) * 1e-3
    return {
        "controller_step_us": float(np.median(us)),
        "controller_step_p99_us": float(np.percentile(us, 99)),
    }


def check(spec: RunSpec, scenario: Scenario | None = None) -> None:
    """ParameterError for a spec that :func:`run` would refuse before it
    simulates, found without running it (cheap: no data collection, no
    plant built but where a MuJoCo step must be checked against the model):
    the scenario and actuator limit, a built-in controller's config against
    them (a plug-in's config was checked by its own dataclass, and its
    design, e.g. a Riccati equation, is not cheap), and the parameters of
    the plant run and of the plant the data come from, for a controller
    that collects data (:func:`mjsat.plants.check_plant`).  ``scenario``
    is the run's world (default :meth:`Scenario.from_spec` of ``spec``)."""
    scenario = scenario or Scenario.from_spec(spec)
    plants = {scenario.plant_params}
    if isinstance(spec.config, DeePCConfig):
        deepc_config(spec.config, scenario.torque_limit)
    elif isinstance(spec.config, (NoneConfig, PDConfig, LyapunovConfig)):
        build_controller(spec.config, scenario.assumed_params, None, scenario.torque_limit)
    if plugins.resolve(spec.controller).uses_data:
        plants.add(scenario.for_data(spec.data.source).plant_params)
    for params in plants:
        check_plant(spec.plant, params)


def _record(spec: RunSpec, scenario: Scenario) -> dict[str, Any]:
    """What the trajectory file keeps of its spec (to score and label it)."""
    return {
        "plant": spec.plant,
        "scenario": spec.scenario,
        "seed": spec.seed,
        "preset": spec.preset,
        "spec": spec.to_dict(),
        "key": spec.key,
        "torque_limit": scenario.torque_limit,
        "plant_params": scenario.plant_params.to_dict(),
        "assumed_params": scenario.assumed_params.to_dict(),
    }
