"""The controller interface: a controller sees only measurements."""

from __future__ import annotations

import abc
import time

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


class Timed(Controller):
    """``controller`` with the wall time of each of its calls [ns]
    (``time.perf_counter_ns`` around the call alone) appended to ``timings``:
    the controller's own time, also where a sensor model wraps this (the
    sensor noise of a scenario is the plant's, not the controller's)."""

    def __init__(self, controller: Controller, timings: list[int]) -> None:
        self.controller, self.timings = controller, timings
        self.name = controller.name

    def reset(self) -> None:
        self.controller.reset()

    def __call__(self, measurement: Measurement, reference: float) -> float:
        start = time.perf_counter_ns()
        tau = self.controller(measurement, reference)
        self.timings.append(time.perf_counter_ns() - start)
        return tau

    def settings(self) -> dict:
        return self.controller.settings()
