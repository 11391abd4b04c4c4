"""Linear MPC on LQG's model and observer (:mod:`mjsat.control.lqg`).

At every control step, from the Kalman estimate x̂ and the error e = x̂ −
r x_unit, the plan u = (u_0 … u_{N−1}) [N·m] minimizes

    Σ_{i=1}^{N−1} e_iᵀ Q_x e_i + e_Nᵀ P_N e_N + R Σ_{i=0}^{N−1} u_i²,
    e_{i+1} = A e_i + B u_i,   lo ≤ u_i ≤ hi,

with LQG's weights (Q_x = Q c_tipᵀ c_tip, the paper's Q and R) and the
terminal weight P_N = the LQR's DARE solution (``terminal="lqr"``, then the
unconstrained plan's first input is the LQR's for any N) or Q_x
(``terminal="none"``: it tends to the LQR's as N grows).  Condensed,
e_i = A^i e + Σ_j A^(i−1−j) B u_j, it is the QP ½ uᵀ H u + (F e)ᵀ u with
constant H and F (:mod:`mjsat.control.boxqp`): the exact map u* = −H⁻¹F e
when no bound is active; when one is, the exact active-set method warm
started from the previous plan's active set (``solver="active_set"``, OSQP
taking over the rare solve it does not finish, counted) or OSQP warm started
from the previous plan (``solver="osqp"``).  The first input is applied; the
bounds are the actuator limit the controller is told (or ``torque_bounds``).
``oracle = true`` designs model and observer on the TRUE plant's parameters.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from mjsat.control.base import Controller
from mjsat.control.boxqp import METHODS, BoxQP
from mjsat.control.lqg import Design, DesignConfig, Observer, _check_weights, design
from mjsat.control.lqg import design_model as _design_model
from mjsat.control.protocol import Context, controller_factory
from mjsat.errors import ParameterError, check_choice, check_pair
from mjsat.plants.base import Measurement

TERMINALS = ("lqr", "none")
SOLVERS = METHODS
#: Control periods planned by default (5 s): under the saturation scenario's
#: ±0.5 N·m, N = 20 never settles (cost 3335.5), N = 100 settles in 45.25 s
#: (2562.9), N = 400 in 35.25 s (2490.0) at 1.4× the run time with the
#: active-set solver, ~50× with OSQP (docs/BASELINES.md).
HORIZON = 100


@dataclasses.dataclass(frozen=True)
class MPCConfig(DesignConfig):
    """Linear MPC (module docstring); the design fields are LQG's.

    Attributes:
        modes, q, r, outputs, process_noise, model_noise, oracle: As
            :class:`mjsat.control.lqg.DesignConfig`.
        horizon: N, control periods planned (>= 1).
        terminal: ``lqr`` (terminal weight P of the LQR) or ``none``.
        torque_bounds: (lo, hi) [N·m] on the planned inputs, or None: ±
            the actuator limit the controller is told (unbounded without).
        solver: The bounded QP's method, ``active_set`` (exact) or ``osqp``
            (:mod:`mjsat.control.boxqp`).
    """

    KIND: ClassVar[str] = "mpc config"
    horizon: int = HORIZON
    terminal: str = "lqr"
    torque_bounds: tuple[float, float] | None = None
    solver: str = "active_set"

    def __post_init__(self) -> None:
        _check_weights("MPC", self)
        h = self.horizon
        if isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= 2000:
            raise ParameterError(f"MPC horizon={h!r} must be an integer in [1, 2000]")
        check_choice("MPC terminal", self.terminal, TERMINALS)
        check_choice("MPC solver", self.solver, SOLVERS)
        if self.torque_bounds is not None:
            lo, hi = check_pair("MPC torque_bounds", self.torque_bounds)
            if not lo < 0 < hi:
                raise ParameterError(f"MPC torque_bounds={[lo, hi]!r} must have lo < 0 < hi")
            object.__setattr__(self, "torque_bounds", (lo, hi))


def condensed(d: Design, horizon: int, terminal: str) -> tuple[np.ndarray, np.ndarray]:
    """(H, F) of the condensed QP ½ uᵀHu + (F e)ᵀu over the N inputs.

    Q_x = Q c_tipᵀ c_tip has rank one, so the stage costs are Q (c_tip e_i)²:
    the tip angle's Markov parameters c A^m B make a Toeplitz matrix
    (O(N²) memory, for long horizons too); the terminal weight P acts on
    e_N = A^N e + [A^(N−1)B … B] u."""
    A, b = d.model.A, d.model.B[:, 0]
    nx, N = A.shape[0], horizon
    tip = np.sqrt(d.q) * d.tip  # √Q c_tip, the root of the rank-one Q_x
    columns = np.empty((N, nx))  # A^m B, m = 0 … N−1
    columns[0] = b
    for m in range(1, N):
        columns[m] = A @ columns[m - 1]
    markov = columns @ tip  # √Q c A^m B
    rows = np.empty((N, nx))  # √Q c A^i, i = 1 … N
    rows[0] = tip @ A
    for i in range(1, N):
        rows[i] = rows[i - 1] @ A
    stages = N if terminal == "none" else N - 1
    # Row i−1 (state e_i) of the outputs: Σ_j<i √Q c A^(i−1−j) B u_j.
    lag = np.subtract.outer(np.arange(stages), np.arange(N))
    G = np.where(lag >= 0, markov[np.clip(lag, 0, N - 1)], 0.0)
    H = 2 * (G.T @ G + d.r * np.eye(N))
    F = 2 * G.T @ rows[:stages]
    if terminal == "lqr":
        last = columns[::-1].T  # e_N's response to u: [A^(N−1)B … B]
        AN = np.linalg.matrix_power(A, N)
        H += 2 * last.T @ d.P @ last
        F += 2 * last.T @ d.P @ AN
    return 0.5 * (H + H.T), F


class MPC(Observer):
    """Receding-horizon control on the Kalman estimate (module docstring).

    Args:
        design: LQG's design (model, observer, weights).
        horizon, terminal, solver: As :class:`MPCConfig`.
        bounds: (lo, hi) [N·m] of the planned inputs, or None.
        torque_limit: The clip on the applied torque [N·m], or None.
    """

    name = "mpc"

    def __init__(
        self,
        design: Design,
        horizon: int = HORIZON,
        terminal: str = "lqr",
        bounds: tuple[float, float] | None = None,
        torque_limit: float | None = None,
        solver: str = "active_set",
    ) -> None:
        self.horizon, self.terminal = horizon, terminal
        H, F = condensed(design, horizon, terminal)
        #: The unconstrained plan per unit error state: u* = −gain @ e.
        self.gain = np.linalg.solve(H, F)
        self.qp = BoxQP(H, bounds, method=solver)
        self._x_unit = design.x_unit
        self.solver_failures = 0
        super().__init__(design, torque_limit)

    def reset(self) -> None:
        super().reset()
        self.qp.reset()
        self._plan: np.ndarray | None = None
        self._index = 0
        self.solver_failures = 0

    def plan(self, estimate: np.ndarray, reference: float) -> np.ndarray | None:
        """The bounded plan (N,) [N·m] from the estimate, or None (failed)."""
        return self.qp.solve(-(self.gain @ (estimate - reference * self._x_unit)))

    def __call__(self, measurement: Measurement, reference: float) -> float:
        planned = self.plan(self.update(measurement), reference)
        if planned is None:
            # Keep to the previous plan's next input (zero without one).
            self.solver_failures += 1
            self._index += 1
            ok = self._plan is not None and self._index < self.horizon
            torque = float(self._plan[self._index]) if ok else 0.0  # type: ignore[index]
        else:
            self._plan, self._index = planned, 0
            torque = float(planned[0])
        return self.hold(torque)

    def settings(self) -> dict:
        out = {
            "controller": self.name,
            "modes": len(self.design.model.states) // 2 - 1,
            "horizon": self.horizon,
            "terminal": self.terminal,
            "bounds": None if self.qp.bounds is None else list(self.qp.bounds),
            "solver": self.qp.method,
        }
        if self.torque_limit is not None:
            out["torque_limit"] = self.torque_limit
        return out

    def diagnostics(self) -> dict:
        """Solve counts of the run: ``solves_qp`` had an active bound;
        ``solver_iterations`` (summed) and ``solver_iterations_max`` are the
        active-set method's guesses, ``solver_fallbacks`` its solves OSQP took
        over and ``solver_approximate`` those of them left to OSQP's tolerance
        (:class:`mjsat.control.boxqp.BoxStats`)."""
        stats = self.qp.stats
        return {
            "solver_failures": int(self.solver_failures),
            "solver_inaccurate": int(stats.inaccurate),
            "solver_fallbacks": int(stats.fallbacks),
            "solver_approximate": int(stats.approximate),
            "solver_iterations": int(stats.iterations),
            "solver_iterations_max": int(stats.max_iterations),
            "solves": int(stats.solves),
            "solves_exact": int(stats.exact),
            "solves_qp": int(stats.qp),
        }


@controller_factory(MPCConfig, uses_data=False)
def factory(context: Context, config: MPCConfig) -> Controller:
    """MPC on the assumed (or, ``oracle``, the true) reduced model."""
    bounds = config.torque_bounds
    limit = context.torque_limit
    if bounds is None and limit is not None:
        bounds = (-limit, limit)
    d = design(_design_model(context, config), config)
    return MPC(d, config.horizon, config.terminal, bounds, limit, config.solver)
