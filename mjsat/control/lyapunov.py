"""The paper's Lyapunov boundary control law (Section IV-B, Appendix B).

With e = θ − θ_d (the hub angle's error; the appendix: "e = 0 ⟺ θ = θ_d")
and Δ = J θ_t + a2 (−y_xx(0) + a1 e), the law is, exactly as printed,

    τ = (−EI y_xx(0) + a2 y_xxt(0) − a1 a2 θ_t) − (EI / a2) θ_t − k1 Δ
        + k2 (J θ_t + a2 y_xx(0) − a1 a2 e).

Note the last bracket is not Δ (the signs of its last two terms differ);
the paper prints it this way in Section IV-B and in Appendix B, and with
k2 = 2.1e-10 it contributes < 1e-5 of the torque either way.

EI and J are the values the controller *assumes* (the nominal ones in the
uncertainty scenario), never the plant's.  The law needs y_xx(0) and
y_xxt(0); how they are obtained is a documented option (``curvature``):

- ``sensor``: the plant's Measurement.root_curvature / root_curvature_rate
  (on the FE plant: the Hermite shape functions' second derivative at the
  root of the first element, and its rate from the nodal velocities).
- ``hub_balance``: from the hub's equation J θ_tt − EI y_xx(0) = τ, with
  θ_tt the backward difference of the measured hub rate over the last
  control period and τ the torque held over it:
  EI y_xx(0) ≈ J (θ_t,k − θ_t,k−1)/dt − τ_k−1 (an average over the last
  period, so half a period late); its rate by a backward difference.
- ``difference``: y_xx(0) from the sensor, y_xxt(0) by a backward
  difference of it over one control period.
- ``none``: y_xx(0) = y_xxt(0) = 0 in the law, i.e. the root-strain terms
  dropped.  Not the paper's law: a diagnostic that leaves the hub-angle
  PD part, τ = −(k1 + k2) a1 a2 e − (a1 a2 + EI/a2 + k1 J − k2 J) θ_t (the k2
  terms included); docs/REPRODUCTION.md shows it reproduces the paper's
  Lyapunov settling time, which the law as printed does not.

:func:`admissible_gains` checks the paper's conditions on (a1, a2, a3, a4,
k1, k2, δ, η); :func:`paper_construction` builds admissible a3, a4, δ, η
for given gains by the paper's own route; :func:`k2_bound` is the paper's
bound on k2.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjsat.control.base import Controller
from mjsat.errors import SimulationError
from mjsat.params import Params
from mjsat.plants.base import Measurement, check_torque_limit
from mjsat.spec import LyapunovConfig


@dataclasses.dataclass(frozen=True)
class LyapunovGains:
    """The paper's gains (Section IV-B): a1 = 0.0428, a2 = 3000, k1 = 0.1,
    k2 = 2.1e-10 (the paper gives no units; in SI, with τ in [N·m], a2·y_xxt(0)
    makes a2 [N·m²·s] and a1·e makes a1 [1/(m·rad)]).  The defaults and
    checks are :class:`~mjsat.spec.LyapunovConfig`'s."""

    a1: float = LyapunovConfig.a1
    a2: float = LyapunovConfig.a2
    k1: float = LyapunovConfig.k1
    k2: float = LyapunovConfig.k2

    def __post_init__(self) -> None:
        config = LyapunovConfig(a1=self.a1, a2=self.a2, k1=self.k1, k2=self.k2)
        for name in ("a1", "a2", "k1", "k2"):
            object.__setattr__(self, name, getattr(config, name))

    @classmethod
    def from_config(cls, config: LyapunovConfig) -> LyapunovGains:
        """The gains of ``config``."""
        return cls(config.a1, config.a2, config.k1, config.k2)


def control_law(
    gains: LyapunovGains, EI: float, J: float, e: float, theta_t: float, yxx0: float, yxxt0: float
) -> float:
    """The paper's τ(t) [N·m] for error e [rad], hub rate θ_t [rad/s], root
    curvature y_xx(0) [1/m] and its rate y_xxt(0) [1/(m·s)]."""
    a1, a2, k1, k2 = gains.a1, gains.a2, gains.k1, gains.k2
    delta = J * theta_t + a2 * (-yxx0 + a1 * e)
    return (
        (-EI * yxx0 + a2 * yxxt0 - a1 * a2 * theta_t)
        - EI / a2 * theta_t
        - k1 * delta
        + k2 * (J * theta_t + a2 * yxx0 - a1 * a2 * e)
    )


class Lyapunov(Controller):
    """The paper's boundary control law on the parameters it assumes.

    Args:
        params: The parameters the controller assumes (EI, J; rho and L are
            only used by the admissibility check).
        gains: a1, a2, k1, k2 (default: the paper's).
        curvature: How y_xx(0), y_xxt(0) are obtained: one of
            ``sensor`` (default), ``hub_balance``, ``difference``, ``none``.
        error: ``hub`` (default, the paper's e = θ − θ_d) or ``tip``
            (e = tip angle − θ_d, an option for comparison).
        torque_limit: The torque is clipped to ±torque_limit [N·m] (the
            actuator's limit), or not (None).
    """

    name = "lyapunov"

    def __init__(
        self,
        params: Params | None = None,
        gains: LyapunovGains | None = None,
        curvature: str = LyapunovConfig.curvature,
        error: str = LyapunovConfig.error,
        torque_limit: float | None = None,
    ) -> None:
        LyapunovConfig(curvature=curvature, error=error)  # the config's checks
        self.params = params or Params()
        self.gains = gains or LyapunovGains()
        self.curvature = curvature
        self.error = error
        self.torque_limit = check_torque_limit(torque_limit)
        self.reset()

    @classmethod
    def from_config(
        cls, config: LyapunovConfig, assumed: Params, torque_limit: float | None = None
    ) -> Lyapunov:
        """The law with ``config``'s gains and options on the parameters
        the controller assumes, ``assumed`` (clipped to ±``torque_limit``
        [N·m] if given)."""
        gains = LyapunovGains.from_config(config)
        return cls(assumed, gains, config.curvature, config.error, torque_limit)

    def reset(self) -> None:
        self._previous: Measurement | None = None
        self._previous_torque = 0.0
        self._previous_yxx: float | None = None

    def _root(self, m: Measurement) -> tuple[float, float]:
        """(y_xx(0) [1/m], y_xxt(0) [1/(m·s)]) by the chosen source."""
        if self.curvature == "sensor":
            return m.root_curvature, m.root_curvature_rate
        if self.curvature == "none":
            return 0.0, 0.0
        prev = self._previous
        dt = None if prev is None else m.time - prev.time
        if self.curvature == "difference":
            yxx = m.root_curvature
            rate = 0.0 if prev is None or not dt else (yxx - prev.root_curvature) / dt
            return yxx, rate
        # hub_balance: the hub equation averaged over the last control period.
        if prev is None or not dt:
            yxx = 0.0  # at rest before the first step: no bending moment known
        else:
            theta_tt = (m.hub_rate - prev.hub_rate) / dt
            yxx = (self.params.J * theta_tt - self._previous_torque) / self.params.EI
        last = self._previous_yxx
        rate = 0.0 if (last is None or not dt) else (yxx - last) / dt
        self._previous_yxx = yxx
        return yxx, rate

    def __call__(self, measurement: Measurement, reference: float) -> float:
        yxx0, yxxt0 = self._root(measurement)
        angle = measurement.hub_angle if self.error == "hub" else measurement.tip_angle
        tau = control_law(
            self.gains,
            self.params.EI,
            self.params.J,
            angle - reference,
            measurement.hub_rate,
            yxx0,
            yxxt0,
        )
        if not isinstance(tau, float):  # a batched plant: one torque per episode
            return self._batch(measurement, np.asarray(tau, dtype=float))
        if not math.isfinite(tau):
            raise SimulationError(
                f"Lyapunov torque is not finite at t={measurement.time:.3f} s: "
                f"the closed loop diverged"
            )
        limit = self.torque_limit
        if limit is not None:
            tau = min(max(tau, -limit), limit)
        self._previous = measurement
        self._previous_torque = tau
        return float(tau)

    def _batch(self, measurement: Measurement, tau: np.ndarray) -> np.ndarray:
        """The law's (B,) torques [N·m] for a batch of episodes, clipped to the limit."""
        if not np.isfinite(tau).all():
            bad = int(np.flatnonzero(~np.isfinite(tau))[0])
            raise SimulationError(
                f"Lyapunov torque of episode {bad} is not finite at "
                f"t={float(measurement.time):.3f} s: the closed loop diverged"
            )
        if self.torque_limit is not None:
            tau = np.clip(tau, -self.torque_limit, self.torque_limit)
        self._previous = measurement
        self._previous_torque = tau  # type: ignore[assignment]
        return tau

    def settings(self) -> dict:
        out = {
            "controller": self.name,
            **dataclasses.asdict(self.gains),
            "curvature": self.curvature,
            "error": self.error,
            "assumed_EI": self.params.EI,
            "assumed_J": self.params.J,
        }
        if self.torque_limit is not None:
            out["torque_limit"] = self.torque_limit
        return out


# -- the paper's admissibility conditions --------------------------------
def conditions(
    gains: LyapunovGains,
    a3: float,
    a4: float,
    delta: float,
    eta: float,
    params: Params | None = None,
) -> dict[str, float]:
    """The left-hand sides of the paper's conditions (Appendix B, the full
    list before the simplification a4 = 2 k2 a1 a2²/EI); each must be > 0
    (``c6_curvature`` ≥ 0).  All a_i, k_i, δ, η must also be > 0."""
    p = params or Params()
    EI, J, rho, L = p.EI, p.J, p.rho, p.L
    a1, a2, k2 = gains.a1, gains.a2, gains.k2
    pi2 = math.pi**2
    return {
        "c1_kinetic": 1.0 - L * a3 - a4,
        "c2_strain": EI / 2 - 2 * rho * L**3 * a3 / pi2 - 8 * rho * L**4 * a4 / pi2**2,
        "c3_error": EI * a1 / 2 - 2 * rho * L**3 * a4 / pi2,
        "c4_rate": J * EI / a2
        - k2 * J**2
        - rho * L**2 * a3 / (2 * delta)
        - 2 * rho * L**3 * a4 / 3,
        "c5_velocity": (1 - L * delta) * a3 - 4 * a4,
        "c6_curvature": k2 * a2**2 - eta * k2 * a1 * a2**2 + EI * eta * a4 / 2 - L * EI * a3 / 2,
        "c7_cross": k2 * a1**2 * a2**2 - k2 * a1 * a2**2 / eta + EI * a4 / (2 * eta),
    }


def admissible_gains(
    gains: LyapunovGains, *multipliers: float, params: Params | None = None
) -> bool:
    """True if ``gains`` with the ``multipliers`` a3, a4, δ, η satisfy every
    condition of Appendix B (:func:`conditions`)."""
    a3, a4, delta, eta = multipliers
    if min(a3, a4, delta, eta) <= 0:
        return False
    c = conditions(gains, a3, a4, delta, eta, params)
    # c6 may hold with equality (the paper's construction): allow rounding.
    tol = 1e-12 * gains.k2 * gains.a2**2
    return all(v > 0 for k, v in c.items() if k != "c6_curvature") and c["c6_curvature"] >= -tol


def paper_construction(
    gains: LyapunovGains | None = None, params: Params | None = None, eta: float = 1.0
) -> dict[str, float] | None:
    """a3, a4 by the paper's own route (Appendix B, after Rad 2018):
    a4 = 2 k2 a1 a2² / EI (cancels the e·y_xx(0) cross term, so any η > 0
    works) and a3 = 2 k2 a2² / (L EI) (the y_xx²(0) term vanishes); then δ
    must lie in the interval where conditions c4 and c5 hold:
    δ > ρ L² a3 / (2 (J EI/a2 − k2 J² − 2ρL³a4/3)) and δ < (1 − 4 a4/a3)/L.

    Returns {a3, a4, eta, delta_min, delta_max, delta} (δ the interval's
    geometric mean, checked against every condition) or None when the
    interval is empty or another condition fails.
    """
    gains = gains or LyapunovGains()
    p = params or Params()
    a1, a2, k2 = gains.a1, gains.a2, gains.k2
    a4 = 2 * k2 * a1 * a2**2 / p.EI
    a3 = 2 * k2 * a2**2 / (p.L * p.EI)
    room = p.J * p.EI / a2 - k2 * p.J**2 - 2 * p.rho * p.L**3 * a4 / 3
    if room <= 0:
        return None
    delta_min = p.rho * p.L**2 * a3 / (2 * room)
    delta_max = (1 - 4 * a4 / a3) / p.L
    if not 0 < delta_min < delta_max:
        return None
    delta = math.sqrt(delta_min * delta_max)
    if not admissible_gains(gains, a3, a4, delta, eta, params=p):
        return None
    return {
        "a3": a3,
        "a4": a4,
        "eta": eta,
        "delta_min": delta_min,
        "delta_max": delta_max,
        "delta": delta,
    }


def k2_bound(a1: float, a2: float, delta: float, params: Params | None = None) -> float:
    """The paper's upper bound on k2 (Appendix B: k2 = ε2 · min(...),
    ε2 in (0, 1)) for given a1, a2 [-] and δ [1/m]."""
    p = params or Params()
    EI, J, rho, L = p.EI, p.J, p.rho, p.L
    pi2 = math.pi**2
    return min(
        EI / (2 * a2**2 * (a1 + 1)),
        pi2**2 * EI**2 / (8 * rho * L**2 * a2**2 * (4 * L**2 * a1 + pi2)),
        pi2 * EI**2 / (8 * rho * L**3 * a2**2),
        3
        * J
        * EI**2
        * delta
        / (
            a2 * (4 * rho * L**3 * delta * a1 * a2**2 + 3 * EI * J**2 * delta + 3 * rho * L * a2**2)
        ),
    )
