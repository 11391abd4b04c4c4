"""The simulators of the hub-beam system, behind one interface."""

from __future__ import annotations

from mjsat.errors import choice_error
from mjsat.params import Params
from mjsat.plants.base import Disturbance, Measurement, Plant
from mjsat.spec import PLANTS

__all__ = ["PLANTS", "Disturbance", "Measurement", "Plant", "check_plant", "make_plant"]


def check_plant(name: str, params: Params) -> None:
    """ParameterError for what :func:`make_plant` would refuse, found
    without building the plant where that can be avoided (the FE plant
    refuses nothing that ``params`` allowed; MuJoCo: :func:`mjsat.mjcf.check_params`)."""
    if name == "fe":
        return
    if name == "mujoco":
        from mjsat import mjcf

        mjcf.check_params(params)
        return
    raise choice_error("plant", name, PLANTS)


def make_plant(name: str, params: Params | None = None, torque_limit: float | None = None) -> Plant:
    """A fresh plant by name (``fe`` or ``mujoco``), its actuator limited
    to ±``torque_limit`` [N·m] if given; MuJoCo is imported only when asked
    for."""
    params = params or Params()
    if name == "fe":
        from mjsat.plants.fe import FEPlant

        return FEPlant(params, torque_limit)
    if name == "mujoco":
        from mjsat.plants.mujoco import MujocoPlant

        return MujocoPlant(params, torque_limit)
    raise choice_error("plant", name, PLANTS)
