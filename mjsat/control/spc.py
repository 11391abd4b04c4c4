"""SPC, subspace predictive control: DeePC's data, a least-squares predictor,
the same cost.

From DeePC's data set (``context.collect``: the same experiment, samples,
sample period, T_ini and N) with Hankel blocks U_p, Y_p (T_ini rows), U_f,
Y_f (N rows), the multi-step predictor

    ŷ_f = Θ_u u_ini + Θ_y y_ini + Θ_f u_f,
    [Θ_u Θ_y Θ_f] = argmin ‖Y_f − Θ [U_p; Y_p; U_f]‖_F  (least squares)

is identified once.  On noise-free data of an LTI system of order ≤ T_ini,
Θ_f is the block-Toeplitz matrix of its Markov parameters at the sample
period (tests/test_baselines.py).  At each DeePC sample the plan minimizes
DeePC's cost Q‖ŷ_f − r‖² + R‖u_f‖² subject to the input bounds: a QP
½ uᵀHu + fᵀu with H = 2(Q Θ_fᵀΘ_f + R I), solved as DeePC's ``auto`` does
(the exact map without an active bound, OSQP with one:
:mod:`mjsat.control.boxqp`).  Sequencing (hold between samples, u_ini and
y_ini, the start) is DeePC's own (:class:`mjsat.control.deepc.DeePC`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from mjsat.control.base import Controller
from mjsat.control.boxqp import BoxQP
from mjsat.control.deepc import DeePC
from mjsat.control.hankel import Dataset, check_persistent_excitation, hankel, hold_steps
from mjsat.control.protocol import Context, controller_factory
from mjsat.errors import DataError, check_choice, check_number, check_pair, check_whole
from mjsat.spec import START_CHOICES


@dataclasses.dataclass(frozen=True)
class SPCConfig:
    """SPC (module docstring); the defaults are DeePC's under ``reproduce``.

    Attributes:
        t_ini: Past samples T_ini (>= 1).
        horizon: Predicted samples N (>= 1).
        q: Weight on the tip-angle error [1/rad²].
        r: Weight on the torque [1/(N·m)²].
        sample_period: The data's and the controller's sample period [s],
            or ``auto`` (DeePC's rule from a pulse response).
        start: ``rest`` (at rest before t = 0) or ``paper`` (zero torque
            for the first T_ini samples), as DeePC.
        torque_bounds: (lo, hi) [N·m] on the planned inputs, or None: ± the
            actuator limit the controller is told (unbounded without).
    """

    KIND: ClassVar[str] = "spc config"
    t_ini: int = 20
    horizon: int = 20
    q: float = 1000.0
    r: float = 0.25e-3
    sample_period: float | str = "auto"
    start: str = "rest"
    torque_bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("t_ini", "horizon"):
            set_(self, name, check_whole(f"SPC {name}", getattr(self, name), 1))
        for name in ("q", "r"):
            set_(self, name, check_number(f"SPC {name}", getattr(self, name), nonnegative=True))
        if self.sample_period != "auto":
            period = check_number("SPC sample_period", self.sample_period, positive=True)
            set_(self, "sample_period", period)
        check_choice("SPC start", self.start, START_CHOICES)
        if self.torque_bounds is not None:
            set_(self, "torque_bounds", check_pair("SPC torque_bounds", self.torque_bounds, True))

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        if self.torque_bounds is not None:
            out["torque_bounds"] = list(self.torque_bounds)
        return out


def predictor(u: np.ndarray, y: np.ndarray, t_ini: int, horizon: int) -> np.ndarray:
    """Θ = [Θ_u Θ_y Θ_f] (N × (2 T_ini + N)) by least squares from the data
    (module docstring)."""
    depth = t_ini + horizon
    if u.shape != y.shape or u.ndim != 1:
        raise DataError(f"data u {u.shape} and y {y.shape} must be equal-length vectors")
    columns = u.size - depth + 1
    if columns < 2 * t_ini + horizon:
        raise DataError(
            f"T = {u.size} samples are too few for SPC of depth {depth}: the regression "
            f"needs at least {2 * t_ini + horizon} Hankel columns, has {columns}"
        )
    check_persistent_excitation(u, depth)
    Hu, Hy = hankel(u, depth), hankel(y, depth)
    Z = np.vstack([Hu[:t_ini], Hy[:t_ini], Hu[t_ini:]])
    theta, *_ = np.linalg.lstsq(Z.T, Hy[t_ini:].T, rcond=None)
    return theta.T


class SPCProblem:
    """The SPC predictor and its QP, with the interface DeePC's sequencing
    uses (``hold``, ``t_ini``, ``horizon``, ``config``, ``stats``, ``data``,
    ``reset``, ``solve``, ``describe``)."""

    def __init__(
        self,
        data: Dataset,
        control_dt: float,
        config: SPCConfig,
        bounds: tuple[float, float] | None,
    ) -> None:
        self.config, self.data = config, data
        self.hold = hold_steps(data.sample_period, control_dt)
        self.t_ini, self.horizon = config.t_ini, config.horizon
        self.depth = self.t_ini + self.horizon
        self.theta = predictor(data.u, data.y, self.t_ini, self.horizon)
        ti, N = self.t_ini, self.horizon
        past, self.theta_f = self.theta[:, : 2 * ti], self.theta[:, 2 * ti :]
        H = 2 * (config.q * self.theta_f.T @ self.theta_f + config.r * np.eye(N))
        # u* = −H⁻¹ f with f = 2Q Θ_fᵀ (Θ_p [u_ini; y_ini] − r 1): one map of (u_ini, y_ini, r).
        G = np.linalg.solve(H, 2 * config.q * self.theta_f.T)
        self._map = np.hstack([-G @ past, G.sum(axis=1, keepdims=True)])
        # OSQP, as DeePC's ``auto`` solves its condensed bounded QP.
        self.qp = BoxQP(H, bounds, method="osqp")

    @property
    def stats(self):
        return self.qp.stats

    def reset(self) -> None:
        self.qp.reset()

    def solve(self, u_ini: np.ndarray, y_ini: np.ndarray, reference: float) -> np.ndarray | None:
        """The plan (N,) [N·m] for the past and a constant reference [rad]."""
        unbounded = self._map @ np.concatenate([u_ini, y_ini, (float(reference),)])
        if not np.all(np.isfinite(unbounded)):
            return None
        return self.qp.solve(unbounded)

    def describe(self) -> dict:
        return {
            "hold": self.hold,
            "sample_period": self.data.sample_period,
            "predictor_shape": list(self.theta.shape),
        }


class SPC(DeePC):
    """SPC in closed loop, sequenced exactly as DeePC."""

    name = "spc"


@controller_factory(SPCConfig, uses_data=True)
def factory(context: Context, config: SPCConfig) -> Controller:
    """SPC on DeePC's data set for the run (``context.collect``)."""
    bounds = config.torque_bounds
    if bounds is None and context.torque_limit is not None:
        bounds = (-context.torque_limit, context.torque_limit)
    data = context.collect(sample_period=config.sample_period)
    return SPC(SPCProblem(data, context.control_period, config, bounds))  # type: ignore[arg-type]
