"""Controllers, independent of any plant's internals, built by their
factories from a context and their typed configs (:mod:`mjsat.spec`,
:mod:`mjsat.control.protocol`): :func:`build` for any name (built-in or
plug-in, :mod:`mjsat.plugins`), :func:`build_controller` for a built-in
config alone.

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
from mjsat.control.protocol import Context, build
from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.spec import CONFIGS, CONTROLLERS, DEFAULT_PRESET, PRESETS, preset_config

__all__ = [
    "CONTROLLERS",
    "Controller",
    "DEFAULT_PRESET",
    "PRESETS",
    "Context",
    "DeePC",
    "Lyapunov",
    "PD",
    "ZeroTorque",
    "build",
    "build_controller",
    "preset_config",
]


def build_controller(
    config, assumed: Params, data: Dataset | None = None, torque_limit: float | None = None
) -> Controller:
    """The built-in controller ``config`` describes (the name follows from
    its type), through the same factory a plug-in has
    (:func:`mjsat.control.protocol.build`).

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
    names = {kind: name for name, kind in CONFIGS.items()}
    name = names.get(type(config))
    if name is None:
        raise ParameterError(f"{config!r} is not a controller config")

    def given(data_spec, sample_period) -> Dataset:
        if data is None:
            raise ParameterError(f"{name} needs its data (a Dataset) to be built")
        return data

    context = Context(
        control_period=assumed.control_dt,
        torque_limit=torque_limit,
        reference=0.0,
        assumed=assumed,
        collector=given,
    )
    return build(name, context, config)
