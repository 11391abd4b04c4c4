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

from typing import Callable

import numpy as np

from mjsat.control.hankel import RANK_RTOL, Dataset, hankel, numerical_rank
from mjsat.control.pd import KD, KP, PD
from mjsat.errors import ParameterError, SimulationError
from mjsat.plants.base import Disturbance, Plant

#: Default design of the collection run (see the module docstring).
SAMPLES = 4000
ANGLES = (-0.1, 0.2)
DWELL = (15.0, 45.0)
DITHER = 0.5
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
    meas = plant.reset()
    signal = np.empty(steps)
    for k in range(steps):
        dist = None if disturbances is None else Disturbance(*disturbances[k])
        meas = plant.step(impulse if k == 0 else 0.0, dist)
        signal[k] = meas.tip_angle - meas.hub_angle
    signal = (signal - signal.mean()) * np.hanning(steps)
    spectrum = np.abs(np.fft.rfft(signal, 8 * steps))
    freqs = np.fft.rfftfreq(8 * steps, dt)
    peak = int(np.argmax(spectrum[1:])) + 1
    return float(1.0 / freqs[peak])


def collect(plant: Plant, samples: int = SAMPLES, hold: int = 1, seed: int = 0,
            kp: float = KP, kd: float = KD, angles: tuple[float, float] = ANGLES,
            dwell: tuple[float, float] = DWELL, dither: float = DITHER,
            disturbances: np.ndarray | None = None,
            progress: Callable[[int, int], None] | None = None) -> Dataset:
    """Run the PD law with a dither on ``plant`` (reset here, at rest) and
    record ``samples`` input/output pairs, one per ``hold`` control periods.

    Args:
        disturbances: Optional (samples·hold, 2) process noise (hub torque
            [N·m], beam load [N/m]) per control period.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ParameterError(f"samples={samples!r} must be an integer >= 2")
    if isinstance(hold, bool) or not isinstance(hold, (int, np.integer)) or hold < 1:
        raise ParameterError(f"hold={hold!r} must be an integer >= 1 (control periods)")
    if not dither >= 0:
        raise ParameterError(f"dither={dither!r} must be >= 0 (N·m)")
    steps = samples * hold
    if disturbances is not None and np.shape(disturbances) != (steps, 2):
        raise ParameterError(f"disturbances of shape {np.shape(disturbances)} do not match "
                             f"({steps}, 2)")
    rng = np.random.default_rng(seed)
    period = hold * plant.params.control_dt
    targets = setpoint_schedule(samples, period, rng, angles, dwell)
    noise = dither * rng.standard_normal(samples)
    pd = PD(kp, kd)
    u, y = np.empty(samples), np.empty(samples)
    meas = plant.reset()
    for j in range(samples):
        u[j] = pd(meas, targets[j]) + noise[j]
        for i in range(hold):
            k = j * hold + i
            dist = None if disturbances is None else Disturbance(*disturbances[k])
            meas = plant.step(u[j], dist)
        y[j] = meas.tip_angle
        if progress is not None:
            progress(j + 1, samples)
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise SimulationError("collected data are not finite: the PD loop diverged")
    settings = {"samples": int(samples), "hold": int(hold), "seed": int(seed), "kp": kp,
                "kd": kd, "angles": list(angles), "dwell": list(dwell), "dither": dither,
                "noisy": disturbances is not None, "plant": plant.name,
                "params": plant.params.to_dict()}
    return Dataset(u, y, period, settings)
