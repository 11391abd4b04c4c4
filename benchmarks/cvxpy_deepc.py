"""The regularized DeePC QP (paper eq. deepc_regu / deepc_svd) written as a
typical cvxpy user writes it: decision variables g, u, y, σ_y, parameters
for u_ini, y_ini and the reference, the problem built once and re-solved
with OSQP (through cvxpy) every step with new parameter values.

It is the same optimization problem as :class:`mjsat.control.deepc.DeePCProblem`
(same Hankel blocks U_p, U_f, Y_p, Y_f, reduced or not, same weights and
OSQP tolerances), so its first input agrees with mjsat's to the solvers'
tolerance (checked by benchmarks/run.py); only the formulation differs:
cvxpy keeps u, y, σ_y as variables with equality constraints and maps the
parameters into the solver's data at every solve, where mjsat condenses the
problem onto g and updates OSQP's q and bounds directly.

Needs the optional ``bench`` extra (``pip install mjsat[bench]``).
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from mjsat.control.deepc import OSQP_SETTINGS, DeePCProblem


class CvxpyDeePC:
    """The DeePC problem of ``ctrl`` (its Hankel blocks and weights) in cvxpy.

    Args:
        ctrl: A built :class:`DeePCProblem`; only its matrices and weights
            are used.
    """

    def __init__(self, ctrl: DeePCProblem) -> None:
        if ctrl.torque_bounds is not None:
            raise ValueError("CvxpyDeePC reproduces the unconstrained-input problem only")
        n, ti, N = ctrl.Up.shape[1], ctrl.t_ini, ctrl.horizon
        self.g = cp.Variable(n)
        self.u = cp.Variable(N)
        self.y = cp.Variable(N)
        self.sigma_y = cp.Variable(ti)
        self.u_ini = cp.Parameter(ti)
        self.y_ini = cp.Parameter(ti)
        self.y_ref = cp.Parameter(N)
        objective = (
            ctrl.q * cp.sum_squares(self.y - self.y_ref)
            + ctrl.r * cp.sum_squares(self.u)
            + ctrl.lambda_y * cp.sum_squares(self.sigma_y)
            + ctrl.lambda_g * cp.sum_squares(self.g)
        )
        constraints = [
            ctrl.Up @ self.g == self.u_ini,
            ctrl.Uf @ self.g == self.u,
            ctrl.Yp @ self.g == self.y_ini + self.sigma_y,
            ctrl.Yf @ self.g == self.y,
        ]
        self.problem = cp.Problem(cp.Minimize(objective), constraints)
        s = OSQP_SETTINGS
        # The same OSQP tolerances as mjsat's solver, warm started.
        self.solver_options = {
            k: v for k, v in s.items() if k not in ("verbose", "warm_starting", "warm_start")
        }
        self.solve_time = 0.0

    def solve(self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float) -> np.ndarray:
        """The planned inputs u (N,) [N·m] for the past ``u_ini``, ``y_ini``
        and a constant reference [rad]."""
        self.u_ini.value = np.asarray(u_ini, dtype=float)
        self.y_ini.value = np.asarray(y_ini, dtype=float)
        self.y_ref.value = np.full(self.y_ref.shape, float(reference))
        t0 = time.perf_counter()
        self.problem.solve(solver=cp.OSQP, warm_start=True, **self.solver_options)
        self.solve_time = time.perf_counter() - t0
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"cvxpy/OSQP status {self.problem.status!r}")
        return np.asarray(self.u.value, dtype=float)
