"""DeePC's offline data: a PD law tracking several desired angles, plus a
dither, run on a plant (paper, Sec. III-A, IV-A).  The data type lives in
:mod:`mjsat.control.hankel`; which plant and design a run's data come from,
and the process's cache of them, in :mod:`mjsat.datapolicy`.

Conventions:

- One *sample* is ``hold`` control periods long (the DeePC sampling
  period); the input u_j is held over sample j.
- y_j is the tip angle measured at the *end* of sample j, i.e. the first
  measurement the input u_j has influenced.  In closed loop the latest
  measurement then belongs to the past (y_ini) and nothing measured is
  thrown away.

The setpoints are piecewise constant, drawn uniformly in ``angles`` [rad]
and held for a uniform random ``dwell`` [s]; the dither is white Gaussian
with standard deviation ``dither`` [N·m], added to the PD torque.  Both come
from ``numpy.random.default_rng(seed)``: same seed, same data, bit for bit.

Two ways to the same samples (``method``, :data:`mjsat.spec.COLLECTION_METHODS`):
``step`` drives the plant one control period at a time through
:func:`mjsat.loop.drive`, the reference; ``fast`` (the default) holds each
sample's torque with the plant's :meth:`~mjsat.plants.base.Plant.hold` and
reads :meth:`~mjsat.plants.base.Plant.hub_and_tip`.  On the FE plant, linear
and time invariant, a sample is the affine map x' = Φʰ x + τ c_h (+ the
noise's Σ Φ^(h−1−i) (w_τ,i c_τ + w_q,i c_w)) of its
:meth:`~mjsat.plants.base.Plant.held_map`: one matrix-vector product per
sample instead of ``hold`` plant steps and Measurements (the same data to
round-off, ~1e-15; tests/test_datacollect.py), and without noise or torque
limit one convolution for all samples (:mod:`mjsat.lti`).  On MuJoCo a
sample is one ``mj_step`` call of hold·substeps physics steps (one per
control period with noise) and one kinematics pass; the physics is the
same, step for step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsat.control.hankel import Dataset
from mjsat.control.pd import PD, pd_torque
from mjsat.errors import ParameterError, SimulationError, check_choice, check_integer
from mjsat.loop import ProgressObserver, drive
from mjsat.lti import convolve, markov_parameters
from mjsat.plants.base import HeldMap, Measurement, Plant
from mjsat.scenarios import signal_errors
from mjsat.spec import COLLECTION_METHODS, DataSpec


def setpoint_schedule(
    count: int,
    sample_period: float,
    rng: np.random.Generator,
    angles: tuple[float, float] = DataSpec.angles,
    dwell: tuple[float, float] = DataSpec.dwell,
) -> np.ndarray:
    """Piecewise-constant desired angles [rad], one per sample: values
    uniform in ``angles``, each held for a uniform time in ``dwell`` [s]."""
    out = np.empty(count)
    k = 0
    while k < count:
        length = max(1, int(round(rng.uniform(*dwell) / sample_period)))
        out[k : k + length] = rng.uniform(*angles)
        k += length
    return out


@dataclasses.dataclass(frozen=True)
class _Design:
    """One collection run as the paths take it.

    Attributes:
        targets: Setpoint of each sample [rad].
        dither: Torque added to the PD law's in each sample [N·m] (the
            sensor errors' share included).
        hold: Control periods per sample.
        kp: Proportional gain [N·m/rad].
        kd: Derivative gain [N·m·s/rad].
        disturbances: Optional (samples·hold, 2) process noise per period.
        progress: Optional ``progress(k, samples·hold)`` callback.
    """

    targets: np.ndarray
    dither: np.ndarray
    hold: int
    kp: float
    kd: float
    disturbances: np.ndarray | None
    progress: Callable[[int, int], None] | None


class DitheredPD:
    """The collection policy: the PD law tracking one setpoint per sample
    plus that sample's dither [N·m], held for ``hold`` control periods."""

    name = "pd"

    def __init__(self, pd: PD, targets: np.ndarray, dither: np.ndarray, hold: int) -> None:
        self.pd, self.targets, self.dither, self.hold = pd, targets, dither, hold
        self._k = 0
        self._torque = 0.0

    def __call__(self, measurement: Measurement, reference: float) -> float:
        k = self._k
        self._k += 1
        if k % self.hold == 0:
            j = k // self.hold
            self._torque = self.pd(measurement, self.targets[j]) + self.dither[j]
        return self._torque


def collect(
    plant: Plant,
    spec: DataSpec | None = None,
    hold: int = 1,
    seed: int = 0,
    disturbances: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
    method: str = "fast",
    sensor: np.ndarray | None = None,
) -> Dataset:
    """Run the PD law with a dither on ``plant`` (reset here, at rest) and
    record ``spec.samples`` input/output pairs, one per ``hold`` control
    periods; the inputs are the torques the actuator applied (saturated at
    the plant's ``torque_limit``, if any).

    Args:
        spec: The collection's design (:class:`mjsat.spec.DataSpec`; its
            ``source`` and ``pulse_duration`` are not used here).
        seed: Seed of the setpoints and the dither.
        disturbances: Optional (samples·hold, 2) process noise (hub torque
            [N·m], beam load [N/m]) per control period.
        progress: Called as ``progress(k, samples·hold)`` per control period
            (per sample on the fast path).
        method: ``fast`` or ``step`` (module docstring); the fast FE path
            leaves the plant where it was reset.
        sensor: Optional (samples·hold + 1, 6) measurement errors
            (:func:`mjsat.scenarios.sensor_noise`), row k on the measurement
            of control step k: the PD law and the recorded outputs see the
            measured signals.  The law is linear, so its errors are an extra
            dither, −kp e_θ − kd e_θt, and the outputs' the tip-angle
            errors at the samples' ends (tests/test_sensors.py checks this
            against the sensed step-by-step loop).
    """
    spec = spec or DataSpec()
    check_choice("collection method", method, COLLECTION_METHODS)
    _check_design(spec, hold, disturbances)
    samples, steps = spec.samples, spec.samples * hold
    rng = np.random.default_rng(seed)
    period = hold * plant.params.control_dt
    targets = setpoint_schedule(samples, period, rng, spec.angles, spec.dwell)
    noise = spec.dither * rng.standard_normal(samples)
    if sensor is not None:
        noise = noise + _sensed_pd_error(sensor, samples, hold, spec.kp, spec.kd)
    plant.reset()
    design = _Design(targets, noise, hold, spec.kp, spec.kd, disturbances, progress)
    if method == "step":
        u, y = _step_collect(plant, design)
    else:
        u, y = _fast_collect(plant, design)
    if sensor is not None:
        y = y + signal_errors(sensor[hold : steps + 1 : hold], "tip_angle")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise SimulationError("collected data are not finite: the PD loop diverged")
    settings = _settings(plant, spec, hold, seed, disturbances is not None, sensor is not None)
    return Dataset(u, y, period, settings)


def _check_design(spec: DataSpec, hold: int, disturbances: np.ndarray | None) -> None:
    """ParameterErrors for a bad ``hold`` or a noise array of the wrong shape."""
    check_integer("hold", hold, 1, "control periods")
    steps = spec.samples * hold
    if disturbances is not None and np.shape(disturbances) != (steps, 2):
        raise ParameterError(
            f"disturbances of shape {np.shape(disturbances)} do not match ({steps}, 2)"
        )


def _sensed_pd_error(
    sensor: np.ndarray, samples: int, hold: int, kp: float, kd: float
) -> np.ndarray:
    """The collection PD law's torque error [N·m] at each sample's start from
    the measurement errors: −kp e_θ − kd e_θt (the law feeds back the hub)."""
    starts = sensor[0 : samples * hold : hold]
    hub, rate = signal_errors(starts, "hub_angle"), signal_errors(starts, "hub_rate")
    return pd_torque(kp, kd, hub, 0.0, rate)


def _settings(
    plant: Plant, spec: DataSpec, hold: int, seed: int, noisy: bool, sensed: bool
) -> dict:
    """How a data set was made (JSON-serializable)."""
    settings = {
        "samples": int(spec.samples),
        "hold": int(hold),
        "seed": int(seed),
        "kp": spec.kp,
        "kd": spec.kd,
        "angles": list(spec.angles),
        "dwell": list(spec.dwell),
        "dither": spec.dither,
        "noisy": noisy,
        "sensed": sensed,
        "plant": plant.name,
        "params": plant.params.to_dict(),
    }
    if plant.torque_limit is not None:
        settings["torque_limit"] = plant.torque_limit
    return settings


def _step_collect(plant: Plant, design: _Design) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` through the driver, one period at a time."""
    hold, progress, samples = design.hold, design.progress, design.targets.size
    u, y = np.empty(samples), np.empty(samples)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        if (k + 1) % hold == 0:
            u[k // hold], y[k // hold] = torque, after.tip_angle

    steps = samples * hold
    observers = [record] + ([ProgressObserver(progress, steps)] if progress else [])
    drive(
        plant,
        DitheredPD(PD(design.kp, design.kd), design.targets, design.dither, hold),
        steps,
        disturbances=design.disturbances,
        observers=observers,
        check=False,
    )
    return u, y


def _fast_collect(plant: Plant, design: _Design) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` through the plant's own fast paths: one
    convolution for a linear plant's linear loop (:func:`_linear_collect`),
    else one :meth:`~mjsat.plants.base.Plant.hold` per sample."""
    linear = plant.held_map(design.hold)
    if (
        linear is not None
        and design.disturbances is None
        and plant.torque_limit is None
        and design.progress is None
    ):
        return _linear_collect(linear, design)
    return _held_collect(plant, design)


def _held_collect(plant: Plant, design: _Design) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect`, one ``hold`` call per sample."""
    hold, disturbances, samples = design.hold, design.disturbances, design.targets.size
    u, y = np.empty(samples), np.empty(samples)
    theta, rate, _ = plant.hub_and_tip()
    for j in range(samples):
        tau = pd_torque(design.kp, design.kd, theta, design.targets[j], rate)
        tau += design.dither[j]
        block = None if disturbances is None else disturbances[j * hold : (j + 1) * hold]
        plant.hold(tau, hold, block)
        theta, rate, y[j] = plant.hub_and_tip()
        u[j] = plant.actuator_torque(tau)
        if design.progress is not None:
            design.progress((j + 1) * hold, samples * hold)
    return u, y


def _linear_collect(held: HeldMap, design: _Design) -> tuple[np.ndarray, np.ndarray]:
    """(u, y) of :func:`collect` on a linear plant at rest, without noise or
    torque limit: the PD loop is then linear, x_(j+1) = (Φʰ + c_h k) x_j +
    c_h v_j with the feedback row k (−kp on θ, −kd on θ_t) and v_j = kp θ_d,j
    + the dither, from x_0 = 0; its outputs are convolutions of v with the
    loop's Markov parameters, for all samples at once."""
    kp, kd = design.kp, design.kd
    hub, hub_rate, tip = held.outputs
    # The PD law's state feedback: pd_torque with θ_d = 0 as a row of the state.
    feedback = -kp * hub - kd * hub_rate
    closed = held.phi + np.outer(held.torque, feedback)
    outputs = np.stack([feedback, hub, tip])
    v = kp * design.targets + design.dither
    # Row r of x_(j+1) is Σ_(l ≤ j) r A^(j−l) c_h v_l.
    after = convolve(markov_parameters(closed, outputs, held.torque, v.size), v[:, None])
    u = v.copy()
    u[1:] += after[:-1, 0]
    return u, after[:, 1] + np.arctan2(after[:, 2], held.length)
