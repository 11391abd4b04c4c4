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
the bounds change (the solvers below).  With the ℓ2 penalty on g and
r = rank H the reduction is exact:
the full problem's optimal g lies in range(V₁) and ‖V₁ ḡ‖ = ‖ḡ‖.

Timing (see :mod:`mjsat.collection` for the data conventions): the
controller acts every ``hold`` control periods (the DeePC sampling period)
and holds its torque in between.  At each of its samples k it knows
u_ini = u_{k−T_ini..k−1} and y_ini = the last T_ini measurements (the latest
taken now), and the future outputs y are the next N measurements.

Start (the paper's Algorithm 1): for the first T_ini samples the torque is
zero and u_ini, y_ini fill with the zeros and the measured angles
(``start="paper"``); ``start="rest"`` instead assumes the system was at rest
before t = 0 and acts from the first sample.

Build apart from solve: :class:`DeePCProblem` holds everything built once
(Hankel matrices, SVD, reduction, the constant QP matrices, the exact
linear map, the OSQP workspace where OSQP can be needed) and
:meth:`DeePCProblem.solve` plans the inputs for one (u_ini, y_ini,
reference); :class:`DeePC` is the controller that sequences those solves in
closed loop.  Problems built from the same data set and config share their
matrices (a small per-process cache; the SVD and the KKT map are most of a
build, ~10 ms at the paper's size); each has its own OSQP workspace.

Solvers (``solver``).  Without torque bounds the QP has only the equality
U_p g = u_ini, so its optimum is a fixed linear map of (u_ini, y_ini, y_r),
obtained once from the KKT system: u* = M [u_ini; y_ini; y_r].  ``auto``
(the default) applies that map at every step.  With torque bounds, a plan
u* that respects them is also the bounded QP's optimum (the bounds are
inactive); otherwise OSQP solves the bounded QP condensed onto the planned
inputs u = U_f g:

    min_u ½ (u − u*)ᵀ W⁻¹ (u − u*)   s.t.  u_min ≤ u ≤ u_max,

where W = U_f K_gg U_fᵀ (N × N) and K_gg is the (g, g) block of the KKT
system's inverse: minimizing the QP over g for a fixed U_f g = u leaves
this quadratic in u, so both problems have the same optimal inputs.  It has
N variables and N box rows instead of r variables and T_ini + N rows (the
full g problem took 25× longer per solve under OSQP, 1272 µs against 51 µs, and
with eps 1e-7 its active-bound plans were 9e-4 N·m off, the condensed 5e-7 N·m;
benchmarks/README.md); the workspace is set up once and warm started from
the previous solve.  ``osqp`` solves the g problem with OSQP at every step
(warm started from its previous solve); ``linear`` applies the map and
refuses bounds.  The exact map needs r >= T_ini + N (the planned inputs
free given the past); below that ``auto`` solves as ``osqp`` does and
``linear`` refuses.  Without bounds the exact map and OSQP agree to OSQP's
tolerance (~1e-9 N·m on the paper's problem).  The solves of each path are
counted (``solves_exact``, ``solves_qp``).

Solver failures: the status is checked at every OSQP solve; unless OSQP
reports *solved* (or *solved inaccurate* with a finite solution) the torque
is the previous plan's next input (zero if there is none), and the step is
counted in ``solver_failures``.  A NaN torque is never returned.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import threading
import time

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp

from mjsat.control.base import Controller
from mjsat.control.hankel import Dataset, check_persistent_excitation, hankel, hold_steps, left_svd
from mjsat.errors import DataError, ParameterError
from mjsat.plants.base import Measurement
from mjsat.spec import DeePCConfig

#: OSQP settings of every DeePC solve (tight, warm started, no polishing).
OSQP_SETTINGS = {
    "eps_abs": 1e-7,
    "eps_rel": 1e-7,
    "max_iter": 20000,
    "polishing": False,
    "verbose": False,
    "warm_starting": True,
}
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


@dataclasses.dataclass
class SolveStats:
    """What the solves of one run cost and how they ended (results, never
    inputs): ``solves`` [-], ``solve_time`` [s] summed, ``inaccurate``
    (OSQP *solved inaccurate* but used), ``last_status`` (OSQP's), and the
    solves by path: ``exact`` (the KKT map) and ``qp`` (OSQP)."""

    solves: int = 0
    solve_time: float = 0.0
    inaccurate: int = 0
    last_status: str | None = None
    exact: int = 0
    qp: int = 0


class DeePCProblem:
    """The DeePC QP of eq. deepc_svd built once from data.

    Args:
        data: Input/output data (:class:`mjsat.control.hankel.Dataset`).
        control_dt: The plant's control period [s]; the data's sample
            period must be a whole multiple ``hold`` of it.
        config: T_ini, N, weights, rank, start, solver, torque bounds
            (:class:`mjsat.spec.DeePCConfig`; its sample period is the data's).
        osqp_settings: Overrides of :data:`OSQP_SETTINGS`.
    """

    def __init__(
        self,
        data: Dataset,
        control_dt: float,
        config: DeePCConfig | None = None,
        osqp_settings: dict | None = None,
    ) -> None:
        config = config or DeePCConfig()
        self.config = config
        self.data = data
        self.hold = hold_steps(data.sample_period, control_dt)
        self.t_ini, self.horizon = config.t_ini, config.horizon
        self.q, self.r = config.q, config.r
        self.lambda_g, self.lambda_y = config.lambda_g, config.lambda_y
        self.torque_bounds = config.torque_bounds
        self.solver_name = config.solver
        self.depth = self.t_ini + self.horizon
        built = _built(data, config)
        if "P" not in built:
            self._build(config.rank)
            built.update({name: getattr(self, name) for name in _BUILT_FIELDS})
        self.__dict__.update({name: built[name] for name in _BUILT_FIELDS})
        self.A = np.vstack([self.Up, self.Uf]) if self.torque_bounds else self.Up
        self._settings = {**OSQP_SETTINGS, **(osqp_settings or {})}
        # The exact map needs the planned inputs free given the past: with
        # r < T_ini + N the KKT system is singular or nearly so (cond > 1e14
        # on the paper's data at r = 21), and auto solves as osqp does.
        self.exact = self.solver_name != "osqp" and self.rank_kept >= self.depth
        if self.solver_name == "linear" and not self.exact:
            raise ParameterError(
                f"DeePC solver='linear' needs rank >= T_ini + N = {self.depth}; "
                f"rank={config.rank!r} keeps {self.rank_kept} (use 'auto' or "
                "'osqp')"
            )
        # OSQP only where it can be needed: every step (osqp, or auto without
        # the exact map), or the steps whose exact plan breaks the bounds.
        self._uses_osqp = not self.exact or self.torque_bounds is not None
        if self.exact:
            if "kkt" not in built:
                built["kkt"] = self._kkt_map()
            self._linear_map, self._box_hessian = built["kkt"]
            if self.torque_bounds is not None:
                self._lo, self._hi = self.torque_bounds
        if self._uses_osqp:
            self._setup_solver()
        self.stats = SolveStats()

    # -- construction ----------------------------------------------------
    def _build(self, rank: str | int) -> None:
        """Hankel matrices, SVD, reduction and the constant QP matrices."""
        L, ti = self.depth, self.t_ini
        H = self._hankel()
        if rank == "none":
            Hr, self.singular_values, self.rank_kept = H, None, H.shape[1]
        else:
            W, s = left_svd(H)
            self.singular_values = s
            self.rank_kept = _kept_rank(rank, s)
            Hr = W[:, : self.rank_kept] * s[: self.rank_kept]  # H V1 = W1 Σ1
        self.rank_choice = rank
        self.Up, self.Uf = Hr[:ti], Hr[ti:L]
        self.Yp, self.Yf = Hr[L : L + ti], Hr[L + ti :]
        n = Hr.shape[1]
        P = 2 * (
            self.q * self.Yf.T @ self.Yf
            + self.r * self.Uf.T @ self.Uf
            + self.lambda_y * self.Yp.T @ self.Yp
            + self.lambda_g * np.eye(n)
        )
        self.P = 0.5 * (P + P.T)

    def _hankel(self) -> np.ndarray:
        """[H_L(u); H_L(y)] of the data, after checking length and excitation."""
        L = self.depth
        u, y = self.data.u, self.data.y
        if u.shape != y.shape or u.ndim != 1:
            raise DataError(f"data u {u.shape} and y {y.shape} must be equal-length vectors")
        if u.size - L + 1 < 2 * L:
            raise DataError(
                f"T = {u.size} samples are too few for depth L = {L}: the Hankel "
                f"matrix needs at least 2L = {2 * L} columns, has {u.size - L + 1}"
            )
        self.rank_u = check_persistent_excitation(u, L)
        H = np.vstack([hankel(u, L), hankel(y, L)])
        self.hankel_shape = H.shape
        return H

    def _setup_solver(self) -> None:
        """The OSQP workspace: the g problem (``osqp``) or the bounded
        problem condensed onto the planned inputs (``auto`` with the exact
        map)."""
        self.solver = osqp.OSQP()
        if not self.exact:
            P, A = self.P, self.A
            l, u = self._bounds(np.zeros(self.t_ini))
        else:
            P, A = self._box_hessian, np.eye(self.horizon)
            l, u = np.full(self.horizon, self._lo), np.full(self.horizon, self._hi)
        self.solver.setup(
            sp.triu(sp.csc_matrix(P), format="csc"),
            np.zeros(A.shape[1]),
            sp.csc_matrix(A),
            l,
            u,
            **self._settings,
        )

    def _kkt_map(self) -> tuple[np.ndarray, np.ndarray]:
        """(M, W⁻¹): U_f g* = M z for z = [u_ini; y_ini; r], the optimum of
        the equality-constrained QP (min ½gᵀPg + qᵀg s.t. U_p g = u_ini)
        from its KKT system, and the Hessian W⁻¹ of the QP condensed onto
        the planned inputs (module docstring)."""
        n, m = self.P.shape[0], self.Up.shape[0]
        kkt = np.block([[self.P, self.Up.T], [self.Up, np.zeros((m, m))]])
        inverse = scipy.linalg.solve(kkt, np.eye(n + m), assume_a="sym")[:n]
        G = self.Uf @ inverse  # planned inputs per unit (−q, u_ini)
        from_y = G[:, :n] @ (2 * self.lambda_y * self.Yp.T)
        from_r = (G[:, :n] @ (2 * self.q * self.Yf.T)).sum(axis=1, keepdims=True)
        W = G[:, :n] @ self.Uf.T
        hessian = np.linalg.inv(0.5 * (W + W.T))
        return np.hstack([G[:, n:], from_y, from_r]), 0.5 * (hessian + hessian.T)

    def _bounds(self, u_ini: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.torque_bounds:
            return u_ini.copy(), u_ini.copy()
        lo, hi = self.torque_bounds
        return (
            np.concatenate([u_ini, np.full(self.horizon, lo)]),
            np.concatenate([u_ini, np.full(self.horizon, hi)]),
        )

    def reset(self) -> None:
        """Forget the previous run's solves and OSQP iterates: a reused
        problem must repeat a run bit for bit, as a fresh one does."""
        if self._uses_osqp and self.stats.qp:
            # A new workspace: OSQP adapts its step size (rho) as it solves,
            # so zeroing the iterates alone would not repeat a run.
            self._setup_solver()
        self.stats = SolveStats()

    def solve(self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float) -> np.ndarray | None:
        """Solve the QP for the past ``u_ini`` [N·m], ``y_ini`` [rad] and a
        constant reference [rad]; the planned inputs U_f g (N,) [N·m], or
        None if the solver failed."""
        stats = self.stats
        t0 = time.perf_counter()
        if not self.exact:
            planned = self._solve_qp(u_ini, y_ini, reference)
        else:
            planned = self._linear_map @ np.concatenate([u_ini, y_ini, (float(reference),)])
            if not np.all(np.isfinite(planned)):
                planned = None
            elif self.torque_bounds is not None and not (
                planned.min() >= self._lo and planned.max() <= self._hi
            ):
                planned = self._solve_box(planned)
            else:
                stats.exact += 1
        stats.solve_time += time.perf_counter() - t0
        stats.solves += 1
        return planned

    def _solve_qp(
        self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float
    ) -> np.ndarray | None:
        """One OSQP solve of the g problem (``osqp``; ``auto`` without the
        exact map)."""
        self.stats.qp += 1
        y_r = np.full(self.horizon, float(reference))
        qv = -2 * (self.q * self.Yf.T @ y_r + self.lambda_y * self.Yp.T @ y_ini)
        l, u = self._bounds(u_ini)
        self.solver.update(q=qv, l=l, u=u)
        x = self._osqp_result()
        return None if x is None else self.Uf @ x

    def _solve_box(self, unbounded: np.ndarray) -> np.ndarray | None:
        """One OSQP solve of the condensed bounded QP around the unbounded
        plan ``unbounded`` (``auto``); the plan, clipped to the bounds (it
        may leave them by OSQP's tolerance), or None."""
        self.stats.qp += 1
        self.solver.update(q=-(self._box_hessian @ unbounded))
        x = self._osqp_result()
        return None if x is None else np.clip(x, self._lo, self._hi)

    def _osqp_result(self) -> np.ndarray | None:
        """OSQP's solution after ``solve``, or None unless it is *solved*
        (or *solved inaccurate*, counted) and finite."""
        stats = self.stats
        res = self.solver.solve(raise_error=False)
        status = res.info.status_val
        stats.last_status = res.info.status
        x = res.x
        if x is None or not np.all(np.isfinite(x)) or status not in (_SOLVED, _INACCURATE):
            return None
        if status == _INACCURATE:
            stats.inaccurate += 1
        return x

    def describe(self) -> dict:
        """What was built (JSON-serializable): shapes, rank kept, hold."""
        return {
            "hankel_shape": list(self.hankel_shape),
            "rank_kept": int(self.rank_kept),
            "rank_u": int(self.rank_u),
            "hold": self.hold,
            "exact_map": self.exact,
            "sample_period": self.data.sample_period,
        }


#: What :meth:`DeePCProblem._build` computes from (data, config): shared by
#: the problems built from the same data set and config (never written to).
_BUILT_FIELDS = (
    "rank_u",
    "hankel_shape",
    "singular_values",
    "rank_kept",
    "rank_choice",
    "Up",
    "Uf",
    "Yp",
    "Yf",
    "P",
)
#: Builds kept per process: the Hankel matrix's SVD and the KKT map are most
#: of a build (~10 ms at the paper's size), repeated otherwise for every run
#: on the same data (sweeps, repeated runs, benchmarks).
BUILD_CACHE_SIZE = 8
_BUILDS: collections.OrderedDict[tuple, dict] = collections.OrderedDict()
_BUILDS_LOCK = threading.Lock()


def _built(data: Dataset, config: DeePCConfig) -> dict:
    """The cache entry (possibly empty, to be filled) of the build of
    ``data`` under ``config``'s horizon, weights and rank.  The key holds
    the data set's id and the entry the data set itself, so the id cannot
    be reused by another object while the entry lives."""
    key = (
        id(data),
        config.t_ini,
        config.horizon,
        config.q,
        config.r,
        config.lambda_g,
        config.lambda_y,
        config.rank,
    )
    with _BUILDS_LOCK:  # problems may be built on several threads (mjsat.table)
        entry = _BUILDS.get(key)
        if entry is None or entry["data"] is not data:
            entry = _BUILDS[key] = {"data": data}
        _BUILDS.move_to_end(key)
        while len(_BUILDS) > BUILD_CACHE_SIZE:
            _BUILDS.popitem(last=False)
    return entry


def clear_build_cache() -> None:
    """Forget every cached build (the next problems are built afresh)."""
    with _BUILDS_LOCK:
        _BUILDS.clear()


def _kept_rank(rank: str | int, s: np.ndarray) -> int:
    """Singular values kept under ``rank`` (full, turning or an int r)."""
    nonzero = int(np.sum(s > s[0] * 1e-13))
    if rank == "full":
        return nonzero
    if rank == "turning":
        return turning_point(s)
    if isinstance(rank, str) or not 1 <= rank <= nonzero:
        raise ParameterError(
            f"DeePC rank={rank!r} must lie in [1, {nonzero}] (the Hankel matrix's numerical rank)"
        )
    return int(rank)


class DeePC(Controller):
    """Regularized DeePC (eq. deepc_regu), SVD-reduced (eq. deepc_svd), in
    closed loop: one :meth:`DeePCProblem.solve` per DeePC sample.

    Args:
        problem: The built problem (:meth:`build` makes one from data).
    """

    name = "deepc"

    def __init__(self, problem: DeePCProblem) -> None:
        self.problem = problem
        self.hold = problem.hold
        self.t_ini, self.horizon = problem.t_ini, problem.horizon
        self.start = problem.config.start
        self.reset()

    @classmethod
    def build(
        cls,
        data: Dataset,
        control_dt: float,
        config: DeePCConfig | None = None,
        osqp_settings: dict | None = None,
    ) -> DeePC:
        """The controller on a fresh :class:`DeePCProblem` (see there)."""
        return cls(DeePCProblem(data, control_dt, config, osqp_settings))

    def plan(self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float) -> np.ndarray | None:
        """:meth:`DeePCProblem.solve` of this controller's problem."""
        return self.problem.solve(u_ini, y_ini, reference)

    # -- running ---------------------------------------------------------
    def reset(self) -> None:
        self.problem.reset()
        self._u_ini = np.zeros(self.t_ini)
        self._y_ini = np.zeros(self.t_ini)
        self._filled = 0
        self._calls = 0
        self._torque = 0.0
        self._plan: np.ndarray | None = None
        self._plan_index = 0
        self.solver_failures = 0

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
        # Shifted in place: np.roll allocated two arrays and took ~20 µs of a
        # 27 µs planning step; the plan reads the windows before the next push.
        u, y = self._u_ini, self._y_ini
        u[:-1] = u[1:]
        y[:-1] = y[1:]
        u[-1], y[-1] = torque, angle
        self._filled = min(self._filled + 1, self.t_ini)

    def settings(self) -> dict:
        return {
            "controller": self.name,
            **self.problem.config.to_dict(),
            "sample_period": self.problem.data.sample_period,
            "hold": self.hold,
        }

    def diagnostics(self) -> dict:
        """How the run's solves went, and what was built (results)."""
        stats = self.problem.stats
        return {
            **self.problem.describe(),
            "solver_failures": int(self.solver_failures),
            "solver_inaccurate": int(stats.inaccurate),
            "solves": int(stats.solves),
            "solves_exact": int(stats.exact),
            "solves_qp": int(stats.qp),
            "solve_time_mean": stats.solve_time / stats.solves if stats.solves else 0.0,
        }
