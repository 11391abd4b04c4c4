"""The paper's four controllers as plug-ins of the protocol
(:mod:`mjsat.control.protocol`), registered like any other under the
entry-point group ``mjsat.controllers`` (:mod:`mjsat.plugins`)."""

from __future__ import annotations

from mjsat.control.base import Controller, ZeroTorque
from mjsat.control.deepc import DeePC
from mjsat.control.lyapunov import Lyapunov
from mjsat.control.pd import PD
from mjsat.control.protocol import Context
from mjsat.errors import ParameterError
from mjsat.plugins import controller_factory
from mjsat.spec import DeePCConfig, LyapunovConfig, NoneConfig, PDConfig


@controller_factory(NoneConfig, uses_data=False)
def none(context: Context, config: NoneConfig) -> Controller:
    """No control: zero torque."""
    return ZeroTorque()


@controller_factory(PDConfig, uses_data=False)
def pd(context: Context, config: PDConfig) -> Controller:
    """The PD law, clipped to the limit the controller is told."""
    return PD.from_config(config, context.torque_limit)


@controller_factory(LyapunovConfig, uses_data=False)
def lyapunov(context: Context, config: LyapunovConfig) -> Controller:
    """The paper's boundary law on the assumed EI and J, clipped to the limit."""
    return Lyapunov.from_config(config, context.assumed, context.torque_limit)


@controller_factory(DeePCConfig, uses_data=True)
def deepc(context: Context, config: DeePCConfig) -> Controller:
    """DeePC on the run's data (``context.collect`` with the config's
    sample period), with input bounds (−U, U) from the limit it is told
    unless its config sets its own."""
    config = deepc_config(config, context.torque_limit)
    data = context.collect(sample_period=config.sample_period)
    return DeePC.build(data, context.control_period, config)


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
