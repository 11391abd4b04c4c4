"""Closed-loop runs: a plant stepped with a controller's torque."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from mjsat.control.base import Controller
from mjsat.errors import ParameterError
from mjsat.plants.base import Disturbance, Plant
from mjsat.trajectory import Trajectory

BEAM_POINTS = 21


def steps_for(duration: float, control_dt: float) -> int:
    """Number of control steps in ``duration`` [s]; a ParameterError unless
    ``duration`` is finite and positive."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration={duration!r} must be a finite number > 0 (seconds)")
    return max(1, int(round(duration / control_dt)))


def simulate(plant: Plant, controller: Controller, duration: float,
             reference: float = 0.1, impulse: float = 0.0,
             disturbances: np.ndarray | None = None,
             beam_point_count: int = BEAM_POINTS,
             progress: Callable[[int, int], None] | None = None,
             settings: dict | None = None) -> Trajectory:
    """Run ``controller`` on ``plant`` (already reset) for ``duration`` [s].

    At each control step k the plant is measured, the controller gives a
    torque, and the plant is stepped with it held for one control period.

    Args:
        reference: Tip-angle reference [rad], constant over the run.
        impulse: Extra hub torque [N·m] added during the first control period
            (the recorded torque includes it).
        disturbances: Optional (K, 2) array of (hub torque [N·m], uniform
            beam load [N/m]) per control step: process noise.
        progress: Called as ``progress(k, K)`` after every step.
        settings: Extra settings recorded in the trajectory.
    """
    for name, value in (("reference", reference), ("impulse", impulse)):
        if not math.isfinite(value):
            raise ParameterError(f"{name}={value!r} must be finite")
    K = steps_for(duration, plant.params.control_dt)
    if disturbances is not None and np.shape(disturbances) != (K, 2):
        raise ParameterError(
            f"disturbances of shape {np.shape(disturbances)} do not match ({K}, 2)")
    columns = {name: np.empty(K) for name in (
        "time", "hub_angle", "hub_rate", "tip_deflection", "tip_angle",
        "root_curvature", "root_curvature_rate", "torque")}
    points = np.empty((K, beam_point_count, 3))
    controller.reset()
    meas = plant.measure()
    for k in range(K):
        for name in columns:
            if name != "torque":
                columns[name][k] = getattr(meas, name)
        points[k] = plant.beam_points(beam_point_count)
        tau = controller(meas, reference)
        if k == 0:
            tau += impulse
        columns["torque"][k] = tau
        dist = None if disturbances is None else Disturbance(*disturbances[k])
        meas = plant.step(tau, dist)
        if progress is not None:
            progress(k + 1, K)
    record = {"plant": plant.name, **controller.settings(), "duration": duration,
              "reference": reference, "impulse": impulse, **(settings or {})}
    return Trajectory(**columns, reference=np.full(K, float(reference)),
                      beam_points=points, params=plant.params, settings=record)


def run(plant: str = "fe", controller: str = "none", scenario: str = "nominal",
        params=None, reference: float = 0.1, duration: float = 150.0,
        impulse: float = 0.0, seed: int = 0,
        progress: Callable[[int, int], None] | None = None) -> Trajectory:
    """One closed-loop run by names, as ``mjsat run`` does it.

    Args:
        plant: ``fe`` or ``mujoco``.
        controller: ``none`` (zero torque); more come with mjsat.control.
        scenario: ``nominal``.
        params: The plant's nominal parameters (default: the paper's).
        reference: Tip-angle reference [rad].
        duration: Length of the run [s].
        impulse: Hub torque [N·m] during the first control period.
        seed: Seed of everything random in the run.
    """
    from mjsat.params import Params
    from mjsat.plants import make_plant

    params = params or Params()
    if controller != "none":
        raise ParameterError(f"unknown controller {controller!r}; valid choices: none")
    if scenario != "nominal":
        raise ParameterError(f"unknown scenario {scenario!r}; valid choices: nominal")
    steps_for(duration, params.control_dt)
    sim = make_plant(plant, params)
    sim.reset()
    from mjsat.control.base import ZeroTorque
    return simulate(sim, ZeroTorque(), duration, reference=reference, impulse=impulse,
                    progress=progress, settings={"scenario": scenario, "seed": seed})
