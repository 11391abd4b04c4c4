"""The flexsat tasks on the FE plant: a ``control.Physics`` around ``FEPlant``.

``control.Environment(FEPhysics(params), task)`` is a ``dm_env.Environment``
whose specs are those of the MuJoCo-backed one (the task defines them), so
an agent or a controller runs on both simulators unchanged.  Select it with
``mjsat.suite.load(..., environment_kwargs={"plant": "fe"})``.

One physics step here is one control period of the FE plant (``timestep()``
is ``params.control_dt``), with the torque and disturbance held over it.
"""

from __future__ import annotations

import numpy as np
from dm_control.rl import control

from mjsat.params import Params
from mjsat.plants.base import Disturbance, Measurement, check_torque
from mjsat.plants.fe import FEPlant
from mjsat.suite.backend import Accessors


class FEPhysics(Accessors, control.Physics):
    """The FE plant behind the flexsat backend interface (see
    :mod:`mjsat.suite.backend`) and dm_control's ``control.Physics``."""

    def __init__(self, params: Params | None = None) -> None:
        self.plant = FEPlant(params or Params())
        self._torque = 0.0
        self._disturbance: Disturbance | None = None

    @property
    def params(self) -> Params:
        """The plant's parameters."""
        return self.plant.params

    # -- control.Physics ---------------------------------------------------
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

    def set_control(self, control_input) -> None:
        """Set the hub torque [N·m] (as MuJoCo's ``ctrl`` of ``hub_torque``)."""
        self._torque = check_torque(np.asarray(control_input, dtype=float).reshape(-1)[0])

    def control(self) -> np.ndarray:
        """The held hub torque [N·m] as a (1,) array."""
        return np.array([self._torque])

    # -- the flexsat backend interface --------------------------------------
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
