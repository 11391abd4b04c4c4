"""The pulse response of a plant and the sample period DeePC derives from it
(``sample_period="auto"``, paper Sec. IV-C): the elastic tip angle after a
hub torque pulse from rest, its dominant oscillation period, and that
period divided into :data:`AUTO_HORIZON` samples.

Two ways to the same response (``method``, :data:`mjsat.spec.COLLECTION_METHODS`):
``step`` drives the plant one control period at a time through
:func:`mjsat.loop.drive`, the reference; ``fast`` (the default) uses what
each plant offers.  On the FE plant, which is linear and time invariant, the
response is a convolution of the loads with the Markov parameters of
:meth:`~mjsat.plants.fe.FEPlant.period_map` (:mod:`mjsat.lti`); on MuJoCo
without noise it goes through ``mujoco.rollout`` (:mod:`mjsat.batch`), with
noise one ``mj_step`` call per control period.
"""

from __future__ import annotations

import numpy as np

from mjsat.errors import SimulationError, check_choice
from mjsat.loop import drive
from mjsat.lti import convolve, markov_parameters
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Measurement, Plant
from mjsat.scenarios import (
    SENSED,
    STREAM_PERIOD_NOISE,
    STREAM_PERIOD_SENSOR,
    process_noise,
    sensor_noise,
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
    if method == "fast" and plant.name == "fe":
        return _fe_pulse(plant, steps, impulse, disturbances)
    if method == "fast" and plant.name == "mujoco":
        return _mujoco_pulse(plant, steps, impulse, disturbances)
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


def _fe_pulse(plant, steps: int, impulse: float, disturbances: np.ndarray | None) -> np.ndarray:
    """:func:`pulse_response` on the FE plant: from rest, the tip deflection
    after period k is Σ_l m_(k−l) · w_l with the Markov parameters
    m_i = e_tip Φⁱ [c_τ, c_w] and the loads w_l (the impulse in w_0)."""
    phi, c_tau, c_w = plant.period_map()
    model, L = plant.model, plant.params.L
    e_tip = np.eye(3 * model.size)[model.tip_index]
    markov = markov_parameters(phi, e_tip, np.stack([c_tau, c_w], axis=1), steps)
    if disturbances is None:
        tip = impulse * markov[:, 0, 0]
    else:
        loads = np.array(disturbances, dtype=float)
        loads[0, 0] += impulse
        tip = convolve(markov, loads)[:, 0]
    if not np.all(np.isfinite(tip)):
        raise SimulationError("the pulse response is not finite: the plant diverged")
    return np.arctan2(tip, L)


def _mujoco_pulse(plant, steps: int, impulse: float, disturbances: np.ndarray | None) -> np.ndarray:
    """:func:`pulse_response` on MuJoCo: the pulse period stepped, the rest
    through ``mujoco.rollout`` (without noise) or one ``mj_step`` call per
    period (the beam load's direction follows the hub)."""
    import mujoco  # here: FE-only work never loads MuJoCo (0.3 s)

    from mjsat.plants.mujoco import rollout_mujoco

    signal = np.empty(steps)
    first = np.zeros((1, 2)) if disturbances is None else np.array(disturbances[:1], float)
    first[0, 0] += impulse
    plant.hold(0.0, 1, first)
    theta, _, tip = plant.hub_and_tip()
    signal[0] = tip - theta
    if disturbances is not None:
        for k in range(1, steps):
            plant.hold(0.0, 1, disturbances[k : k + 1])
            theta, _, tip = plant.hub_and_tip()
            signal[k] = tip - theta
        return signal
    if steps > 1:
        m, d = plant.model, plant.data
        kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, state, kind)
        states = rollout_mujoco(m, state[None], np.zeros((1, steps - 1)), plant.nstep)[0]
        for k, x in enumerate(states, 1):
            mujoco.mj_setState(m, d, x, kind)
            theta, _, tip = plant.hub_and_tip()
            signal[k] = tip - theta
    return signal


def _sensed_elastic_error(sensor: np.ndarray, steps: int) -> np.ndarray:
    """The measured elastic tip angle's error after each of ``steps``
    control periods [rad]."""
    after = sensor[1 : steps + 1]
    return after[:, SENSED.index("tip_angle")] - after[:, SENSED.index("hub_angle")]
