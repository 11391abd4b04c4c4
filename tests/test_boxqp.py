"""The bounded QP of MPC and SPC (mjsat.control.boxqp) against independent references:
optima built from their KKT conditions, OSQP solved tightly (eps 1e-10, polished),
scipy's bounded least squares (BVLS), and the KKT conditions checked directly.

Tolerances (kind 4 of tests/README.md, from the numerics): the active-set plans are exact
up to the round-off of one Cholesky solve, cond(H) ε times the step |u − u*| (≤ 1e-11 of
it here, cond(H) ≤ 1e4); the references are OSQP to its eps 1e-10 after polishing, and
BVLS to its own round-off. A wrong active set moves a plan by far more than 1e-6 of the
bounds' width.
"""

from __future__ import annotations

import numpy as np
import osqp
import pytest
import scipy.optimize
import scipy.sparse as sp

from mjsat.control import boxqp, lqg, mpc
from mjsat.control.boxqp import BoxQP
from mjsat.errors import ParameterError
from mjsat.linearize import modal_model
from mjsat.params import Params

TIGHT = {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 200000}


def spd(rng, n: int, cond: float) -> np.ndarray:
    """A random symmetric positive definite n × n matrix of condition number ``cond``."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    h = q @ np.diag(np.geomspace(1.0, cond, n)) @ q.T
    return 0.5 * (h + h.T)


def kkt_violation(H, target, u, lo, hi) -> float:
    """The largest break of the box QP's KKT conditions at u, relative to the gradient's
    scale ‖H‖∞ max(hi − lo, |u*|): stationarity on the free inputs, the gradient's sign
    at each bound (≥ 0 at lo, ≤ 0 at hi), and u inside the box."""
    z = H @ (u - target)
    at_lo, at_hi = u == lo, u == hi
    free = ~(at_lo | at_hi)
    worst = max(
        np.abs(z[free]).max(initial=0.0),
        (-z[at_lo]).max(initial=0.0),
        z[at_hi].max(initial=0.0),
    )
    scale = np.abs(H).sum(axis=1).max() * max(hi - lo, np.abs(target).max())
    outside = max(lo - u.min(), u.max() - hi, 0.0) / (hi - lo)
    return max(worst / scale, outside)


def osqp_reference(H, target, lo, hi) -> np.ndarray:
    n = H.shape[0]
    solver = osqp.OSQP()
    solver.setup(
        sp.triu(sp.csc_matrix(H), format="csc"),
        -(H @ target),
        sp.identity(n, format="csc"),
        np.full(n, lo),
        np.full(n, hi),
        verbose=False,
        **TIGHT,
    )
    res = solver.solve(raise_error=True)
    assert res.info.status == "solved"
    return res.x


def bvls_reference(H, target, lo, hi) -> np.ndarray:
    """½ (u − u*)ᵀ H (u − u*) = ½ ‖R (u − u*)‖², H = RᵀR: bounded least squares."""
    R = np.linalg.cholesky(H).T
    res = scipy.optimize.lsq_linear(R, R @ target, bounds=(lo, hi), method="bvls", tol=1e-14)
    assert res.success
    return res.x


def from_kkt(rng, H, lo, hi, degenerate: bool = False):
    """A u* whose bounded optimum is known: pick the optimum x (some inputs at lo, some
    at hi, the rest inside) and the gradient z (0 on the free inputs, ≥ 0 at lo, ≤ 0 at
    hi; with ``degenerate`` some bounded inputs get z = 0), then u* = x − H⁻¹ z."""
    n = H.shape[0]
    side = rng.integers(-1, 2, n)
    x = np.where(side < 0, lo, np.where(side > 0, hi, rng.uniform(lo, hi, n)))
    z = -side * rng.uniform(0.1, 2.0, n)
    if degenerate:
        z[rng.random(n) < 0.3] = 0.0
    return np.linalg.solve(H, -z) + x, x


@pytest.mark.parametrize("n", [1, 2, 5, 20, 60])
def test_random_plans_are_the_exact_optimum(n):
    rng = np.random.default_rng(n)
    for cond in (10.0, 1e4):
        H = spd(rng, n, cond)
        qp = BoxQP(H, (-1.0, 1.0))
        for size in (0.5, 3.0, 30.0):  # bounds inactive or few active, many, nearly all
            target = size * rng.standard_normal(n)
            u = qp.solve(target)
            assert kkt_violation(H, target, u, -1.0, 1.0) < 1e-12
            np.testing.assert_allclose(u, osqp_reference(H, target, -1.0, 1.0), atol=1e-8)
            np.testing.assert_allclose(u, bvls_reference(H, target, -1.0, 1.0), atol=1e-9)
        assert qp.stats.fallbacks == 0


@pytest.mark.parametrize("degenerate", [False, True])
def test_plans_equal_optima_built_from_their_kkt_conditions(degenerate):
    rng = np.random.default_rng(7)
    for n in (3, 10, 40, 100):
        H = spd(rng, n, 1e3)
        qp = BoxQP(H, (-0.5, 2.0))
        for _ in range(5):
            target, x = from_kkt(rng, H, -0.5, 2.0, degenerate)
            u = qp.solve(target)
            np.testing.assert_allclose(u, x, rtol=0, atol=1e-11 * np.abs(target - x).max())
            assert kkt_violation(H, target, u, -0.5, 2.0) < 1e-12
    assert qp.stats.fallbacks == 0


def test_mpc_hessian_with_bounds_active_and_inactive():
    design = lqg.design(modal_model(Params(), 2), mpc.MPCConfig())
    H, F = mpc.condensed(design, 100, "lqr")
    gain = np.linalg.solve(H, F)
    qp = BoxQP(H, (-0.5, 0.5))
    rng = np.random.default_rng(3)
    errors = [-0.1 * design.x_unit, -0.01 * design.x_unit]
    errors += [1e-3 * rng.standard_normal(design.x_unit.size) for _ in range(5)]
    for e in errors:
        target = -(gain @ e)
        u = qp.solve(target)
        assert kkt_violation(H, target, u, -0.5, 0.5) < 1e-12
        np.testing.assert_allclose(u, osqp_reference(H, target, -0.5, 0.5), atol=1e-8)
    # The slew's first plan saturates; a small error state plans inside the bounds.
    assert 0 < qp.stats.qp < qp.stats.solves
    assert qp.stats.fallbacks == 0


def test_every_bound_active():
    rng = np.random.default_rng(5)
    H = spd(rng, 30, 100.0)
    qp = BoxQP(H, (-1.0, 1.0))
    side = np.where(rng.random(30) < 0.5, -1.0, 1.0)
    target = np.linalg.solve(H, side) + side  # x = side, z = −side: every input bounded
    np.testing.assert_array_equal(qp.solve(target), side)
    target = np.linalg.solve(H, np.ones(30)) + np.ones(30)  # all at hi
    np.testing.assert_array_equal(qp.solve(target), np.ones(30))


def test_zero_gradient():
    rng = np.random.default_rng(6)
    H = spd(rng, 15, 50.0)
    inside = BoxQP(H, (-1.0, 1.0))
    np.testing.assert_array_equal(inside.solve(np.zeros(15)), np.zeros(15))
    assert inside.stats.exact == 1 and inside.stats.qp == 0
    # The same u* = 0 with a box that excludes it: the bounded optimum.
    outside = BoxQP(H, (0.1, 1.0))
    u = outside.solve(np.zeros(15))
    assert kkt_violation(H, np.zeros(15), u, 0.1, 1.0) < 1e-12
    np.testing.assert_allclose(u, bvls_reference(H, np.zeros(15), 0.1, 1.0), atol=1e-9)


def test_warm_started_sequence_equals_cold_solves():
    # A closed-loop-like sequence: each u* is the previous one shifted by a step, plus
    # a little: the warm start is the previous active set shifted, and it must not matter.
    rng = np.random.default_rng(8)
    n = 50
    H = spd(rng, n, 1e3)
    warm = BoxQP(H, (-1.0, 1.0))
    target = 5.0 * rng.standard_normal(n)
    for _ in range(30):
        target = np.append(target[1:], target[-1]) + 0.3 * rng.standard_normal(n)
        u = warm.solve(target)
        cold = BoxQP(H, (-1.0, 1.0)).solve(target)
        np.testing.assert_allclose(u, cold, rtol=0, atol=1e-12 * np.abs(target).max())
        assert kkt_violation(H, target, u, -1.0, 1.0) < 1e-12
    assert warm.stats.fallbacks == 0
    assert warm.stats.iterations < cold.size * warm.stats.qp


def test_projected_newton_finishes_where_pivoting_stalls():
    # Block principal pivoting can cycle when H is not an M-matrix; on these ill-
    # conditioned problems it does from some cold starts, and the projected Newton
    # method must then reach the exact optimum without OSQP.
    rng = np.random.default_rng(9)
    stalled = 0
    for _ in range(60):
        H = spd(rng, 12, 1e4)
        target = 3.0 * rng.standard_normal(12)
        probe = BoxQP(H, (-1.0, 1.0))
        probe._tol = (1e-10, 1e-10 * probe._row_sum)
        _, plan = probe._exchanges(target, probe._start(target), boxqp.MAX_ITER)
        stalled += plan is None
        qp = BoxQP(H, (-1.0, 1.0))
        u = qp.solve(target)
        assert kkt_violation(H, target, u, -1.0, 1.0) < 1e-12
        np.testing.assert_allclose(u, bvls_reference(H, target, -1.0, 1.0), atol=1e-9)
        assert qp.stats.fallbacks == 0
    assert stalled >= 3


def test_the_cap_hands_the_solve_to_osqp_and_counts_it():
    rng = np.random.default_rng(10)
    H = spd(rng, 40, 1e3)
    target, x = from_kkt(rng, H, -1.0, 1.0)
    capped = BoxQP(H, (-1.0, 1.0), max_iter=1)
    u = capped.solve(target)
    stats = capped.stats
    assert stats.fallbacks == 1 and stats.last_fallback == "no optimum within max_iter guesses"
    # OSQP's active set was right: pivoting from it polished the plan to the optimum.
    assert stats.approximate == 0
    np.testing.assert_allclose(u, x, rtol=0, atol=1e-11 * np.abs(target - x).max())
    # A loose OSQP leaves a wrong active set that one guess cannot polish: its plan is
    # used, inside the box, and counted.
    loose = BoxQP(H, (-1.0, 1.0), {"eps_abs": 1e-1, "eps_rel": 1e-1}, max_iter=1)
    u = loose.solve(target)
    assert loose.stats.fallbacks == loose.stats.approximate == 1
    assert -1.0 <= u.min() and u.max() <= 1.0
    assert np.abs(u - x).max() > 1e-6


def test_osqp_method_is_kept():
    rng = np.random.default_rng(11)
    H = spd(rng, 20, 100.0)
    target = 3.0 * rng.standard_normal(20)
    qp = BoxQP(H, (-1.0, 1.0), method="osqp")
    u = qp.solve(target)
    assert qp.stats.iterations == 0 and qp.stats.last_status == "solved"
    # OSQP's eps 1e-7 on a Hessian of scale ~1e2.
    np.testing.assert_allclose(u, BoxQP(H, (-1.0, 1.0)).solve(target), atol=1e-5)


def test_a_target_that_is_not_finite_fails_the_solve():
    qp = BoxQP(np.eye(3), (-1.0, 1.0))
    assert qp.solve(np.array([0.0, np.nan, 2.0])) is None
    assert qp.stats.fallbacks == 0


def test_bad_problems_are_named():
    with pytest.raises(ParameterError, match=r"need finite lo < hi"):
        BoxQP(np.eye(2), (1.0, 1.0))
    with pytest.raises(ParameterError, match=r"need finite lo < hi"):
        BoxQP(np.eye(2), (-np.inf, 1.0))
    with pytest.raises(ParameterError, match="not positive definite"):
        BoxQP(np.diag([1.0, -1.0]), (-1.0, 1.0))
    with pytest.raises(ParameterError, match="BoxQP method"):
        BoxQP(np.eye(2), (-1.0, 1.0), method="qpoases")
    with pytest.raises(ParameterError, match="max_iter=0"):
        BoxQP(np.eye(2), (-1.0, 1.0), max_iter=0)
