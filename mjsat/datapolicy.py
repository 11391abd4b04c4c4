"""Which data a run's DeePC (or any controller's ``context.collect``) gets,
and the process's one cache of them.

A run's data come from the world :meth:`mjsat.scenarios.Scenario.for_data`
gives: its plant, in the scenario's environment (``own``) or the nominal
plant without noise or limit (``nominal``; :attr:`mjsat.spec.DataSpec.source`),
sampled every ``sample_period`` [s]
(``auto``: :func:`mjsat.pulse.auto_sample_period`), with seeds derived from
the run's.  Both the collected data sets (:data:`CACHE`) and the automatic
sample periods (:data:`PERIODS`) are kept per process by one rule
(:class:`DataCache`: least recently used, bounded in count and bytes).
"""

from __future__ import annotations

import collections
import functools
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from mjsat.collection import collect
from mjsat.control.hankel import Dataset, hold_steps
from mjsat.errors import ParameterError
from mjsat.plants import make_plant
from mjsat.pulse import auto_sample_period
from mjsat.scenarios import STREAM_DATA, Scenario
from mjsat.spec import DataSpec, RunSpec

_T = TypeVar("_T")

#: Entries kept per cache (a data set is about 64 kB at T = 4000) ...
CACHE_SIZE = 32
#: ... and at most this many bytes of their arrays [B].
CACHE_BYTES = 64 * 2**20


def deepc_data(spec: RunSpec, scenario: Scenario | None = None) -> Dataset:
    """DeePC's data for the DeePC run ``spec`` in its world ``scenario``
    (default :meth:`Scenario.from_spec` of ``spec``), sampled every
    ``spec.config.sample_period`` [s] (``auto``: :func:`cached_sample_period`);
    collected once per process for the same plant, parameters, noise,
    actuator limit, seed and data spec (:data:`CACHE`)."""
    return run_data(spec, spec.data, spec.config.sample_period, scenario)


def run_data(
    spec: RunSpec,
    data_spec: DataSpec,
    sample_period: float | str,
    scenario: Scenario | None = None,
) -> Dataset:
    """The data experiment ``data_spec`` for the run ``spec`` (its plant) in
    its world ``scenario`` (default :meth:`Scenario.from_spec` of ``spec``),
    sampled every ``sample_period`` [s] (``auto``: :func:`cached_sample_period`):
    what :func:`deepc_data` gives DeePC, and what any controller's
    ``context.collect`` gets (cached alike)."""
    if not isinstance(data_spec, DataSpec):
        raise ParameterError(f"data spec {data_spec!r} must be a DataSpec")
    world = (scenario or Scenario.from_spec(spec)).for_data(data_spec.source)
    params = world.plant_params
    period = sample_period
    if period == "auto":
        period = cached_sample_period(
            spec.plant, params, world.noisy, world.seed, data_spec.pulse_duration, world.sensed
        )
    elif isinstance(period, str):
        raise ParameterError(f"sample_period={period!r} must be a number [s] or 'auto'")
    hold = hold_steps(period, params.control_dt)
    key = (
        spec.plant,
        params,
        world.noisy,
        world.sensed,
        world.torque_limit,
        hold,
        world.seed,
        data_spec.key,
    )
    data = CACHE.get(key)
    if data is None:
        data = CACHE.put(key, _collect_for(spec.plant, world, hold, data_spec))
    return data


def _collect_for(plant: str, world: Scenario, hold: int, spec: DataSpec) -> Dataset:
    """:func:`mjsat.collection.collect` on a fresh ``plant`` of the data's
    world (:meth:`Scenario.for_data`), with its noise and sensors."""
    steps = spec.samples * hold
    return collect(
        make_plant(plant, world.plant_params, world.torque_limit),
        spec,
        hold=hold,
        seed=data_seed(world.seed),
        disturbances=world.disturbances(steps, "data"),
        sensor=world.sensor_errors(steps + 1, "data"),
    )


def data_seed(seed: int) -> int:
    """The data collection's own seed, derived from the run's (stream 2)."""
    return int(np.random.default_rng([seed, STREAM_DATA]).integers(2**31))


class DataCache:
    """A least-recently-used store, bounded in count (``size``) and in the
    bytes of the arrays kept (``budget``; a value without ``nbytes``, such
    as a float, counts 0); a value larger than the budget is returned but
    not kept."""

    def __init__(self, size: int = CACHE_SIZE, budget: int = CACHE_BYTES) -> None:
        self.size, self.budget = size, budget
        self._items: collections.OrderedDict = collections.OrderedDict()
        self._lock = threading.Lock()  # the table's cells run on threads
        self.hits = self.misses = 0

    def get(self, key) -> Any:
        """The value kept under ``key`` (now the most recent), or None."""
        with self._lock:
            value = self._items.get(key)
            if value is None:
                self.misses += 1
                return None
            self.hits += 1
            self._items.move_to_end(key)
            return value

    def put(self, key, value):
        """Keep ``value`` under ``key``, evicting the least recent entries
        beyond the bounds; returns ``value``."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while self._items and (len(self._items) > self.size or self.nbytes > self.budget):
                self._items.popitem(last=False)
        return value

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays kept."""
        return sum(getattr(v, "nbytes", 0) for v in self._items.values())

    def memoize(self, function: Callable[..., _T]) -> Callable[..., _T]:
        """``function`` with its results kept here, keyed by its positional
        arguments (which must be hashable)."""

        @functools.wraps(function)
        def cached(*args: Any) -> _T:
            value = self.get(args)
            if value is None:
                value = self.put(args, function(*args))
            return value

        return cached

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._items)


#: The process's collected data sets (:func:`run_data`).
CACHE = DataCache()
#: The process's automatic sample periods [s] (:func:`cached_sample_period`).
PERIODS = DataCache()

#: :func:`mjsat.pulse.auto_sample_period` [s], computed once per process for
#: the same positional arguments (:data:`PERIODS`).
cached_sample_period = PERIODS.memoize(auto_sample_period)
