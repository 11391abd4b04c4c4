"""The FE plant behind the flexsat backend interface, without dm_control.

:class:`FEBackend` holds an :class:`~mjsat.plants.fe.FEPlant` and implements
the interface of :mod:`mjsat.suite.backend`; the Gymnasium environment
drives it directly, and the dm_control suite's ``FEPhysics``
(:mod:`mjsat.suite.flexsat`) adds ``control.Physics`` on top, so that
``mjsat.suite.load(..., environment_kwargs={"plant": "fe"})`` has the specs of
the MuJoCo-backed environment.

One physics step here is one control period of the FE plant (``timestep()``
is ``params.control_dt``), with the torque and disturbance held over it.
"""

from __future__ import annotations

import numpy as np

from mjsat.params import Params
from mjsat.plants.base import Disturbance, Measurement, check_torque
from mjsat.plants.fe import FEPlant
from mjsat.suite.backend import Accessors


class FEBackend(Accessors):
    """The FE plant behind the flexsat backend interface (see
    :mod:`mjsat.suite.backend`)."""

    def __init__(self, params: Params | None = None) -> None:
        self.plant = FEPlant(params or Params())
        self._torque = 0.0
        self._disturbance: Disturbance | None = None

    @property
    def params(self) -> Params:
        """The plant's parameters."""
        return self.plant.params

    def step(self, n_sub_steps: int = 1) -> None:
        """Advance ``n_sub_steps`` control periods with the held torque."""
        for _ in range(n_sub_steps):
            self.plant.step(self._torque, self._disturbance)

    def time(self) -> float:
        """Simulation time [s]."""
        return self.plant.time

    def timestep(self) -> float:
        """One physics step is one control period [s]."""
        return self.params.control_dt

    def reset(self) -> None:
        """Rest at the origin, no torque, no disturbance."""
        self.plant.reset()
        self._torque = 0.0
        self._disturbance = None

    def after_reset(self) -> None:
        """Nothing to recompute: the FE state is complete after a reset."""

    def measurement(self) -> Measurement:
        """The FE plant's measurement of the current state."""
        return self.plant.measure()

    def beam_points(self, n: int = 21) -> np.ndarray:
        """(n, 3) inertial positions [m] along the appendage, root first."""
        return self.plant.beam_points(n)

    def apply(self, torque: float, disturbance: Disturbance | None = None) -> None:
        """Hold ``torque`` [N·m] and ``disturbance`` over the next period."""
        self._torque = check_torque(torque)
        self._disturbance = disturbance

    def show_reference(self, angle: float) -> None:
        """Nothing to draw: the FE physics does not render."""
