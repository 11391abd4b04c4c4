"""A PD law on the hub angle, used to collect DeePC's data (paper, Sec. IV-A).

τ = −kp (θ − θ_d) − kd θ_t.  Feedback of the hub's own angle and rate is
collocated with the torque, so the loop is stable for any kp, kd > 0 in
continuous time; it damps the flexible modes only weakly, which the paper
notes ("the flexible beam vibrating around the desired location").
"""

from __future__ import annotations

import numpy as np

from mjsat.control.base import Controller
from mjsat.plants.base import Measurement, check_torque_limit
from mjsat.spec import PDConfig


def pd_torque(kp: float, kd: float, angle, reference, rate):
    """τ = −kp (θ − θ_d) − kd θ_t [N·m] for gains kp [N·m/rad] and kd
    [N·m·s/rad], angle θ and reference θ_d [rad], rate θ_t [rad/s]: floats,
    or arrays of one value per episode or per sample (elementwise)."""
    return -kp * (angle - reference) - kd * rate


class PD(Controller):
    """τ = −kp (θ − θ_d) − kd θ_t with θ_d the reference [rad].

    The defaults and checks of the gains and the output are
    :class:`~mjsat.spec.PDConfig`'s.  For the paper's plant
    (J + ρL³/3 = 1233 kg·m²) the default gains give the rigid-body loop
    ω = 0.13 rad/s, ζ = 0.63.

    Args:
        kp: Proportional gain [N·m/rad], > 0.
        kd: Derivative gain [N·m·s/rad], > 0.
        output: Angle fed back: ``hub`` (default, collocated) or ``tip``.
        torque_limit: The torque is clipped to ±torque_limit [N·m] (the
            actuator's limit), or not (None).
    """

    name = "pd"

    def __init__(
        self,
        kp: float = PDConfig.kp,
        kd: float = PDConfig.kd,
        output: str = PDConfig.output,
        torque_limit: float | None = None,
    ) -> None:
        config = PDConfig(kp, kd, output)
        self.kp, self.kd, self.output = config.kp, config.kd, config.output
        self.torque_limit = check_torque_limit(torque_limit)

    @classmethod
    def from_config(cls, config: PDConfig, torque_limit: float | None = None) -> PD:
        """The law with ``config``'s gains and output (clipped to
        ±``torque_limit`` [N·m] if given)."""
        return cls(config.kp, config.kd, config.output, torque_limit)

    def __call__(self, measurement: Measurement, reference: float) -> float:
        angle = measurement.hub_angle if self.output == "hub" else measurement.tip_angle
        tau = pd_torque(self.kp, self.kd, angle, reference, measurement.hub_rate)
        limit = self.torque_limit
        if limit is None:
            return tau
        if not isinstance(tau, float):  # a batched plant: one torque per episode
            return np.clip(tau, -limit, limit)
        return min(max(tau, -limit), limit)

    def settings(self) -> dict:
        out = {"controller": self.name, "kp": self.kp, "kd": self.kd, "output": self.output}
        if self.torque_limit is not None:
            out["torque_limit"] = self.torque_limit
        return out
