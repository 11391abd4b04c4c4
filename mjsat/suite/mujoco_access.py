"""The flexsat backend interface on a MuJoCo plant: what both MuJoCo physics share.

:class:`MujocoAccessors` reads and loads the ``MjData`` of the physics'
:class:`~mjsat.plants.mujoco.MujocoPlant` as the plant itself does.  The
Gymnasium environment's :class:`~mjsat.suite.mujoco_env.MujocoBackend` and
the dm_control suite's :class:`~mjsat.suite.flexsat.Physics` add their
stepping on top, so their measurements, loads and reference marker are one
implementation.  Loads MuJoCo, not dm_control.
"""

from __future__ import annotations

import math

import numpy as np

from mjsat import mjcf
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants.base import Disturbance, Measurement, check_torque
from mjsat.plants.mujoco import MujocoPlant, beam_points, measurement
from mjsat.suite.backend import Accessors


class MujocoAccessors(Accessors):
    """The backend interface read from and applied to the ``MjData`` of the
    physics' ``plant`` (a :class:`~mjsat.plants.mujoco.MujocoPlant`), as the
    plant itself reads and loads it: this backend's, and the dm_control
    suite's ``flexsat.Physics`` on the same kind of plant."""

    _plant: MujocoPlant | None = None

    @property
    def plant(self) -> MujocoPlant:
        """The MujocoPlant whose MjData this physics runs on."""
        if self._plant is None:
            raise ParameterError(
                "flexsat Physics has no plant; build it with Physics.from_params(params)"
            )
        return self._plant

    @property
    def params(self) -> Params:
        """The parameters as simulated (``mujoco_timestep`` resolved)."""
        return self.plant.params

    def measurement(self) -> Measurement:
        """The plant's measurement of the current state."""
        plant = self.plant
        return measurement(plant.model, plant.data, plant.params, layout=plant.layout)

    def beam_points(self, n: int = 21) -> np.ndarray:
        """(n, 3) inertial positions [m] along the appendage, root first."""
        plant = self.plant
        return beam_points(plant.model, plant.data, plant.params, n, plant.layout)

    def apply(self, torque: float, disturbance: Disturbance | None = None) -> None:
        """Hold ``torque`` [N·m] and ``disturbance`` over the next period,
        applied as the MuJoCo plant applies them."""
        self.plant.apply(check_torque(torque), disturbance)

    def show_reference(self, angle: float) -> None:
        """Turn the reference marker, the mocap body ``mjcf.REFERENCE_BODY``,
        to tip angle ``angle`` [rad] about z (visual only; reset to 0 by
        ``reset_state``)."""
        model = self.plant.model
        mocap = model.body_mocapid[model.body(mjcf.REFERENCE_BODY).id]
        self.plant.data.mocap_quat[mocap] = [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]
