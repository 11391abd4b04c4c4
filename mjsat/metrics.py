"""Scores of a run: the paper's cost, settling time, overshoot, peaks.

Conventions (the paper's): cost Σ_k [Q (y_k − r_k)² + R τ_k²] on the control
grid (0.05 s by default) with y the tip angle; settling time after the last
time |y − r| exceeds 2 % of the step |r − y_0|, ``None`` where the run ends
outside that band.  :func:`cost` scores a batched run per episode; the
others take one run (a batch's :meth:`~mjsat.trajectory.Trajectory.episode`).
"""

from __future__ import annotations

from typing import Any, overload

import numpy as np

from mjsat.trajectory import Trajectory

COST_Q = 1000.0
COST_R = 0.25e-3
SETTLING_BAND = 0.02
#: Window at the end of a run over which the residual vibration is measured [s].
TAIL_WINDOW = 30.0
#: Flexible modes whose residual energy a run reports (the first three hold
#: nearly all of a slew's elastic energy; the fourth is near the control
#: grid's Nyquist rate on the stiffer plants of the robustness box).
MODAL_MODES = 3


@overload
def cost(traj: Trajectory, q: float = ..., r: float = ..., output: str = ...) -> float: ...
@overload
def cost(traj: Any, q: float = ..., r: float = ..., output: str = ...) -> float | np.ndarray: ...


def cost(
    traj: Any, q: float = COST_Q, r: float = COST_R, output: str = "tip_angle"
) -> float | np.ndarray:
    """Σ_k [q (y_k − r_k)² + r τ_k²]; y = ``output`` [rad], τ [N·m].

    ``traj`` is a :class:`Trajectory` (or anything with its fields): a
    float for one run, one cost per episode, shape (B,), for a batched run.
    """
    e = getattr(traj, output) - traj.reference
    total = q * np.sum(e**2, axis=-1) + r * np.sum(traj.torque**2, axis=-1)
    return float(total) if np.ndim(total) == 0 else total


def settling_time(
    traj: Trajectory, output: str = "tip_angle", band: float = SETTLING_BAND
) -> float | None:
    """When y entered the band for good [s]: the first grid time after the
    last sample with |y − r| > ``band`` · |r − y_0| (so it lags the last
    exit by at most one control period); 0 if y never leaves the band and
    ``None`` if it is outside the band at the end of the run.

    Where r = y_0 (no step: a regulation run, e.g. after an impulse) the
    band is ``band`` times the largest excursion max |y − r| instead.
    """
    y, ref, t = getattr(traj, output), traj.reference, traj.time
    error = np.abs(y - ref)
    scale = abs(ref[-1] - y[0]) or float(np.max(error))
    if scale == 0.0:
        return 0.0
    outside = np.flatnonzero(error > band * scale)
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(y) - 1:
        return None
    return float(t[outside[-1] + 1])


def overshoot(traj: Trajectory, output: str = "tip_angle") -> float:
    """Largest excursion past the final reference, as a fraction of the step
    [-] (0 when y never passes the reference)."""
    y, ref = getattr(traj, output), traj.reference[-1]
    step = ref - y[0]
    if step == 0.0:
        return 0.0
    return float(max(0.0, np.max((y - ref) / step)))


def tail_rms(traj: Trajectory, name: str, window: float = TAIL_WINDOW) -> float:
    """RMS of ``traj.<name>`` over the last ``window`` [s] of the run (the
    whole run if it is shorter): the residual vibration the paper's cost,
    which weighs only the tip angle and the torque, does not see.  In the
    signal's units ([m] for tip_deflection, [N·m] for torque)."""
    values = np.asarray(getattr(traj, name))
    count = max(1, int(round(window / traj.params.control_dt)))
    tail = values[-count:]
    return float(np.sqrt(np.mean(tail**2)))


def modal_coordinates(traj: Trajectory, count: int = MODAL_MODES) -> np.ndarray:
    """(K, count) coordinates q_i [√kg·m] of the first ``count`` flexible
    modes of the plant's parameters (:func:`mjsat.modal.mode_shapes`) at
    every recorded step.

    The beam points are taken into the hub frame, where the appendage's
    deflection y(x) is measured from the hub's axis, and projected on the
    mass-normalized shapes: q_i = ∫₀ᴸ ρ W_i y dx (Simpson's rule on the
    recorded points, taken at equal arc length).  The rigid rotation x θ adds
    nothing: it is orthogonal to the flexible modes in the kinetic inner
    product, and y'(0) = 0 (the appendage is clamped to the hub).
    """
    from scipy.integrate import simpson

    from mjsat.modal import mode_shapes

    params = traj.params
    points = np.asarray(traj.beam_points)
    theta = np.asarray(traj.hub_angle)[:, None]
    local = -np.sin(theta) * points[:, :, 0] + np.cos(theta) * points[:, :, 1]
    x = np.linspace(0.0, params.L, points.shape[1])
    shapes = mode_shapes(params, x, count)
    return params.rho * simpson(local[:, None, :] * shapes[None, :, :], x=x, axis=-1)


def modal_energy_tail(
    traj: Trajectory, count: int = MODAL_MODES, window: float = TAIL_WINDOW
) -> list[float]:
    """Mean energy [J] of each of the first ``count`` flexible modes over the
    last ``window`` [s]: E_i = ½ (q̇_i² + ω_i² q_i²), with ω_i the plant's
    analytic frequencies (:func:`mjsat.modal.frequencies`) and q̇_i by central
    differences on the control grid, scaled by ω_i Δt / sin(ω_i Δt): exact
    for a mode vibrating at its own frequency (the plain difference is low
    by (ω_i Δt)²/6 in amplitude, 1.5 % for the third mode of the paper's
    plant, ω_3 = 6.07 rad/s, at Δt = 0.05 s).  It is the residual vibration
    the cost does not weigh, mode by mode.
    """
    from mjsat.modal import frequencies

    dt = traj.params.control_dt
    q = modal_coordinates(traj, count)
    steps = max(3, int(round(window / dt)) + 1)
    tail = q[-steps:]
    rate = (tail[2:] - tail[:-2]) / (2.0 * dt)
    omega = frequencies(traj.params, count)
    rate *= omega * dt / np.sin(np.minimum(omega * dt, 3.0))
    energy = 0.5 * (rate**2 + (omega * tail[1:-1]) ** 2)
    return [float(e) for e in np.mean(energy, axis=0)]


def summary(traj: Trajectory) -> dict[str, float | list[float] | None]:
    """The metrics ``mjsat run --json`` prints."""
    return {
        "cost": cost(traj),
        "settling_time": settling_time(traj),
        "overshoot": overshoot(traj),
        "max_torque": float(np.max(np.abs(traj.torque))),
        "max_tip_deflection": float(np.max(np.abs(traj.tip_deflection))),
        "final_error": float(traj.tip_angle[-1] - traj.reference[-1]),
        "hub_settling_time": settling_time(traj, output="hub_angle"),
        "hub_overshoot": overshoot(traj, output="hub_angle"),
        "tip_rms_tail": tail_rms(traj, "tip_deflection"),
        "torque_rms_tail": tail_rms(traj, "torque"),
        "modal_energy_tail": modal_energy_tail(traj),
    }
