"""The input-bounded QP of the predictive baselines (MPC, SPC).

A plan u (N,) [N·m] minimizes ½ uᵀ H u + fᵀ u with a constant Hessian H
(N × N, positive definite) and f changing every step; its unconstrained
optimum u* = −H⁻¹ f is a fixed linear map of the controller's state.  With
bounds lo ≤ u ≤ hi, a u* inside them is also the bounded optimum (no bound
active); otherwise the bounded optimum solves

    min_u ½ (u − u*)ᵀ H (u − u*)   s.t.  lo ≤ u ≤ hi

(the same problem: it differs by a constant), by one of two methods.

``active_set`` (the default) solves it exactly.  Each input is free, at lo
or at hi; for such a guess the inputs at a bound are fixed there and the
free ones minimize (one Cholesky solve of the smaller of H's free block and
H⁻¹'s bounded block, H⁻¹ being computed once).  The guess is the optimum
when the KKT conditions hold (to :data:`KKT_RTOL`): every free input within
the bounds, and the gradient z = H (u − u*) ≥ 0 at lo, ≤ 0 at hi.  The
guesses come from, in turn:

1. block principal pivoting: every input that breaks a condition changes
   side (a free one to the bound it crosses, a bounded one to free), from
   the previous solve's guess shifted by one step (in closed loop it is
   usually right or one exchange away), or without one from the bounds u*
   crosses.  Pivoting can cycle: when the count of broken conditions has
   not fallen for :data:`PATIENCE` exchanges,
2. Bertsekas' projected Newton method (SIAM J. Control Optim. 20, 1982),
   which converges from any feasible start, takes over; each iterate's
   active set is tried as a guess.

After ``max_iter`` guesses in all, or a failed factorization, OSQP solves
the QP (as ``osqp`` does) and pivoting from its active set polishes the plan
to the exact optimum; if that fails too, OSQP's plan is used.  Both are
counted (:class:`BoxStats`), never silent.

``osqp``: OSQP (DeePC's settings: tolerance 1e-7, no polishing) in a
workspace set up once and warm started from the previous plan, shifted by
one step.

A failed OSQP solve, or a u* that is not finite, returns None (the caller
keeps its previous plan).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.linalg.lapack import dposv

#: OSQP settings of every solve: DeePC's (tight, warm started, no polishing).
from mjsat.control.deepc import _INACCURATE, _SOLVED, OSQP_SETTINGS, SolveStats
from mjsat.errors import ParameterError, check_choice, check_integer

METHODS = ("active_set", "osqp")
#: Guesses of one active-set solve (pivoting and projected Newton) before
#: OSQP takes over.  In closed loop a warm-started solve takes 1-3, the
#: first, cold one 18 on the saturation scenario's run (N = 100).  Long
#: horizons' cold solves can need more (171 at N = 400 and ±2 N·m): OSQP,
#: polished by pivoting from its active set, finishes those (counted).
MAX_ITER = 100
#: Relative tolerance of the KKT conditions, on the inputs (relative to the
#: larger of hi − lo and |u*|) and on the gradient (relative to that times
#: H's largest absolute row sum): far above the round-off of the subspace
#: solves (cond(H) ε: 2e-13 for MPC's H at N = 100), so that an input on
#: the edge between two sides does not flip on round-off, and far below any
#: violation that matters.
KKT_RTOL = 1e-10
#: Exchanges without a new fewest count of broken conditions before the
#: projected Newton method takes over.
PATIENCE = 3
#: The projected Newton method's largest ε, relative to hi − lo.
NEWTON_EPS = 1e-3
#: Armijo's sufficient-decrease fraction.
ARMIJO = 1e-4
#: OSQP's plan [relative to hi − lo] within which of a bound an input is
#: taken to be at it, for the polish: OSQP's tolerance is 1e-7.
AT_BOUND = 1e-6

_STALLED = "pivoting stalled"
_CAP = "no optimum within max_iter guesses"
_CHOLESKY = "Cholesky factorization failed"
_LINE_SEARCH = "projected Newton line search failed"


@dataclasses.dataclass
class BoxStats(SolveStats):
    """DeePC's solve counts (:class:`mjsat.control.deepc.SolveStats`; here
    ``qp`` counts the solves with an active bound, by either method) and the
    active-set method's: ``iterations`` [-] (guesses, summed over the
    solves), ``max_iterations`` (of one solve), ``fallbacks`` (solves OSQP
    took over: more than ``max_iter`` guesses or a failed factorization;
    ``last_fallback`` says why), ``approximate`` (fallbacks whose OSQP plan
    the polish could not make exact, used to OSQP's tolerance)."""

    iterations: int = 0
    max_iterations: int = 0
    fallbacks: int = 0
    approximate: int = 0
    last_fallback: str | None = None


class BoxQP:
    """The bounded plan around an unconstrained one (module docstring).

    Args:
        hessian: H (N × N), symmetric positive definite.
        bounds: (lo, hi) [N·m] on every planned input, finite, lo < hi, or
            None (no bounds: :meth:`solve` returns u* itself).
        osqp_settings: Overrides of DeePC's OSQP settings.
        method: ``active_set`` (exact) or ``osqp``.
        max_iter: The active-set method's guesses per solve before OSQP
            takes over (>= 1).
    """

    def __init__(
        self,
        hessian: np.ndarray,
        bounds: tuple[float, float] | None,
        osqp_settings: dict | None = None,
        method: str = "active_set",
        max_iter: int = MAX_ITER,
    ) -> None:
        self.hessian = 0.5 * (hessian + hessian.T)
        self.size = self.hessian.shape[0]
        self.bounds = bounds
        self.method = check_choice("BoxQP method", method, METHODS)
        self.max_iter = check_integer("BoxQP max_iter", max_iter)
        self._settings = {**OSQP_SETTINGS, **(osqp_settings or {})}
        self.stats = BoxStats()
        self.solver: osqp.OSQP | None = None
        self._previous: np.ndarray | None = None
        self._state: np.ndarray | None = None
        self._last: np.ndarray | None = None
        self._tol = (0.0, 0.0)
        self._why = ""
        if bounds is not None:
            self._lo, self._hi = float(bounds[0]), float(bounds[1])
            if not (np.isfinite(self._lo) and np.isfinite(self._hi) and self._lo < self._hi):
                raise ParameterError(f"BoxQP bounds={list(bounds)!r} need finite lo < hi")
            try:
                np.linalg.cholesky(self.hessian)
            except np.linalg.LinAlgError:
                raise ParameterError("BoxQP hessian is not positive definite") from None
            if method == "osqp":
                self._setup()
            else:
                inverse = np.linalg.inv(self.hessian)
                self._inverse = 0.5 * (inverse + inverse.T)
                self._row_sum = float(np.abs(self.hessian).sum(axis=1).max())

    def _setup(self) -> None:
        self.solver = osqp.OSQP()
        n = self.size
        self.solver.setup(
            sp.triu(sp.csc_matrix(self.hessian), format="csc"),
            np.zeros(n),
            sp.identity(n, format="csc"),
            np.full(n, self._lo),
            np.full(n, self._hi),
            **self._settings,
        )

    def reset(self) -> None:
        """A fresh workspace and counts (a run repeats bit for bit)."""
        if self.solver is not None and self.stats.qp:
            self._setup()
        self.stats = BoxStats()
        self._previous = None
        self._state = None

    def solve(self, unconstrained: np.ndarray) -> np.ndarray | None:
        """The bounded plan for the unconstrained optimum u* [N·m] (u*
        itself when it respects the bounds), or None (module docstring)."""
        stats = self.stats
        stats.solves += 1
        if self.bounds is None or (
            unconstrained.min() >= self._lo and unconstrained.max() <= self._hi
        ):
            stats.exact += 1
            # No bound active: the next bounded solve starts from its u*.
            self._state = None
            return unconstrained
        stats.qp += 1
        if self.method == "osqp":
            return self._osqp(unconstrained)
        if not np.all(np.isfinite(unconstrained)):
            stats.last_status = "u* not finite"
            self._state = None
            return None
        guesses, plan = self._active_set(unconstrained)
        if plan is None:
            more, plan = self._fallback(unconstrained)
            guesses += more
        else:
            self._previous = plan
        stats.iterations += guesses
        stats.max_iterations = max(stats.max_iterations, guesses)
        return plan

    def _osqp(self, unconstrained: np.ndarray) -> np.ndarray | None:
        """OSQP's bounded plan [N·m] for u* [N·m], or None (it failed)."""
        assert self.solver is not None
        stats = self.stats
        self.solver.update(q=-(self.hessian @ unconstrained))
        if self._previous is not None:
            # The previous plan shifted by one step: in closed loop it is close
            # to this one (it halved the largest iteration counts and, at the
            # same tolerance, brought the first input 1000× closer to a tightly
            # solved reference on the saturation run's solves).
            self.solver.warm_start(x=np.append(self._previous[1:], self._previous[-1]))
        res = self.solver.solve(raise_error=False)
        status, x = res.info.status_val, res.x
        stats.last_status = res.info.status
        if x is None or not np.all(np.isfinite(x)) or status not in (_SOLVED, _INACCURATE):
            return None
        if status == _INACCURATE:
            stats.inaccurate += 1
        self._previous = x
        # OSQP may leave the box by its tolerance.
        return np.clip(x, self._lo, self._hi)

    def _fallback(self, unconstrained: np.ndarray) -> tuple[int, np.ndarray | None]:
        """The polish's guesses and OSQP's plan [N·m] for u* [N·m], made
        exact by pivoting from its active set when that converges; None if
        OSQP failed."""
        stats = self.stats
        stats.fallbacks += 1
        stats.last_fallback = self._why
        self._state = None
        if self.solver is None:
            self._setup()
        x = self._osqp(unconstrained)
        if x is None:
            return 0, None
        near = AT_BOUND * (self._hi - self._lo)
        state = (x >= self._hi - near).astype(np.int8) - (x <= self._lo + near)
        guesses, plan = self._exchanges(unconstrained, state.copy(), self.max_iter)
        if plan is None:
            stats.approximate += 1
            self._state = state
            return guesses, x
        self._previous = plan
        return guesses, plan

    def _start(self, unconstrained: np.ndarray) -> np.ndarray:
        """The first guess: per input −1 (at lo), 0 (free) or +1 (at hi)."""
        previous = self._state
        if previous is None:
            return (unconstrained > self._hi).astype(np.int8) - (unconstrained < self._lo)
        # The plan one step later: the previous tail, its last input repeated.
        return np.append(previous[1:], previous[-1])

    def _active_set(self, unconstrained: np.ndarray) -> tuple[int, np.ndarray | None]:
        """The guesses made and the exact bounded plan [N·m] for a finite u*
        [N·m] (module docstring), or None after ``max_iter`` guesses or a
        failed factorization (``_why`` says which)."""
        scale = max(self._hi - self._lo, float(np.abs(unconstrained).max()))
        self._tol = (KKT_RTOL * scale, KKT_RTOL * scale * self._row_sum)
        guesses, plan = self._exchanges(unconstrained, self._start(unconstrained), self.max_iter)
        if plan is None and self._why == _STALLED and self._last is not None:
            start = np.clip(self._last, self._lo, self._hi)
            more, plan = self._newton(unconstrained, start, self.max_iter - guesses)
            guesses += more
        return guesses, plan

    def _violations(
        self, u: np.ndarray, z: np.ndarray, state: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The KKT conditions the guess ``state`` breaks, as masks: free inputs
        below lo, free inputs above hi, bounded inputs whose gradient points
        into the box (the cost falls as they leave their bound)."""
        tol_u, tol_z = self._tol
        free = state == 0
        below, above = free & (u < self._lo - tol_u), free & (u > self._hi + tol_u)
        release = ((state < 0) & (z < -tol_z)) | ((state > 0) & (z > tol_z))
        return below, above, release

    def _exchanges(
        self, unconstrained: np.ndarray, state: np.ndarray, budget: int
    ) -> tuple[int, np.ndarray | None]:
        """Block principal pivoting from the guess ``state`` (changed in
        place): the guesses made (at most ``budget``) and the exact plan
        [N·m], or None when the count of broken conditions stalls
        (:data:`PATIENCE`), the budget is spent or a factorization fails.
        ``_last`` keeps the last guess's plan."""
        fewest, patience = self.size + 1, PATIENCE
        self._last = None
        for guess in range(1, budget + 1):
            step = self._subspace(unconstrained, state)
            if step is None:
                self._why = _CHOLESKY
                return guess, None
            u, z, _ = step
            self._last = u
            below, above, release = self._violations(u, z, state)
            count = int(np.count_nonzero(below | above | release))
            if count == 0:
                self._state = state
                return guess, np.clip(u, self._lo, self._hi)
            if count < fewest:
                fewest, patience = count, PATIENCE
            elif patience > 0:
                patience -= 1
            else:
                self._why = _STALLED
                return guess, None
            state[below], state[above], state[release] = -1, 1, 0
        self._why = _CAP
        return budget, None

    def _newton(
        self, unconstrained: np.ndarray, x: np.ndarray, budget: int
    ) -> tuple[int, np.ndarray | None]:
        """Bertsekas' projected Newton method from the feasible plan ``x``
        [N·m]: the iterations made (at most ``budget``) and the exact plan
        [N·m], or None.  Each iteration's active set (the inputs within ε of
        a bound that the gradient pushes onto it) is tried as a guess, and
        its free block's Cholesky factor also gives the Newton step."""
        lo, hi, H = self._lo, self._hi, self.hessian
        diagonal = np.diag(H)
        self._why = _CAP
        for k in range(1, budget + 1):
            g = H @ (x - unconstrained)
            # ε shrinks with the distance from stationarity (Bertsekas' rule).
            projected = np.clip(x - g / diagonal, lo, hi)
            eps = min(NEWTON_EPS * (hi - lo), float(np.abs(x - projected).max()))
            state = ((x >= hi - eps) & (g < 0)).astype(np.int8) - ((x <= lo + eps) & (g > 0))
            step = self._subspace(unconstrained, state, g)
            if step is None:
                self._why = _CHOLESKY
                return k, None
            u, z, d = step
            if not any(mask.any() for mask in self._violations(u, z, state)):
                self._state = state
                return k, np.clip(u, lo, hi)
            # Newton on the free inputs, the scaled gradient on the bounded ones.
            bounded = state != 0
            d[bounded] = g[bounded] / diagonal[bounded]
            x_next = self._armijo(x, g, d, bounded)
            if x_next is None:
                self._why = _LINE_SEARCH
                return k, None
            x = x_next
        return budget, None

    def _armijo(
        self, x: np.ndarray, g: np.ndarray, d: np.ndarray, bounded: np.ndarray
    ) -> np.ndarray | None:
        """The projected step P[x − α d] [N·m] by Armijo's rule along the
        projection arc (α = 1, ½, ¼, …), or None if no α ≥ 2⁻³⁹ lowers the
        cost enough."""
        lo, hi, H = self._lo, self._hi, self.hessian
        slope = float(g[~bounded] @ d[~bounded])
        alpha = 1.0
        for _ in range(40):
            y = np.clip(x - alpha * d, lo, hi)
            s = y - x
            decrease = -(g @ s + 0.5 * s @ (H @ s))
            if decrease >= ARMIJO * (alpha * slope - g[bounded] @ s[bounded]):
                return y
            alpha *= 0.5
        return None

    def _subspace(
        self, unconstrained: np.ndarray, state: np.ndarray, extra: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """For the guess ``state``, the plan u [N·m] (the bounded inputs at
        their bound, the free ones minimizing), the cost's gradient
        z = H (u − u*) [cost per N·m] on the bounded inputs (zero elsewhere)
        and, given ``extra`` (N,), H_FF⁻¹ extra_F on the free inputs F (zero
        elsewhere); None if the Cholesky factorization failed."""
        n = self.size
        bound, free = np.flatnonzero(state), np.flatnonzero(state == 0)
        at = np.where(state[bound] < 0, self._lo, self._hi)
        # d = u − u*: fixed on the bounded inputs, minimizing on the free ones.
        d, z, solved = np.zeros(n), np.zeros(n), np.zeros(n)
        d[bound] = at - unconstrained[bound]
        e = np.zeros((n, 0)) if extra is None else np.where(state == 0, extra, 0.0)[:, None]
        # The smaller factorization: of H's free block or of H⁻¹'s bounded one.
        by = self._by_hessian if free.size <= bound.size else self._by_inverse
        out = by(bound, free, d, e)
        if out is None:
            return None
        d[free], z[bound], x = out
        if extra is not None:
            solved[free] = x[:, 0]
        u = unconstrained + d
        u[bound] = at  # exactly: u* + (bound − u*) may round off it
        return u, z, solved

    def _by_hessian(
        self, bound: np.ndarray, free: np.ndarray, d: np.ndarray, e: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(d_F, z_B, H_FF⁻¹ e_F) from H_FF d_F = −H_FB d_B, for the step d
        (N,) [N·m] given on B and the columns e (N, k); None if H_FF is not
        numerically positive definite."""
        if free.size:
            rows = self.hessian[free]
            _, x, info = dposv(rows[:, free], np.column_stack([-(rows @ d), e[free]]))
            if info:
                return None
            d = d.copy()
            d[free] = x[:, 0]
        else:
            x = np.zeros((0, 1 + e.shape[1]))
        # H's full product, not its bounded rows: |B| ≥ N/2 rows would be copied first.
        return x[:, 0], (self.hessian @ d)[bound], x[:, 1:]

    def _by_inverse(
        self, bound: np.ndarray, free: np.ndarray, d: np.ndarray, e: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """As :meth:`_by_hessian`, from M = H⁻¹: d_F = M_FB w and z_B = w with
        M_BB w = d_B, and H_FF⁻¹ = M_FF − M_FB M_BB⁻¹ M_BF."""
        M = self._inverse
        if not bound.size:
            return np.zeros(free.size), np.zeros(0), (M @ e)[free]
        rows = M[bound]
        _, w, info = dposv(rows[:, bound], np.column_stack([d[bound], rows @ e]))
        if info:
            return None
        across = rows[:, free]  # M_BF
        solved = M[free] @ e - across.T @ w[:, 1:] if e.shape[1] else e[free]
        return w[:, 0] @ across, w[:, 0], solved
