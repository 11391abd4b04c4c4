"""The controller plug-in protocol: what a controller factory is given.

A controller plug-in is a factory ``factory(context, config) ->
Controller`` marked with :func:`controller_factory`, which names its config
dataclass (frozen, every field with a default; a spec's config table is
validated by it, unknown fields named)::

    import dataclasses
    from mjsat.control.base import Controller
    from mjsat.control.protocol import Context, controller_factory

    @dataclasses.dataclass(frozen=True)
    class MyConfig:
        gain: float = 20.0          # [N·m/rad]

    class Mine(Controller):
        name = "mine"
        def __init__(self, gain): self.gain = gain
        def __call__(self, measurement, reference):
            return -self.gain * (measurement.tip_angle - reference)

    @controller_factory(MyConfig, uses_data=False)
    def make(context: Context, config: MyConfig) -> Controller:
        return Mine(config.gain)

and is named in a spec as ``my_package.module:make`` or by an entry point
of the group ``mjsat.controllers`` (:mod:`mjsat.plugins`).

The :class:`~mjsat.control.base.Controller` it returns is reset per episode
(``reset()``), called once per control period with the
:class:`~mjsat.plants.base.Measurement` and the reference [rad]
(``__call__``, returning the torque [N·m] held over the next period), and
describes itself for records (``settings()``); an optional
``diagnostics()`` (JSON-serializable) is added to the run's diagnostics.

The :class:`Context` holds only what a real designer may know: the control
period, the actuator limit the controller is told, the reference, the
*assumed* parameters (under the ``uncertainty`` scenario the nominal ones,
never the true ones), their linear model, a way to run the standard data
experiment on the true plant (the data DeePC gets), and a seeded random
generator.  The oracle baselines alone use :meth:`Context.oracle_model`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mjsat.control.hankel import Dataset
from mjsat.errors import MjsatError, ParameterError
from mjsat.params import Params
from mjsat.plugins import controller_factory
from mjsat.spec import DataSpec

if TYPE_CHECKING:  # linearize imports MuJoCo (0.3 s), which an FE run never needs
    from mjsat.linearize import LinearModel

__all__ = ["Collector", "Context", "controller_factory"]

#: Stream of numpy.random.default_rng([seed, stream]) behind Context.rng
#: (after the run's streams 1-7, mjsat.scenarios).
STREAM_CONTROLLER = 8

#: ``collector(data_spec, sample_period)``: the standard data experiment on
#: the true plant (:func:`mjsat.datapolicy.run_data`).
Collector = Callable[[DataSpec, "float | str"], Dataset]


@dataclasses.dataclass(frozen=True, eq=False)
class Context:
    """What a controller factory may know about the run.

    Attributes:
        control_period: The control period dt [s]: the controller is called
            every dt and its torque held over dt.
        torque_limit: The actuator limit U [N·m] the controller is told (the
            plant saturates at ±U), or None (unlimited).
        reference: The tip-angle reference of the run [rad].
        assumed: The parameters a model-based design assumes (nominal under
            ``uncertainty``; never the true ones).
        plant: The simulator kind, ``fe`` or ``mujoco`` (what the benchmark
            runs; the plant's parameters stay unknown).
        seed: The run's seed (>= 0).
        data_spec: The run's data experiment (:class:`~mjsat.spec.DataSpec`),
            :meth:`collect`'s default.
        rng: A generator seeded from the run's seed (its own stream
            :data:`STREAM_CONTROLLER`), for randomized designs.
    """

    control_period: float
    torque_limit: float | None
    reference: float
    assumed: Params
    plant: str = "fe"
    seed: int = 0
    data_spec: DataSpec = dataclasses.field(default_factory=DataSpec)
    rng: np.random.Generator = dataclasses.field(default=None)  # type: ignore[assignment]
    collector: Collector | None = dataclasses.field(default=None, repr=False)
    truth: Params | None = dataclasses.field(default=None, repr=False)
    collected: list[Dataset] = dataclasses.field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if self.rng is None:
            object.__setattr__(
                self, "rng", np.random.default_rng([int(self.seed), STREAM_CONTROLLER])
            )

    def linear_model(self, k: int | None = None) -> LinearModel:
        """The assumed plant's linear model over one control period
        (:mod:`mjsat.linearize`): the full FE model for ``k=None``, else
        its modal truncation to the rigid mode and the first ``k`` flexible
        modes (:func:`mjsat.linearize.modal_model`).  Built on first use
        and cached per process."""
        return _model(self.assumed, k)

    def oracle_model(self, k: int | None = None) -> LinearModel:
        """As :meth:`linear_model`, but of the TRUE plant's parameters: for
        the oracle baselines only (what knowing the plant is worth)."""
        if self.truth is None:
            raise ParameterError("this context has no oracle model (no true parameters given)")
        return _model(self.truth, k)

    def collect(self, data_spec: DataSpec | None = None, sample_period: float | str = "auto"):
        """The standard data experiment (the PD law with setpoints and a
        dither, :mod:`mjsat.collection`) on the true plant, in the run's
        environment: the same data DeePC gets for the same data spec and
        sample period [s] (``auto``: DeePC's rule from a pulse response).
        Every data set collected counts in the run's ``data_samples``."""
        if self.collector is None:
            raise ParameterError("this context cannot collect data (no collector given)")
        data = self.collector(data_spec or self.data_spec, sample_period)
        self.collected.append(data)
        return data

    @property
    def data_samples(self) -> int:
        """Samples of every data set :meth:`collect` returned."""
        return int(sum(d.u.size for d in self.collected))


@functools.lru_cache(maxsize=16)
def _model(params: Params, k: int | None) -> LinearModel:
    from mjsat.linearize import linearize, modal_model  # here: it imports MuJoCo

    return linearize("fe", params) if k is None else modal_model(params, k)


def build(name: str, context: Context, config: Any = None):
    """The controller ``name`` (:mod:`mjsat.plugins`) built by its factory
    for ``context`` with ``config`` (default: its config's defaults).  A
    plug-in's factory that raises anything but an MjsatError gets a
    ParameterError naming the plug-in and the reason."""
    from mjsat import plugins

    plugin = plugins.resolve(name)
    if config is None:
        config = plugins.make_config(plugin)
    elif not isinstance(config, plugin.config_type):
        raise ParameterError(
            f"config {config!r} is not a {plugin.config_type.__name__} (controller {name!r})"
        )
    if plugin.builtin:
        return plugin.factory(context, config)
    try:
        return plugin.factory(context, config)
    except MjsatError:
        raise
    except Exception as exc:  # noqa: BLE001 - a plug-in's failure to build is named
        raise ParameterError(
            f"controller plug-in {name!r} failed to build: {type(exc).__name__}: {exc}"
        ) from exc
