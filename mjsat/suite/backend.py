"""The backend interface of the flexsat tasks: what a task needs of a physics.

The dm_control suite's physics (``flexsat.Physics`` on MuJoCo,
``flexsat.FEPhysics`` on the FE plant) and the Gymnasium environment's
backends (``mujoco_env.MujocoBackend``, ``fe_env.FEBackend``) implement it,
the MuJoCo pair through one ``mujoco_access.MujocoAccessors``, so the task
logic is written once:

- ``params``: the :class:`~mjsat.params.Params` the physics was built from;
- ``measurement() -> Measurement``: what the sensors give now;
- ``reset_state(hub_angle, hub_rate, tip_deflection, tip_rate)``: the
  plant's initial state (called inside ``reset_context``);
- ``apply(torque, disturbance)``: hold ``torque`` [N·m] and an optional
  :class:`~mjsat.plants.base.Disturbance` over the next control period;
- ``show_reference(angle)``: draw the reference tip angle [rad] in rendered
  frames (a no-op where nothing is rendered).

:func:`gl_error` is the one message for a MuJoCo frame that cannot be
rendered (it names MUJOCO_GL).

:class:`Accessors` adds dm_control's named accessors on top of
``measurement()``.
"""

from __future__ import annotations

import os

from mjsat.errors import SimulationError
from mjsat.plants.base import Measurement


def gl_error(error: BaseException) -> SimulationError:
    """The error for a MuJoCo frame this machine could not render: it names
    MUJOCO_GL, which mjsat never sets (dm_control reads it at import)."""
    return SimulationError(
        f"no OpenGL backend could render a MuJoCo frame "
        f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')}): set MUJOCO_GL=egl (GPU or "
        f"Mesa EGL) or MUJOCO_GL=osmesa (software) before starting Python ({error})"
    )


class Accessors:
    """Named accessors shared by the MuJoCo and FE physics, read from
    ``measurement()`` so that both report the same quantities the same way."""

    def measurement(self) -> Measurement:
        """What the sensors give now (each physics implements it)."""
        raise NotImplementedError

    def hub_angle(self) -> float:
        """Hub angle θ [rad]."""
        return self.measurement().hub_angle

    def hub_rate(self) -> float:
        """Hub rate θ_t [rad/s]."""
        return self.measurement().hub_rate

    def tip_angle(self) -> float:
        """Angle of the hub-to-tip line in the inertial frame [rad]."""
        return self.measurement().tip_angle

    def tip_deflection(self) -> float:
        """Elastic tip deflection y(L) in the hub frame [m]."""
        return self.measurement().tip_deflection

    def root_curvature(self) -> float:
        """Root curvature y_xx(0) [1/m]."""
        return self.measurement().root_curvature

    def root_curvature_rate(self) -> float:
        """Root curvature rate y_xxt(0) [1/(m·s)]."""
        return self.measurement().root_curvature_rate

    def reset_state(self, **state: float) -> None:
        """Set the plant's initial state: :meth:`mjsat.plants.base.Plant.reset`
        of the physics' ``plant``, with its keyword arguments and units."""
        # Each physics has a ``plant``; the mixin does not declare it.
        self.plant.reset(**state)  # type: ignore[attr-defined]
