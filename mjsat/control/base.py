"""The controller interface: a controller sees only measurements."""

from __future__ import annotations

import abc

from mjsat.plants.base import Measurement


class Controller(abc.ABC):
    """Maps a :class:`Measurement` and a reference [rad] to a torque [N·m]."""

    #: Short name used in paths, tables and the CLI.
    name: str = "controller"

    def reset(self) -> None:
        """Forget everything from a previous run."""

    @abc.abstractmethod
    def __call__(self, measurement: Measurement, reference: float) -> float:
        """The torque [N·m] to hold over the next control period."""

    def settings(self) -> dict:
        """The controller's settings (JSON-serializable), for records."""
        return {"controller": self.name}


class ZeroTorque(Controller):
    """No control: zero torque (the ``none`` controller)."""

    name = "none"

    def __call__(self, measurement: Measurement, reference: float) -> float:
        return 0.0
