"""The input-bounded QP of the predictive baselines (MPC, SPC), as DeePC's
``auto`` solver does it (:mod:`mjsat.control.deepc`).

A plan u (N,) [N·m] minimizes ½ uᵀ H u + fᵀ u with a constant Hessian H
(N × N, positive definite) and f changing every step; its unconstrained
optimum u* = −H⁻¹ f is a fixed linear map of the controller's state.  With
bounds lo ≤ u ≤ hi, a u* inside them is also the bounded optimum (no bound
active); otherwise OSQP solves

    min_u ½ (u − u*)ᵀ H (u − u*)   s.t.  lo ≤ u ≤ hi

(the same problem: it differs by a constant), in a workspace set up once
and warm started from the previous solve, shifted by one step.  A failed solve returns None
(the caller keeps its previous plan) and is counted.
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

#: OSQP settings of every solve: DeePC's (tight, warm started, no polishing).
from mjsat.control.deepc import _INACCURATE, _SOLVED, OSQP_SETTINGS, SolveStats


class BoxQP:
    """The bounded plan around an unconstrained one (module docstring).

    Args:
        hessian: H (N × N), symmetric positive definite.
        bounds: (lo, hi) [N·m] on every planned input, or None (no bounds:
            :meth:`solve` returns u* itself).
        osqp_settings: Overrides of DeePC's OSQP settings.
    """

    def __init__(
        self,
        hessian: np.ndarray,
        bounds: tuple[float, float] | None,
        osqp_settings: dict | None = None,
    ) -> None:
        self.hessian = 0.5 * (hessian + hessian.T)
        self.size = self.hessian.shape[0]
        self.bounds = bounds
        self._settings = {**OSQP_SETTINGS, **(osqp_settings or {})}
        self.stats = SolveStats()
        self.solver: osqp.OSQP | None = None
        self._previous: np.ndarray | None = None
        if bounds is not None:
            self._lo, self._hi = float(bounds[0]), float(bounds[1])
            self._setup()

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
        self.stats = SolveStats()
        self._previous = None

    def solve(self, unconstrained: np.ndarray) -> np.ndarray | None:
        """The bounded plan for the unconstrained optimum u* [N·m] (u*
        itself when it respects the bounds), or None if OSQP failed."""
        stats = self.stats
        stats.solves += 1
        if self.solver is None or (
            unconstrained.min() >= self._lo and unconstrained.max() <= self._hi
        ):
            stats.exact += 1
            return unconstrained
        stats.qp += 1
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
