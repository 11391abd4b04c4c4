"""DeePC with SVD dimension reduction (paper eqs. deepc_regu, deepc_svd).

With the data Hankel matrix H = [H_L(u); H_L(y)] (L = T_ini + N block rows,
m = p = 1) and its SVD H = W Σ Vᵀ, the reduced matrix is H̄ = H V₁ = W₁ Σ₁
(r columns).  Split H̄ (or H when unreduced) into U_p, U_f, Y_p, Y_f.  With
u = U_f g, y = Y_f g and σ_y = Y_p g − y_ini substituted, eq. deepc_svd is a
QP in g alone:

    min_g  Q‖Y_f g − y_r‖² + R‖U_f g‖² + λ_y‖Y_p g − y_ini‖² + λ_g‖g‖²
    s.t.   U_p g = u_ini,   (optional) u_min ≤ U_f g ≤ u_max.

P = 2 (Q Y_fᵀY_f + R U_fᵀU_f + λ_y Y_pᵀY_p + λ_g I) and the constraint
matrix are constant; each step only q = −2 (Q Y_fᵀ y_r + λ_y Y_pᵀ y_ini) and
the bounds change.  The OSQP workspace is set up once and updated (warm
started).  With the ℓ2 penalty on g and r = rank H the reduction is exact:
the full problem's optimal g lies in range(V₁) and ‖V₁ ḡ‖ = ‖ḡ‖.

Timing (see :mod:`mjsat.datacollect` for the data conventions): the
controller acts every ``hold`` control periods (the DeePC sampling period)
and holds its torque in between.  At each of its samples k it knows
u_ini = u_{k−T_ini..k−1} and y_ini = the last T_ini measurements (the latest
taken now), and the future outputs y are the next N measurements.

Start (the paper's Algorithm 1): for the first T_ini samples the torque is
zero and u_ini, y_ini fill with the zeros and the measured angles
(``start="paper"``); ``start="rest"`` instead assumes the system was at rest
before t = 0 and acts from the first sample.

Solvers (``solver``): ``osqp`` (the default) solves the QP with OSQP at every
step.  Without torque bounds the QP has only the equality U_p g = u_ini, so
its optimum is a fixed linear map of (u_ini, y_ini, y_r), obtained once from
the KKT system; ``linear`` applies that map instead (the same inputs to
~1e-9 N·m, about 100× faster; benchmarks/README.md), and refuses bounds.

Solver failures: the status is checked at every solve; unless OSQP reports
*solved* (or *solved inaccurate* with a finite solution) the torque is the
previous plan's next input (zero if there is none), and the step is counted
in ``solver_failures``.  A NaN torque is never returned.
"""

from __future__ import annotations

import math
import time

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp

from mjsat.control.base import Controller
from mjsat.control.hankel import Dataset, check_persistent_excitation, hankel, hold_steps
from mjsat.errors import DataError, ParameterError
from mjsat.plants.base import Measurement

#: The paper's settings (Sec. IV-C).
T_INI = 20
HORIZON = 20
Q = 1000.0
R = 0.25e-3
LAMBDA_G = 1000.0
LAMBDA_Y = 3e5
RANK_CHOICES = ("full", "turning", "none")
SOLVER_CHOICES = ("osqp", "linear")
START_CHOICES = ("paper", "rest")
OSQP_SETTINGS = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 20000, "polishing": False,
                 "verbose": False, "warm_starting": True}
_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_INACCURATE = osqp.SolverStatus.OSQP_SOLVED_INACCURATE


def turning_point(singular_values: np.ndarray) -> int:
    """The number r of singular values kept by the turning-point rule.

    On the curve (i, log10 σ_i) the turning point ("knee") is the point
    farthest from the chord through its first and last points; r counts the
    values up to and including it.  (The paper cites Zhang et al., CSL 2023
    for a turning-point cutoff without stating the rule; this is ours.)
    Zero singular values are dropped first.
    """
    s = np.asarray(singular_values, dtype=float)
    s = s[s > s[0] * 1e-15] if s.size and s[0] > 0 else s[:0]
    if s.size <= 2:
        return int(s.size)
    x = np.arange(s.size, dtype=float)
    z = np.log10(s)
    dx, dz = x[-1] - x[0], z[-1] - z[0]
    distance = np.abs(dz * (x - x[0]) - dx * (z - z[0])) / math.hypot(dx, dz)
    return int(np.argmax(distance)) + 1


class DeePC(Controller):
    """Regularized DeePC (eq. deepc_regu), SVD-reduced (eq. deepc_svd).

    Args:
        data: Input/output data (:class:`mjsat.control.hankel.Dataset`).
        control_dt: The plant's control period [s]; the data's sample
            period must be a whole multiple ``hold`` of it.
        t_ini, horizon: T_ini and N [samples].
        q, r, lambda_g, lambda_y: Weights of eq. deepc_regu.
        rank: ``full`` (keep every nonzero singular value; the paper's
            80 × 80), ``turning`` (the turning-point rule), an int r, or
            ``none`` (no SVD: the variable is g of size T − L + 1).
        torque_bounds: Optional (u_min, u_max) [N·m] on the planned inputs.
        start: ``paper`` or ``rest`` (see the module docstring).
        solver: ``osqp`` or ``linear`` (see the module docstring).
        osqp_settings: Overrides of :data:`OSQP_SETTINGS`.
    """

    name = "deepc"

    def __init__(self, data: Dataset, control_dt: float, t_ini: int = T_INI,
                 horizon: int = HORIZON, q: float = Q, r: float = R,
                 lambda_g: float = LAMBDA_G, lambda_y: float = LAMBDA_Y,
                 rank: str | int = "full", torque_bounds: tuple[float, float] | None = None,
                 start: str = "paper", solver: str = "osqp",
                 osqp_settings: dict | None = None) -> None:
        self.data = data
        self.hold = hold_steps(data.sample_period, control_dt)
        for label, value in (("t_ini", t_ini), ("horizon", horizon)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"DeePC {label}={value!r} must be an integer >= 1")
        for label, value in (("q", q), ("r", r), ("lambda_g", lambda_g), ("lambda_y", lambda_y)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"DeePC weight {label}={value!r} must be finite and >= 0")
        if start not in START_CHOICES:
            raise ParameterError(f"unknown DeePC start {start!r}; valid choices: "
                                 f"{', '.join(START_CHOICES)}")
        if solver not in SOLVER_CHOICES:
            raise ParameterError(f"unknown DeePC solver {solver!r}; valid choices: "
                                 f"{', '.join(SOLVER_CHOICES)}")
        if solver == "linear" and torque_bounds is not None:
            raise ParameterError("DeePC solver='linear' solves the problem without "
                                 f"inequalities; torque_bounds={torque_bounds!r} need 'osqp'")
        if torque_bounds is not None:
            lo, hi = map(float, torque_bounds)
            if not lo < hi:
                raise ParameterError(f"torque_bounds={torque_bounds!r} must satisfy min < max")
            torque_bounds = (lo, hi)
        self.t_ini, self.horizon = t_ini, horizon
        self.q, self.r, self.lambda_g, self.lambda_y = float(q), float(r), lambda_g, lambda_y
        self.torque_bounds, self.start, self.solver_name = torque_bounds, start, solver
        self.depth = t_ini + horizon
        self._build(rank)
        self._settings = {**OSQP_SETTINGS, **(osqp_settings or {})}
        if solver == "osqp":
            self._setup_solver()
        else:
            self._linear_map = self._kkt_map()
        self.reset()

    # -- construction ----------------------------------------------------
    def _build(self, rank: str | int) -> None:
        """Hankel matrices, SVD, reduction and the constant QP matrices."""
        L, ti = self.depth, self.t_ini
        u, y = self.data.u, self.data.y
        if u.shape != y.shape or u.ndim != 1:
            raise DataError(f"data u {u.shape} and y {y.shape} must be equal-length vectors")
        if u.size - L + 1 < 2 * L:
            raise DataError(f"T = {u.size} samples are too few for depth L = {L}: the Hankel "
                            f"matrix needs at least 2L = {2 * L} columns, has {u.size - L + 1}")
        self.rank_u = check_persistent_excitation(u, L)
        H = np.vstack([hankel(u, L), hankel(y, L)])
        self.hankel_shape = H.shape
        if rank == "none":
            Hr, self.singular_values, self.r_kept = H, None, H.shape[1]
        else:
            W, s, _ = np.linalg.svd(H, full_matrices=False)
            self.singular_values = s
            nonzero = int(np.sum(s > s[0] * 1e-13))
            if rank == "full":
                r = nonzero
            elif rank == "turning":
                r = turning_point(s)
            elif isinstance(rank, (int, np.integer)) and not isinstance(rank, bool):
                if not 1 <= rank <= nonzero:
                    raise ParameterError(f"DeePC rank={rank!r} must lie in [1, {nonzero}] "
                                         f"(the Hankel matrix's numerical rank)")
                r = int(rank)
            else:
                raise ParameterError(f"unknown DeePC rank {rank!r}; valid choices: "
                                     f"{', '.join(RANK_CHOICES)} or an integer")
            Hr = W[:, :r] * s[:r]  # H V1 = W1 Σ1
            self.r_kept = r
        self.rank_choice = rank
        self.Up, self.Uf = Hr[:ti], Hr[ti:L]
        self.Yp, self.Yf = Hr[L:L + ti], Hr[L + ti:]
        n = Hr.shape[1]
        P = 2 * (self.q * self.Yf.T @ self.Yf + self.r * self.Uf.T @ self.Uf
                 + self.lambda_y * self.Yp.T @ self.Yp + self.lambda_g * np.eye(n))
        self.P = 0.5 * (P + P.T)
        self.A = np.vstack([self.Up, self.Uf]) if self.torque_bounds else self.Up

    def _setup_solver(self) -> None:
        n = self.P.shape[1]
        self.solver = osqp.OSQP()
        l, u = self._bounds(np.zeros(self.t_ini))
        self.solver.setup(sp.triu(sp.csc_matrix(self.P), format="csc"), np.zeros(n),
                          sp.csc_matrix(self.A), l, u, **self._settings)

    def _kkt_map(self) -> np.ndarray:
        """M with U_f g* = M [u_ini; y_ini; r] for the equality-constrained QP
        (min ½gᵀPg + qᵀg s.t. U_p g = u_ini), from its KKT system."""
        n, m = self.P.shape[0], self.Up.shape[0]
        kkt = np.block([[self.P, self.Up.T], [self.Up, np.zeros((m, m))]])
        inverse = scipy.linalg.solve(kkt, np.eye(n + m), assume_a="sym")[:n]
        G = self.Uf @ inverse  # planned inputs per unit (−q, u_ini)
        from_y = G[:, :n] @ (2 * self.lambda_y * self.Yp.T)
        from_r = (G[:, :n] @ (2 * self.q * self.Yf.T)).sum(axis=1, keepdims=True)
        return np.hstack([G[:, n:], from_y, from_r])

    def _bounds(self, u_ini: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.torque_bounds:
            return u_ini.copy(), u_ini.copy()
        lo, hi = self.torque_bounds
        return (np.concatenate([u_ini, np.full(self.horizon, lo)]),
                np.concatenate([u_ini, np.full(self.horizon, hi)]))

    # -- running ---------------------------------------------------------
    def reset(self) -> None:
        if self.solver_name == "osqp":
            # Forget the previous run's iterates: a reused controller must
            # repeat a run bit for bit, as a fresh one does.
            self.solver.warm_start(x=np.zeros(self.P.shape[0]), y=np.zeros(self.A.shape[0]))
        self._u_ini = np.zeros(self.t_ini)
        self._y_ini = np.zeros(self.t_ini)
        self._filled = 0
        self._calls = 0
        self._torque = 0.0
        self._plan: np.ndarray | None = None
        self._plan_index = 0
        self.solver_failures = 0
        self.solver_inaccurate = 0
        self.solves = 0
        self.solve_time = 0.0
        self.last_status = None

    def plan(self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float) -> np.ndarray | None:
        """Solve the QP for the past ``u_ini``, ``y_ini`` and a constant
        reference; the planned inputs U_f g (N,), or None if OSQP failed."""
        if self.solver_name == "linear":
            t0 = time.perf_counter()
            planned = self._linear_map @ np.concatenate([u_ini, y_ini, [float(reference)]])
            self.solve_time += time.perf_counter() - t0
            self.solves += 1
            return planned if np.all(np.isfinite(planned)) else None
        y_r = np.full(self.horizon, float(reference))
        qv = -2 * (self.q * self.Yf.T @ y_r + self.lambda_y * self.Yp.T @ y_ini)
        l, u = self._bounds(u_ini)
        self.solver.update(q=qv, l=l, u=u)
        t0 = time.perf_counter()
        res = self.solver.solve(raise_error=False)
        self.solve_time += time.perf_counter() - t0
        self.solves += 1
        status = res.info.status_val
        self.last_status = res.info.status
        x = res.x
        ok = x is not None and np.all(np.isfinite(x))
        if status == _SOLVED and ok:
            return self.Uf @ x
        if status == _INACCURATE and ok:
            self.solver_inaccurate += 1
            return self.Uf @ x
        return None

    def __call__(self, measurement: Measurement, reference: float) -> float:
        k = self._calls
        self._calls += 1
        if k % self.hold:
            return self._torque  # between DeePC samples: hold
        if k > 0:
            # The measurement taken now closes the previous sample.
            self._push(self._torque, measurement.tip_angle)
        elif self.start == "rest":
            self._y_ini[:] = measurement.tip_angle
            self._filled = self.t_ini
        if self._filled < self.t_ini:
            self._torque = 0.0
            return 0.0
        planned = self.plan(self._u_ini, self._y_ini, reference)
        if planned is None:
            self.solver_failures += 1
            if self._plan is not None and self._plan_index + 1 < self.horizon:
                self._plan_index += 1
                self._torque = float(self._plan[self._plan_index])
            else:
                self._plan = None
                self._torque = 0.0
        else:
            self._plan, self._plan_index = planned, 0
            self._torque = float(planned[0])
        return self._torque

    def _push(self, torque: float, angle: float) -> None:
        """Append one past sample: the torque held over it, the angle at its end."""
        self._u_ini = np.roll(self._u_ini, -1)
        self._y_ini = np.roll(self._y_ini, -1)
        self._u_ini[-1], self._y_ini[-1] = torque, angle
        self._filled = min(self._filled + 1, self.t_ini)

    def settings(self) -> dict:
        out = {"controller": self.name, "t_ini": self.t_ini, "horizon": self.horizon,
               "q": self.q, "r": self.r, "lambda_g": self.lambda_g, "lambda_y": self.lambda_y,
               "rank": self.rank_choice if isinstance(self.rank_choice, str) else int(self.rank_choice),
               "r_kept": int(self.r_kept), "hankel_shape": list(self.hankel_shape),
               "sample_period": self.data.sample_period, "hold": self.hold,
               "start": self.start, "solver": self.solver_name, "torque_bounds": list(self.torque_bounds) if self.torque_bounds else None,
               "solver_failures": int(self.solver_failures),
               "solver_inaccurate": int(self.solver_inaccurate), "solves": int(self.solves),
               "solve_time_mean": self.solve_time / self.solves if self.solves else 0.0,
               "data": self.data.settings}
        return out
