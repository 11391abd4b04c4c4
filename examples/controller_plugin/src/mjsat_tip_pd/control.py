"""τ = −kp (y_tip − r) − kd θ_t, clipped to the actuator limit the controller is told.

Feeding back the tip angle (non-collocated) with the hub rate's damping: a
small example of the plug-in protocol (mjsat.control.protocol), not a good
controller for the flexible modes.
"""

from __future__ import annotations

import dataclasses
import math

from mjsat.control.base import Controller
from mjsat.control.protocol import Context, controller_factory
from mjsat.plants.base import Measurement


@dataclasses.dataclass(frozen=True)
class TipPDConfig:
    """Attributes:
    kp: Gain on the tip-angle error [N·m/rad], > 0.
    kd: Gain on the hub rate [N·m·s/rad], > 0.
    """

    kp: float = 10.0
    kd: float = 200.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"tip-pd {name}={value!r} must be a finite number > 0")


class TipPD(Controller):
    """The law of the module docstring."""

    name = "tip-pd"

    def __init__(self, kp: float, kd: float, limit: float | None) -> None:
        self.kp, self.kd, self.limit = kp, kd, limit

    def __call__(self, measurement: Measurement, reference: float) -> float:
        tau = -self.kp * (measurement.tip_angle - reference) - self.kd * measurement.hub_rate
        return tau if self.limit is None else min(max(tau, -self.limit), self.limit)

    def settings(self) -> dict:
        return {"controller": self.name, "kp": self.kp, "kd": self.kd, "limit": self.limit}


@controller_factory(TipPDConfig, uses_data=False)
def make(context: Context, config: TipPDConfig) -> Controller:
    """The factory mjsat calls: ``make(context, config) -> Controller``."""
    return TipPD(config.kp, config.kd, context.torque_limit)
