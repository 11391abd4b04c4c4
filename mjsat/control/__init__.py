"""Controllers, independent of any plant's internals, built from their typed
configs (:mod:`mjsat.spec`): :func:`build_controller` is the one factory.

The presets (``as_written``: the paper read literally; ``reproduce``: the
documented departures of docs/REPRODUCTION.md) are config values, made by
:func:`mjsat.spec.preset_config`.
"""

from __future__ import annotations

from mjsat.control.base import Controller, ZeroTorque
from mjsat.control.deepc import DeePC
from mjsat.control.hankel import Dataset
from mjsat.control.lyapunov import Lyapunov
from mjsat.control.pd import PD
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.spec import (
    CONTROLLERS,
    DEFAULT_PRESET,
    PRESETS,
    DeePCConfig,
    LyapunovConfig,
    NoneConfig,
    PDConfig,
    preset_config,
)

__all__ = [
    "CONTROLLERS",
    "Controller",
    "DEFAULT_PRESET",
    "PRESETS",
    "ZeroTorque",
    "build_controller",
    "preset_config",
]


def build_controller(
    config, assumed: Params, data: Dataset | None = None, torque_limit: float | None = None
) -> Controller:
    """The controller ``config`` describes.

    Args:
        config: A :class:`~mjsat.spec.NoneConfig`, :class:`~mjsat.spec.PDConfig`,
            :class:`~mjsat.spec.LyapunovConfig` or :class:`~mjsat.spec.DeePCConfig`.
        assumed: The parameters a model-based law assumes (the Lyapunov
            law's EI and J); their control period is DeePC's too.
        data: DeePC's data (required for DeePC, ignored otherwise).
        torque_limit: The actuator's limit [N·m] the controller is told:
            a clip on the PD and Lyapunov laws, DeePC's input bounds
            (−U, U) unless its config sets its own.
    """
    if isinstance(config, NoneConfig):
        return ZeroTorque()
    if isinstance(config, PDConfig):
        return PD.from_config(config, torque_limit)
    if isinstance(config, LyapunovConfig):
        return Lyapunov.from_config(config, assumed, torque_limit)
    if isinstance(config, DeePCConfig):
        if data is None:
            raise ParameterError("DeePC needs its data (a Dataset) to be built")
        return DeePC.build(data, assumed.control_dt, deepc_config(config, torque_limit))
    raise ParameterError(f"{config!r} is not a controller config")


def deepc_config(config: DeePCConfig, torque_limit: float | None) -> DeePCConfig:
    """``config`` with the actuator's limit ``torque_limit`` [N·m] as its
    input bounds unless it sets its own; ParameterError where its solver
    cannot respect them."""
    if torque_limit is None or config.torque_bounds is not None:
        return config
    if config.solver == "linear":
        raise ParameterError(
            f"DeePC solver='linear' cannot respect torque_limit={torque_limit!r} "
            "(it solves without bounds); use 'auto' or 'osqp'"
        )
    return config.replace(torque_bounds=(-torque_limit, torque_limit))
