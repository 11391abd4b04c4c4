"""The MuJoCo plant behind the flexsat backend interface, without dm_control.

:class:`MujocoBackend` steps the generated model's ``MjData`` (that of a
:class:`~mjsat.plants.mujoco.MujocoPlant`) exactly as the dm_control suite's
``flexsat.Physics`` does, call for call, so the Gymnasium environment on
MuJoCo gives the suite's episodes bit for bit (tests/test_gym.py) while
loading neither dm_control nor an OpenGL library.  dm_control is imported
only when a frame is rendered (:meth:`MujocoBackend.render`, through a
``flexsat.Physics`` on the same ``MjData``).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mjsat.errors import SimulationError
from mjsat.params import Params
from mjsat.plants.mujoco import MujocoPlant
from mjsat.suite.backend import gl_error
from mjsat.suite.mujoco_access import MujocoAccessors


class MujocoBackend(MujocoAccessors):
    """The generated MuJoCo model behind the flexsat backend interface."""

    def __init__(self, params: Params | None = None) -> None:
        self._plant = MujocoPlant(params or Params())
        self.model, self.data = self._plant.model, self._plant.data
        self._physics: Any = None  # a dm_control Physics, built by the first render

    def reset(self) -> None:
        """dm_control's ``Physics.reset``: reset data, forward without actuation."""
        mujoco.mj_resetData(self.model, self.data)
        self._forward_unactuated()

    def after_reset(self) -> None:
        """dm_control's ``Physics.after_reset``: forward without actuation."""
        self._forward_unactuated()

    def _forward_unactuated(self) -> None:
        flags = self.model.opt.disableflags
        self.model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_ACTUATION
        try:
            mujoco.mj_forward(self.model, self.data)
        finally:
            self.model.opt.disableflags = flags

    def step(self) -> None:
        """One control period as dm_control's legacy ``Physics.step`` does it
        for Euler: finish the step begun by the last ``mj_step1``, take the
        other sub-steps, then ``mj_step1`` (a SimulationError where dm_control
        would raise its PhysicsError)."""
        nstep = self.plant.nstep
        before = self.data.warning.number.copy()
        if self.model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
            mujoco.mj_step2(self.model, self.data)
            if nstep > 1:
                mujoco.mj_step(self.model, self.data, nstep - 1)
        else:
            mujoco.mj_step(self.model, self.data, nstep)
        mujoco.mj_step1(self.model, self.data)
        # dm_control's check_invalid_state: any new MuJoCo warning is fatal.
        new = np.flatnonzero(self.data.warning.number > before)
        if new.size:
            names = ", ".join(mujoco.mjtWarning(int(i)).name for i in new)
            raise SimulationError(f"MuJoCo warned {names} at t = {self.data.time:.6g} s")

    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    def render(self, height: int, width: int, camera: str) -> np.ndarray:
        """An RGB frame from ``camera``: the first call imports dm_control
        (and, through MUJOCO_GL, an OpenGL library)."""
        if self._physics is None:
            try:
                from mjsat.suite.flexsat import Physics  # only a rendered frame needs it
            except (ImportError, RuntimeError) as error:  # dm_control found no GL backend
                raise gl_error(error) from error
            self._physics = Physics._on(self.plant)
        return self._physics.render(height=height, width=width, camera_id=camera)
