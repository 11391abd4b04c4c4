"""Noisy sensors between a plant and its controller.

The controller sees each measured signal plus a measurement error (the
``sensor_noise`` scenario's model, :func:`mjsat.scenarios.sensor_noise`);
the plant, the recorded trajectory and the metrics stay the true ones.
The errors are added by :func:`mjsat.scenarios.sensed`, the one place a
measurement meets its sensors (re-exported here).
"""

from __future__ import annotations

import numpy as np

from mjsat.control.base import Controller
from mjsat.errors import ParameterError
from mjsat.plants.base import Measurement
from mjsat.scenarios import SENSED, sensed

__all__ = ["NoisySensors", "sensed"]


class NoisySensors(Controller):
    """``controller`` behind noisy sensors: at its k-th call it sees the
    measurement plus ``errors[k]``.

    Args:
        controller: Any controller.
        errors: (K, 6) measurement errors, row k for control step k
            (:func:`mjsat.scenarios.sensor_noise`).
    """

    def __init__(self, controller: Controller, errors: np.ndarray) -> None:
        errors = np.asarray(errors, dtype=float)
        if errors.ndim != 2 or errors.shape[1] != len(SENSED):
            raise ParameterError(
                f"sensor errors of shape {errors.shape} must be (K, {len(SENSED)})"
            )
        self.controller, self.errors = controller, errors
        self.name = controller.name
        self._k = 0

    def reset(self) -> None:
        self._k = 0
        self.controller.reset()

    def __call__(self, measurement: Measurement, reference: float) -> float:
        if self._k >= len(self.errors):
            raise ParameterError(
                f"sensor errors hold {len(self.errors)} steps; step {self._k} asked for one more"
            )
        errors = self.errors[self._k]
        self._k += 1
        return self.controller(sensed(measurement, errors), reference)

    def settings(self) -> dict:
        return {**self.controller.settings(), "sensor_noise": True}
