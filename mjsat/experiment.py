"""Closed-loop runs: a plant stepped with a controller's torque."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from mjsat.control.base import Controller
from mjsat.errors import ParameterError, SimulationError
from mjsat.plants.base import Disturbance, Plant
from mjsat.trajectory import Trajectory

BEAM_POINTS = 21


#: Longest run in control steps (the beam points alone take 0.5 GB there).
MAX_STEPS = 1_000_000


def steps_for(duration: float, control_dt: float) -> int:
    """Number of control steps in ``duration`` [s]; a ParameterError unless
    ``duration`` is finite, positive and at most MAX_STEPS steps."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration={duration!r} must be a finite number > 0 (seconds)")
    steps = max(1, int(round(duration / control_dt)))
    if steps > MAX_STEPS:
        raise ParameterError(f"duration={duration!r} s is {steps} control steps; at most "
                             f"{MAX_STEPS} are allowed")
    return steps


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
        impulse: Extra hub torque [N·m] added during the first control period:
            an unmeasured disturbance (the controller is not told of it; the
            recorded torque includes it).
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
    limit = DEFLECTION_LIMIT * plant.params.L
    meas = plant.measure()
    # Overflows end in a non-finite state, detected below and by the plants;
    # numpy's warnings would only add lines to stderr.
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(K):
            for name in columns:
                if name != "torque":
                    columns[name][k] = getattr(meas, name)
            points[k] = plant.beam_points(beam_point_count)
            tau = controller(meas, reference)
            if not math.isfinite(tau):
                raise SimulationError(f"{controller.name} torque {tau!r} is not finite at "
                                      f"t={meas.time:.3f} s: the closed loop diverged")
            if k == 0:
                tau += impulse
            columns["torque"][k] = tau
            dist = None if disturbances is None else Disturbance(*disturbances[k])
            meas = plant.step(tau, dist)
            _check_state(meas, limit)
            if progress is not None:
                progress(k + 1, K)
    record = {"plant": plant.name, **controller.settings(), "duration": duration,
              "reference": reference, "impulse": impulse, **(settings or {})}
    return Trajectory(**columns, reference=np.full(K, float(reference)),
                      beam_points=points, params=plant.params, settings=record)


def run(plant: str = "fe", controller: str = "none", scenario: str = "nominal",
        params=None, reference: float = 0.1, duration: float = 150.0,
        impulse: float = 0.0, seed: int = 0,
        progress: Callable[[int, int], None] | None = None,
        preset: str | None = None, options: dict | None = None,
        data_from: str = "own", data_options: dict | None = None,
        cache: dict | None = None) -> Trajectory:
    """One closed-loop run by names, as ``mjsat run`` does it.

    Args:
        plant: ``fe`` or ``mujoco``.
        controller: ``none`` (zero torque), ``pd``, ``lyapunov`` or ``deepc``.
        scenario: ``nominal``, ``uncertainty`` or ``noise`` (mjsat.scenarios).
        params: The nominal parameters (default: the paper's); the plant's
            are derived from them by the scenario.
        reference: Tip-angle reference [rad].
        duration: Length of the run [s].
        impulse: Hub torque [N·m] during the first control period.
        seed: Seed of everything random in the run (process noise, DeePC's
            data).
        preset: Controller settings (mjsat.control.PRESETS; default
            ``reproduce``); ``options`` override single ones, e.g.
            ``{"curvature": "sensor"}`` or ``{"sample_period": 0.05}``.
        data_from: DeePC's data: ``own`` (collected on the plant it
            controls, in the scenario's environment) or ``nominal`` (on the
            nominal plant, without noise).
        data_options: Keyword arguments of mjsat.datacollect.collect
            (samples, dither, angles, dwell, kp, kd), and ``pulse_duration``
            [s] of the pulse response behind ``sample_period="auto"``.
        cache: A dict shared by several runs to reuse collected data.
    """
    from mjsat.control import DEFAULT_PRESET, check_controller, controller_options
    from mjsat.params import Params
    from mjsat.plants import PLANTS, make_plant
    from mjsat.scenarios import make_scenario, process_noise

    params = params or Params()
    if plant not in PLANTS:
        raise ParameterError(f"unknown plant {plant!r}; valid choices: {', '.join(PLANTS)}")
    check_controller(controller)
    scen = make_scenario(scenario, params)
    if data_from not in ("own", "nominal"):
        raise ParameterError(f"unknown data_from {data_from!r}; valid choices: own, nominal")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed={seed!r} must be an integer >= 0")
    preset = preset or DEFAULT_PRESET
    opts = controller_options(controller, preset, options)
    K = steps_for(duration, params.control_dt)
    sim = make_plant(plant, scen.plant_params)
    ctrl = make_controller(controller, plant, scen, opts, seed, data_from,
                           data_options, cache)
    sim.reset()
    disturbances = process_noise(K, seed) if scen.noisy else None
    traj = simulate(sim, ctrl, duration, reference=reference, impulse=impulse,
                    disturbances=disturbances, progress=progress,
                    settings={"plant": plant, "scenario": scenario, "seed": seed,
                              "preset": preset, "options": opts,
                              "plant_params": scen.plant_params.to_dict(),
                              "assumed_params": scen.assumed_params.to_dict(),
                              **({"data_from": data_from} if controller == "deepc" else {})})
    return traj


#: A run whose tip angle leaves ±DIVERGED [rad] has diverged.
DIVERGED = 1e3
#: ... and so has one whose tip deflection exceeds DEFLECTION_LIMIT · L: far
#: outside the small-deflection beam theory both plants rest on.
DEFLECTION_LIMIT = 0.5


def _check_state(meas, limit: float) -> None:
    """A SimulationError naming the time if ``meas`` shows a diverged run
    (also when a value is NaN: the comparisons are then False)."""
    if not (abs(meas.tip_angle) <= DIVERGED and abs(meas.tip_deflection) <= limit):
        raise SimulationError(
            f"the closed loop diverged at t={meas.time:.2f} s: tip angle "
            f"{meas.tip_angle:.3g} rad, tip deflection {meas.tip_deflection:.3g} m "
            f"(limits {DIVERGED:g} rad, {limit:g} m)")


def make_controller(name: str, plant: str, scen, opts: dict, seed: int = 0,
                    data_from: str = "own", data_options: dict | None = None,
                    cache: dict | None = None) -> Controller:
    """The controller ``name`` with options ``opts`` for scenario ``scen``
    (mjsat.scenarios.Scenario) on ``plant`` (``fe`` or ``mujoco``): the
    Lyapunov law assumes ``scen.assumed_params``; DeePC's data come from
    :func:`deepc_data` (see :func:`run` for the other arguments)."""
    from mjsat.control.base import ZeroTorque
    if name == "none":
        return ZeroTorque()
    if name == "pd":
        from mjsat.control.pd import PD
        return PD(**opts)
    if name == "lyapunov":
        from mjsat.control.lyapunov import Lyapunov
        return Lyapunov(scen.assumed_params, **opts)
    from mjsat.control.deepc import DeePC
    opts = dict(opts)
    period = opts.pop("sample_period", scen.plant_params.control_dt)
    data = deepc_data(plant, scen, period, seed, data_from, data_options, cache)
    return DeePC(data, scen.plant_params.control_dt, **opts)


def deepc_data(plant: str, scen, sample_period: float, seed: int, data_from: str = "own",
               data_options: dict | None = None, cache: dict | None = None):
    """DeePC's data for scenario ``scen``: the PD collection run on the plant
    DeePC controls (``own``, with the scenario's noise) or on the nominal
    plant (``nominal``), sampled every ``sample_period`` [s]; reused from
    ``cache`` when the same data were collected before."""
    from mjsat import datacollect
    from mjsat.control.hankel import hold_steps
    from mjsat.plants import make_plant
    from mjsat.scenarios import STREAM_DATA_NOISE, process_noise
    import json

    params = scen.plant_params if data_from == "own" else scen.assumed_params
    noisy = scen.noisy and data_from == "own"
    dt = params.control_dt
    data_options = dict(data_options or {})
    pulse = data_options.pop("pulse_duration", PULSE_DURATION)
    if sample_period == "auto":
        sample_period = auto_sample_period(plant, params, noisy, seed, cache, pulse)
    hold = hold_steps(sample_period, dt)
    samples = data_options.pop("samples", datacollect.SAMPLES)
    key = (plant, params.to_json(), noisy, hold, seed, samples,
           json.dumps(data_options, sort_keys=True, default=str))
    if cache is not None and key in cache:
        return cache[key]
    dist = process_noise(samples * hold, seed, STREAM_DATA_NOISE) if noisy else None
    data = datacollect.collect(make_plant(plant, params), samples, hold=hold,
                               seed=_data_seed(seed), disturbances=dist, **data_options)
    if cache is not None:
        cache[key] = data
    return data


#: Samples of the DeePC horizon that span one period of the first mode
#: under ``sample_period="auto"``.
AUTO_HORIZON = 20


#: Length [s] of the pulse response behind ``sample_period="auto"``.
PULSE_DURATION = 300.0


def auto_sample_period(plant: str, params, noisy: bool, seed: int,
                       cache: dict | None = None, duration: float = PULSE_DURATION) -> float:
    """DeePC's sampling period [s] by a data-driven rule: the dominant
    oscillation period of a pulse response (mjsat.datacollect.dominant_period,
    measured on the plant, with the scenario's noise) divided by
    AUTO_HORIZON, rounded to a whole number (>= 1) of control periods."""
    from mjsat import datacollect
    from mjsat.plants import make_plant
    from mjsat.scenarios import STREAM_PERIOD_NOISE, process_noise
    key = ("period", plant, params.to_json(), noisy, seed, duration)
    if cache is not None and key in cache:
        return cache[key]
    steps = steps_for(duration, params.control_dt)
    dist = process_noise(steps, seed, STREAM_PERIOD_NOISE) if noisy else None
    period = datacollect.dominant_period(make_plant(plant, params), duration,
                                         disturbances=dist)
    hold = max(1, int(round(period / AUTO_HORIZON / params.control_dt)))
    value = hold * params.control_dt
    if cache is not None:
        cache[key] = value
    return value


def _data_seed(seed: int) -> int:
    """The data collection's own seed, derived from the run's (stream 2)."""
    from mjsat.scenarios import STREAM_DATA
    return int(np.random.default_rng([seed, STREAM_DATA]).integers(2**31))
