"""Analytic natural frequencies of the hub-beam system.

The total deflection w(x, t) = x θ(t) + y(x, t) of the appendage obeys
ρ w_tt + EI w_xxxx = 0 with W(0) = 0, the hub balance −J ω² W'(0) = EI W''(0)
and a free tip, W''(L) = W'''(L) = 0.  With W'''' = β⁴ W and
ω² = EI β⁴ / ρ, the non-trivial solutions satisfy det C(βL) = 0 for the
3 × 3 matrix of :func:`characteristic`.  Its limits are the clamped-free
cantilever (J → ∞) and the pinned-free beam (J → 0).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from mjsat.errors import ParameterError
from mjsat.params import Params


def characteristic(b: float, mu: float) -> float:
    """The characteristic function of the hub-beam, zero at its modes.

    With W = A sin βx + C sinh βx + D (cosh βx − cos βx) (W(0) = 0) the hub
    balance and the free tip give a 3 × 3 system whose determinant is
    −μb³(1 + cos b cosh b) + (cos b sinh b − sin b cosh b).  Divided by
    −cosh b (to stay O(1): no cancellation of exponentially large terms) and
    by 1 + μb³ (so that both limits stay well scaled), it is

        [μb³ (cos b + sech b) + sin b − cos b tanh b] / (1 + μb³),

    whose limits are cos b cosh b = −1 (clamped-free, μ → ∞) and
    tan b = tanh b (pinned-free, μ → 0).

    Args:
        b: Dimensionless wavenumber βL [-].
        mu: Inertia ratio J / (ρ L³) [-].
    """
    g = mu * b**3
    with np.errstate(over="ignore"):  # cosh b overflows past b ≈ 710: sech b is then 0
        return float(
            (g * (np.cos(b) + 1.0 / np.cosh(b)) + np.sin(b) - np.cos(b) * np.tanh(b)) / (1.0 + g)
        )


def wavenumbers(params: Params, count: int = 4) -> np.ndarray:
    """The first ``count`` flexible-mode wavenumbers βL [-], ascending."""
    check_count(count)
    mu = params.J / (params.rho * params.L**3)
    roots: list[float] = []
    # The n-th root lies below (n + 1) π; scan finely enough to separate roots.
    grid = np.linspace(1e-3, (count + 2) * np.pi, 200 * (count + 2))
    values = np.array([characteristic(b, mu) for b in grid])
    for lo, hi, flo, fhi in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if flo == 0.0:
            roots.append(float(lo))
        elif flo * fhi < 0.0:
            roots.append(brentq(characteristic, lo, hi, args=(mu,), xtol=1e-14))
        if len(roots) == count:
            break
    return np.array(roots)


def frequencies(params: Params, count: int = 4) -> np.ndarray:
    """The first ``count`` flexible natural frequencies ω in [rad/s],
    ascending; the rigid-body mode (ω = 0) is excluded."""
    b = wavenumbers(params, count)
    return b**2 * np.sqrt(params.EI / (params.rho * params.L**4))


def check_count(count: int, available: int | None = None) -> None:
    """A ParameterError unless ``count`` is a positive integer, no larger
    than the ``available`` modes of a discrete model."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ParameterError(f"count={count!r} must be a positive integer")
    if available is not None and count > available:
        raise ParameterError(
            f"count={count!r} exceeds the {available} flexible modes of this model (raise segments)"
        )


def mode_shapes(params: Params, x: np.ndarray, count: int = 3) -> np.ndarray:
    """The first ``count`` flexible mode shapes W_i of the hub-beam at the
    points ``x`` [m] along the appendage, mass-normalized: (count, len(x)).

    W = A sin βx + C sinh βx + D (cosh βx − cos βx) solves the beam equation
    with W(0) = 0; (A, C, D) span the null space of the hub balance and the
    free-tip conditions at each root of :func:`characteristic`.  The
    normalization is the system's kinetic inner product
    ⟨W, W⟩ = J W'(0)² + ∫₀ᴸ ρ W² dx = 1 [kg·m² per unit of the modal
    coordinate²], under which the flexible modes are orthogonal to each other
    and to the rigid rotation W_0 = x.  Signs are fixed so that W_i(L) > 0.
    """
    betas = wavenumbers(params, count) / params.L
    fine = np.linspace(0.0, params.L, 4001)
    shapes = np.empty((count, np.size(x)))
    for i, beta in enumerate(betas):
        coeffs = _mode_coefficients(params, float(beta))
        at_x, at_fine = _shape(coeffs, beta, np.asarray(x)), _shape(coeffs, beta, fine)
        slope0 = beta * (coeffs[0] + coeffs[1])  # W'(0)
        norm = params.J * slope0**2 + params.rho * _simpson(at_fine**2, fine)
        sign = 1.0 if _shape(coeffs, beta, np.array([params.L]))[0] > 0 else -1.0
        shapes[i] = sign * at_x / np.sqrt(norm)
    return shapes


def _mode_coefficients(params: Params, beta: float) -> np.ndarray:
    """(A, C, D) of the mode of wavenumber ``beta`` [1/m]: the null vector of
    [hub balance; W''(L) = 0; W'''(L) = 0] (hub balance −J ω² W'(0) =
    EI W''(0) with ω² = EI β⁴/ρ, i.e. J β³ (A + C) / ρ + 2 D = 0)."""
    b = beta * params.L
    s, c, sh, ch = np.sin(b), np.cos(b), np.sinh(b), np.cosh(b)
    g = params.J * beta**3 / params.rho
    rows = np.array(
        [
            [g, g, 2.0],
            [-s, sh, ch + c],
            [-c, ch, sh - s],
        ]
    )
    rows[1:] /= ch  # the tip rows grow as cosh b: scaled to O(1)
    return np.linalg.svd(rows)[2][-1]


def _shape(coeffs: np.ndarray, beta: float, x: np.ndarray) -> np.ndarray:
    a, c, d = coeffs
    bx = beta * x
    return a * np.sin(bx) + c * np.sinh(bx) + d * (np.cosh(bx) - np.cos(bx))


def _simpson(values: np.ndarray, x: np.ndarray) -> float:
    """Simpson's rule on an odd number of equally spaced points."""
    from scipy.integrate import simpson

    return float(simpson(values, x=x))
