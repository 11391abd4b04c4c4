"""DeePC's offline data: a PD law tracking several desired angles, plus a
dither, and a report of its ranks (paper, Sec. III-A, IV-A).  The data type
and the Hankel and persistency-of-excitation checks DeePC itself needs live
in :mod:`mjsat.control.hankel`, which knows nothing of plants.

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
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from mjsat.control.hankel import RANK_RTOL, Dataset, hankel, hold_steps, numerical_rank
from mjsat.control.pd import PD
from mjsat.errors import ParameterError, SimulationError
from mjsat.loop import ProgressObserver, drive
from mjsat.params import Params
from mjsat.plants import make_plant
from mjsat.plants.base import Measurement, Plant
from mjsat.scenarios import (STREAM_DATA, STREAM_DATA_NOISE, STREAM_PERIOD_NOISE,
                             make_scenario, process_noise)
from mjsat.spec import DataSpec, RunSpec

#: Default design of the collection run (see the module docstring).
SAMPLES = DataSpec.samples
ANGLES = DataSpec().angles
DWELL = DataSpec().dwell
DITHER = DataSpec.dither

#: Samples of the DeePC horizon that span one period of the first mode
#: under ``sample_period="auto"``.
AUTO_HORIZON = 20

#: Collected data sets kept per process (each about 64 kB at T = 4000).
CACHE_SIZE = 32


def excitation_report(data: Dataset, depth: int, state_dim: int | None = None,
                      rtol: float = RANK_RTOL) -> dict:
    """Ranks of the data's Hankel matrices for DeePC of depth L = ``depth``.

    Returns rank H_L(u) (needed: L), rank [H_L(u); H_L(y)] against the
    fundamental lemma's m·L + n (capped by the 2L rows) when the state
    dimension n is given, and whether u is exciting of order L + n.
    """
    Hu, Hy = hankel(data.u, depth), hankel(data.y, depth)
    report = {"depth": depth, "rank_u": numerical_rank(Hu, rtol), "rank_u_needed": depth,
              "rank_uy": numerical_rank(np.vstack([Hu, Hy]), rtol), "rows": 2 * depth,
              "columns": Hu.shape[1], "rtol": rtol}
    if state_dim is not None:
        report["state_dim"] = state_dim
        report["rank_uy_lemma"] = min(depth + state_dim, 2 * depth)
        order = depth + state_dim
        if data.u.size >= 2 * order - 1:
            report["rank_u_order_L_plus_n"] = numerical_rank(hankel(data.u, order), rtol)
            report["order_L_plus_n"] = order
    return report


def setpoint_schedule(count: int, sample_period: float, rng: np.random.Generator,
                      angles: tuple[float, float] = ANGLES,
                      dwell: tuple[float, float] = DWELL) -> np.ndarray:
    """Piecewise-constant desired angles [rad], one per sample: values
    uniform in ``angles``, each held for a uniform time in ``dwell`` [s]."""
    out = np.empty(count)
    k = 0
    while k < count:
        length = max(1, int(round(rng.uniform(*dwell) / sample_period)))
        out[k:k + length] = rng.uniform(*angles)
        k += length
    return out


def dominant_period(plant: Plant, duration: float = 300.0, impulse: float = 10.0,
                    disturbances: np.ndarray | None = None) -> float:
    """The period [s] of the strongest oscillation of the elastic tip angle
    (tip angle − hub angle) after a hub torque pulse of ``impulse`` N·m over
    one control period, from the plant at rest: the peak of a Hann-windowed,
    8× zero-padded FFT over ``duration`` [s].  A data-driven estimate of the
    first flexible mode's period (the plant is reset here)."""
    dt = plant.params.control_dt
    steps = int(round(duration / dt))
    plant.reset()
    signal = np.empty(steps)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        signal[k] = after.tip_angle - after.hub_angle

    drive(plant, lambda meas, reference: 0.0, steps, impulse=impulse,
          disturbances=disturbances, observers=[record])
    signal = (signal - signal.mean()) * np.hanning(steps)
    spectrum = np.abs(np.fft.rfft(signal, 8 * steps))
    freqs = np.fft.rfftfreq(8 * steps, dt)
    peak = int(np.argmax(spectrum[1:])) + 1
    return float(1.0 / freqs[peak])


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


def collect(plant: Plant, spec: DataSpec | None = None, hold: int = 1, seed: int = 0,
            disturbances: np.ndarray | None = None,
            progress: Callable[[int, int], None] | None = None) -> Dataset:
    """Run the PD law with a dither on ``plant`` (reset here, at rest) and
    record ``spec.samples`` input/output pairs, one per ``hold`` control
    periods.

    Args:
        spec: The collection's design (:class:`mjsat.spec.DataSpec`; its
            ``source`` and ``pulse_duration`` are not used here).
        seed: Seed of the setpoints and the dither.
        disturbances: Optional (samples·hold, 2) process noise (hub torque
            [N·m], beam load [N/m]) per control period.
        progress: Called as ``progress(k, samples·hold)`` per control period.
    """
    spec = spec or DataSpec()
    if isinstance(hold, bool) or not isinstance(hold, (int, np.integer)) or hold < 1:
        raise ParameterError(f"hold={hold!r} must be an integer >= 1 (control periods)")
    samples, steps = spec.samples, spec.samples * hold
    if disturbances is not None and np.shape(disturbances) != (steps, 2):
        raise ParameterError(f"disturbances of shape {np.shape(disturbances)} do not match "
                             f"({steps}, 2)")
    rng = np.random.default_rng(seed)
    period = hold * plant.params.control_dt
    targets = setpoint_schedule(samples, period, rng, spec.angles, spec.dwell)
    noise = spec.dither * rng.standard_normal(samples)
    u, y = np.empty(samples), np.empty(samples)

    def record(k: int, before: Measurement, torque: float, after: Measurement) -> None:
        if (k + 1) % hold == 0:
            u[k // hold], y[k // hold] = torque, after.tip_angle

    observers = [record] + ([ProgressObserver(progress, steps)] if progress else [])
    plant.reset()
    drive(plant, DitheredPD(PD(spec.kp, spec.kd), targets, noise, hold), steps,
          disturbances=disturbances, observers=observers, check=False)
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise SimulationError("collected data are not finite: the PD loop diverged")
    settings = {"samples": int(samples), "hold": int(hold), "seed": int(seed),
                "kp": spec.kp, "kd": spec.kd, "angles": list(spec.angles),
                "dwell": list(spec.dwell), "dither": spec.dither,
                "noisy": disturbances is not None, "plant": plant.name,
                "params": plant.params.to_dict()}
    return Dataset(u, y, period, settings)


# -- DeePC's data for a run -------------------------------------------------------
def data_params(spec: RunSpec) -> tuple[Params, bool]:
    """(parameters, noisy) of the plant DeePC's data come from: the plant
    DeePC controls, in the scenario's environment (``own``), or the
    nominal plant without noise (``nominal``)."""
    scenario = make_scenario(spec.scenario, spec.params)
    if spec.data.source == "own":
        return scenario.plant_params, scenario.noisy
    return scenario.assumed_params, False


def deepc_data(spec: RunSpec) -> Dataset:
    """DeePC's data for the DeePC run ``spec``, sampled every
    ``spec.config.sample_period`` [s] (``auto``: :func:`auto_sample_period`);
    collected once per process for the same plant, parameters, noise, seed
    and data spec (an LRU cache of :data:`CACHE_SIZE` sets)."""
    params, noisy = data_params(spec)
    period = spec.config.sample_period
    if period == "auto":
        period = auto_sample_period(spec.plant, params, noisy, spec.seed,
                                    spec.data.pulse_duration)
    hold = hold_steps(period, params.control_dt)
    return _collected(spec.plant, params, noisy, hold, spec.seed, spec.data)


@functools.lru_cache(maxsize=CACHE_SIZE)
def _collected(plant: str, params: Params, noisy: bool, hold: int, seed: int,
               spec: DataSpec) -> Dataset:
    steps = spec.samples * hold
    dist = process_noise(steps, seed, STREAM_DATA_NOISE) if noisy else None
    return collect(make_plant(plant, params), spec, hold=hold, seed=data_seed(seed),
                   disturbances=dist)


@functools.lru_cache(maxsize=CACHE_SIZE)
def auto_sample_period(plant: str, params: Params, noisy: bool, seed: int,
                       duration: float = DataSpec.pulse_duration) -> float:
    """DeePC's sampling period [s] by a data-driven rule: the dominant
    oscillation period of a pulse response (:func:`dominant_period`, on the
    plant, with the scenario's noise) divided by AUTO_HORIZON, rounded to a
    whole number (>= 1) of control periods."""
    steps = max(1, int(round(duration / params.control_dt)))
    dist = process_noise(steps, seed, STREAM_PERIOD_NOISE) if noisy else None
    period = dominant_period(make_plant(plant, params), duration, disturbances=dist)
    hold = max(1, int(round(period / AUTO_HORIZON / params.control_dt)))
    return hold * params.control_dt


def data_seed(seed: int) -> int:
    """The data collection's own seed, derived from the run's (stream 2)."""
    return int(np.random.default_rng([seed, STREAM_DATA]).integers(2**31))
