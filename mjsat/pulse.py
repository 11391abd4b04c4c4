"""The pulse response of a plant and the sample period DeePC derives from it
(``sample_period="auto"``, paper Sec. IV-C): the elastic tip angle after a
hub torque pulse from rest, its dominant oscillation period, and that
period divided into :data:`AUTO_HORIZON` samples.

Two ways to the same response (``method``, :data:`mjsat.spec.COLLECTION_METHODS`):
``step`` drives the plant one control period at a time through
:func:`mjsat.loop.drive`, the reference; ``fast`` (the default) holds the
pulse and forecasts the rest with the plant's open-loop
:meth:`~mjsat.plants.base.Plant.rollout`: on the FE plant, which is linear
and time invariant, a convolution of the loads with its Markov parameters
(:mod:`mjsat.lti`); on MuJoCo without noise ``mujoco.rollout``, with noise
one ``mj_step`` call per control period.
"""

from __future__ import annotations

import numpy as np

from mjsat.errors import check_choice
from mjsat.loop import drive
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Measurement, Plant
from mjsat.scenarios import (
    STREAM_PERIOD_NOISE,
    STREAM_PERIOD_SENSOR,
    process_noise,
    sensor_noise,
    signal_errors,
)
from mjsat.spec import COLLECTION_METHODS, DataSpec

#: Samples of the DeePC horizon that span one period of the first mode
#: under ``sample_period="auto"``.
AUTO_HORIZON = 20


def auto_sample_period(
    plant: str,
    params: Params,
    noisy: bool,
    seed: int,
    duration: float = DataSpec.pulse_duration,
    sensed: bool = False,
) -> float:
    """DeePC's sampling period [s] by a data-driven rule: the dominant
    oscillation period of a pulse response (:func:`dominant_period`, on the
    plant, with the scenario's noise) divided by AUTO_HORIZON, rounded to a
    whole number (>= 1) of control periods; ``sensed``: measured through the
    sensor_noise scenario's sensors.  Computed afresh on every call."""
    steps = max(1, int(round(duration / params.control_dt)))
    dist = process_noise(steps, seed, STREAM_PERIOD_NOISE) if noisy else None
    sensor = sensor_noise(steps + 1, seed, STREAM_PERIOD_SENSOR) if sensed else None
    period = dominant_period(make_plant(plant, params), duration, disturbances=dist, sensor=sensor)
    hold = max(1, int(round(period / AUTO_HORIZON / params.control_dt)))
    return hold * params.control_dt


def dominant_period(
    plant: Plant,
    duration: float = 300.0,
    impulse: float = 10.0,
    disturbances: np.ndarray | None = None,
    method: str = "fast",
    sensor: np.ndarray | None = None,
) -> float:
    """The period [s] of the strongest oscillation of the elastic tip angle
    (tip angle − hub angle) after a hub torque pulse of ``impulse`` N·m over
    one control period (a disturbance, beside the actuator), from the plant
    at rest: the peak of a Hann-windowed, 8× zero-padded FFT over
    ``duration`` [s].  A data-driven estimate of the first flexible mode's
    period (the plant is reset here; ``method``: module docstring).  With
    ``sensor`` errors (steps + 1, 6) the signal is the measured one."""
    dt = plant.params.control_dt
    steps = int(round(duration / dt))
    signal = pulse_response(plant, steps, impulse, disturbances, method)
    if sensor is not None:
        signal = signal + _sensed_elastic_error(sensor, steps)
    signal = (signal - signal.mean()) * np.hanning(steps)
    spectrum = np.abs(np.fft.rfft(signal, 8 * steps))
    freqs = np.fft.rfftfreq(8 * steps, dt)
    peak = int(np.argmax(spectrum[1:])) + 1
    return float(1.0 / freqs[peak])


def pulse_response(
    plant: Plant,
    steps: int,
    impulse: float = 10.0,
    disturbances: np.ndarray | None = None,
    method: str = "fast",
) -> np.ndarray:
    """The elastic tip angle (tip angle − hub angle) [rad] after each of
    ``steps`` control periods of zero torque from rest, with ``impulse``
    [N·m] on the hub in the first and the optional (steps, 2) process noise
    ``disturbances``."""
    check_choice("collection method", method, COLLECTION_METHODS)
    plant.reset()
    if method == "fast":
        return _held_pulse(plant, steps, impulse, disturbances)
    signal = np.empty(steps)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        signal[k] = after.tip_angle - after.hub_angle

    drive(
        plant,
        lambda meas, reference: 0.0,
        steps,
        impulse=impulse,
        disturbances=disturbances,
        observers=[record],
    )
    return signal


def _held_pulse(
    plant: Plant, steps: int, impulse: float, disturbances: np.ndarray | None
) -> np.ndarray:
    """:func:`pulse_response` through the plant's own fast paths: the pulse
    period held (:meth:`~mjsat.plants.base.Plant.hold`), the rest an
    open-loop :meth:`~mjsat.plants.base.Plant.rollout`."""
    first = np.zeros((1, 2)) if disturbances is None else np.array(disturbances[:1], float)
    first[0, 0] += impulse
    plant.hold(0.0, 1, first)
    theta, _, tip = plant.hub_and_tip()
    rest = None if disturbances is None else disturbances[1:steps]
    after = plant.rollout(np.zeros(steps - 1), rest)
    return np.concatenate([[tip - theta], after[:, 2] - after[:, 0]])


def _sensed_elastic_error(sensor: np.ndarray, steps: int) -> np.ndarray:
    """The measured elastic tip angle's error after each of ``steps``
    control periods [rad]."""
    after = sensor[1 : steps + 1]
    return signal_errors(after, "tip_angle") - signal_errors(after, "hub_angle")
