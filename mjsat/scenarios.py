"""The scenarios (:data:`mjsat.spec.SCENARIOS`): the paper's three (Sec. IV-C),
``nominal``, ``uncertainty`` and ``noise``; and two of ours, ``saturation`` and
``sensor_noise``.

- ``nominal``: the plant has the nominal parameters; the model-based
  controller (Lyapunov) assumes them too.
- ``uncertainty``: the plant's ρ and J are twice the nominal ones ("the
  actual weight and material density are twice those assumed"); the
  Lyapunov law keeps the nominal values.  DeePC collects its data on the
  plant it controls (the doubled one) unless told to use nominal-plant data.
- ``noise``: process noise, the one model used everywhere in mjsat
  (:func:`process_noise`): every control period an independent Gaussian
  hub torque (std :data:`NOISE_HUB_TORQUE` N·m) and an independent
  Gaussian uniform beam load (std :data:`NOISE_BEAM_LOAD` N/m), held over
  the period.  The realization is a function of the seed only, so every
  controller meets the same one.  DeePC's data collection runs in the same
  noisy environment (an independent stream of the same model).
- ``saturation``: the nominal plant with an actuator limited to
  ±:data:`SATURATION_LIMIT` N·m (both controllers exceed it unlimited: the
  Lyapunov law peaks at 1.28 N·m, DeePC at 3.5 N·m).  The plant saturates
  the commanded torque; the controllers know the limit (DeePC as its input
  bounds, the Lyapunov and PD laws as a clip), and DeePC's data are taken
  through the same actuator.  A run's ``torque_limit`` overrides the
  scenario's, and gives any scenario a limited actuator.
- ``sensor_noise``: the nominal plant, measured through noisy sensors, the
  one model of measurement noise in mjsat (:func:`sensor_noise`): every
  measured signal gets an independent white Gaussian error, drawn anew at
  every control step, with the std of :data:`SENSOR_NOISE` (1 % of the
  signal's peak in the nominal Lyapunov slew, ``mjsat run --controller
  lyapunov``: 1e-3 rad on the angles, 5e-5 rad/s on the hub rate, 0.5 mm
  on the tip deflection, 8e-5 1/m and 4e-5 1/(m·s) on the root curvature
  and its rate).  Only what the controller sees changes: the plant, its
  trajectory and the metrics are the true ones.  DeePC's data, and the
  pulse response behind its ``auto`` sample period, are taken through the
  same sensors (independent streams).

A :class:`Scenario` is a run's whole world, built once from its spec
(:meth:`Scenario.from_spec`) and handed down: the true and the assumed
parameters, the actuator limit, and the noise the run, its data and the
pulse behind the ``auto`` sample period meet, each from its own named
random stream of the run's seed (:meth:`Scenario.disturbances`,
:meth:`Scenario.sensor_errors`); :meth:`Scenario.for_data` is the world the
data come from, and :meth:`Scenario.episode_noise` and
:meth:`Scenario.episode_sensors` are the lazy per-episode noise of the
suite's tasks.  Sensor errors are added by one rule, for a
:class:`Measurement` (:func:`sensed`) and for rows of named signals
(:func:`sensed_columns`, the suite's observations).

The paper gives no noise model or size.  The sizes here are our choice: the
hub torque's std is about 4 % of the Lyapunov law's peak torque (1.28 N·m)
and the beam load's std puts a root moment ρ-independent of order
q L²/2 = 0.125 N·m on the hub; docs/REPRODUCTION.md gives their measured
effect on the cost.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from mjsat.errors import ParameterError, check_choice, check_integer
from mjsat.params import Params
from mjsat.plants.base import Measurement, check_torque_limit
from mjsat.spec import DATA_SOURCES, SCENARIOS

if TYPE_CHECKING:
    from mjsat.spec import RunSpec

#: The actuator limit of the saturation scenario [N·m].
SATURATION_LIMIT = 0.5

#: Process noise: std of the hub torque [N·m] and of the uniform beam load
#: [N/m], white, independent per control period.
NOISE_HUB_TORQUE = 0.05
NOISE_BEAM_LOAD = 0.01
#: Measurement noise of the sensor_noise scenario: std of the white error on
#: each measured signal, in its units ([rad], [rad/s], [m], [rad], [1/m],
#: [1/(m·s)]); 1 % of its peak in the nominal Lyapunov slew.
SENSOR_NOISE = {
    "hub_angle": 1e-3,
    "hub_rate": 5e-5,
    "tip_deflection": 5e-4,
    "tip_angle": 1e-3,
    "root_curvature": 8e-5,
    "root_curvature_rate": 4e-5,
}
#: The measured signals, in the column order of :func:`sensor_noise`.
SENSED = tuple(SENSOR_NOISE)
#: Standard deviations of the process noise (hub torque [N·m], beam load
#: [N/m]) and of the sensor errors (the order of :data:`SENSED`).
_PROCESS_STD = np.array([NOISE_HUB_TORQUE, NOISE_BEAM_LOAD])
_SENSOR_STD = np.array([SENSOR_NOISE[name] for name in SENSED])
#: Factor on ρ and J of the plant in the uncertainty scenario [-].
UNCERTAINTY_FACTOR = 2.0

#: Streams of numpy.random.default_rng([seed, stream]) used by a run.
STREAM_RUN_NOISE = 1
STREAM_DATA = 2
STREAM_DATA_NOISE = 3
STREAM_PERIOD_NOISE = 4
STREAM_RUN_SENSOR = 5
STREAM_DATA_SENSOR = 6
STREAM_PERIOD_SENSOR = 7

#: What a run's noise is drawn for -> its (process-noise, sensor-noise)
#: streams: the run itself, its data collection, the pulse response behind
#: the ``auto`` sample period.
PURPOSES = {
    "run": (STREAM_RUN_NOISE, STREAM_RUN_SENSOR),
    "data": (STREAM_DATA_NOISE, STREAM_DATA_SENSOR),
    "period": (STREAM_PERIOD_NOISE, STREAM_PERIOD_SENSOR),
}

#: Length of one stretch of the suite's per-episode noise [s] when the
#: episode has no end (the suite's default time limit).
STRETCH_DURATION = 150.0


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One run's world.

    Attributes:
        name: One of :data:`SCENARIOS`.
        plant_params: The parameters of the simulated plant.
        assumed_params: The parameters a model-based controller assumes.
        noisy: Whether process noise acts (in the run and in DeePC's data).
        torque_limit: The actuator's limit [N·m], or None (unlimited).
        sensed: Whether the measurements carry sensor noise (in the run and
            in DeePC's data).
        seed: The run's seed, from which every noise stream is drawn.
    """

    name: str
    plant_params: Params
    assumed_params: Params
    noisy: bool
    torque_limit: float | None = None
    sensed: bool = False
    seed: int = 0

    @classmethod
    def from_spec(cls, spec: RunSpec) -> Scenario:
        """The world of the run ``spec``: its scenario around its parameters,
        its actuator limit and its seed."""
        # The spec checked its scenario, parameters, limit and seed.
        return _world(spec.scenario, spec.params, spec.torque_limit, spec.seed)

    def seeded(self, seed: int) -> Scenario:
        """This world with the noise streams of the run seeded ``seed``."""
        return dataclasses.replace(self, seed=check_integer("seed", seed, 0))

    def disturbances(self, steps: int, purpose: str = "run") -> np.ndarray | None:
        """(steps, 2) process noise (hub torque [N·m], beam load [N/m]) for
        ``purpose`` (:data:`PURPOSES`), or None without process noise."""
        stream = _streams(purpose)[0]
        return process_noise(steps, self.seed, stream) if self.noisy else None

    def sensor_errors(self, steps: int, purpose: str = "run") -> np.ndarray | None:
        """(steps, 6) measurement errors (columns :data:`SENSED`, their units)
        for ``purpose`` (:data:`PURPOSES`), or None with exact sensors."""
        stream = _streams(purpose)[1]
        return sensor_noise(steps, self.seed, stream) if self.sensed else None

    def draws(self, steps: int, purpose: str = "run") -> tuple[np.ndarray | None, ...]:
        """(:meth:`disturbances`, :meth:`sensor_errors`) of one episode of
        ``steps`` control steps for ``purpose``: the same numbers, drawn
        together."""
        noise, sensor = _streams(purpose)
        process = (noise, _PROCESS_STD) if self.noisy else None
        sensors = (sensor, _SENSOR_STD) if self.sensed else None
        return tuple(_normal(steps, self.seed, [process, sensors]))

    def for_data(self, source: str) -> Scenario:
        """The world DeePC's data come from (``source``,
        :attr:`mjsat.spec.DataSpec.source`): this one (``own``: the plant
        controlled, its noise, sensors and actuator) or the assumed plant
        without noise or limit (``nominal``)."""
        check_choice("data source", source, DATA_SOURCES)
        if source == "own":
            return self
        nominal = self.assumed_params
        return Scenario("nominal", nominal, nominal, noisy=False, seed=self.seed)

    def episode_noise(self, duration: float = STRETCH_DURATION) -> ScenarioNoise | None:
        """The suite's per-episode process noise (stretches ``duration`` [s]
        long), or None without process noise."""
        return ScenarioNoise(duration) if self.noisy else None

    def episode_sensors(self, duration: float = STRETCH_DURATION) -> ScenarioSensors | None:
        """The suite's per-episode sensor errors (stretches ``duration`` [s]
        long), or None with exact sensors."""
        return ScenarioSensors(duration) if self.sensed else None


def _streams(purpose: str) -> tuple[int, int]:
    """The (process-noise, sensor-noise) streams of ``purpose``."""
    return PURPOSES[check_choice("noise purpose", purpose, tuple(PURPOSES))]


def check_scenario(name: str) -> str:
    """``name`` if it is a scenario, else a ParameterError listing them."""
    return check_choice("scenario", name, SCENARIOS)


def make_scenario(
    name: str,
    params: Params | None = None,
    torque_limit: float | None = None,
    seed: int = 0,
) -> Scenario:
    """The scenario ``name`` around the nominal ``params`` (default: the
    paper's); ``torque_limit`` [N·m], if given, is the actuator's limit
    instead of the scenario's; ``seed`` is the run's (its noise streams)."""
    check_scenario(name)
    limit = check_torque_limit(torque_limit)
    return _world(name, params or Params(), limit, check_integer("seed", seed, 0))


def _world(name: str, nominal: Params, torque_limit: float | None, seed: int) -> Scenario:
    """The scenario ``name`` around ``nominal`` from checked arguments."""
    plant = nominal
    if name == "uncertainty":
        plant = nominal.replace(
            rho=UNCERTAINTY_FACTOR * nominal.rho, J=UNCERTAINTY_FACTOR * nominal.J
        )
    if torque_limit is None and name == "saturation":
        torque_limit = SATURATION_LIMIT
    return Scenario(
        name,
        plant,
        nominal,
        noisy=name == "noise",
        torque_limit=torque_limit,
        sensed=name == "sensor_noise",
        seed=seed,
    )


def process_noise(
    steps: int,
    seed: int,
    stream: int = STREAM_RUN_NOISE,
    hub_torque: float = NOISE_HUB_TORQUE,
    beam_load: float = NOISE_BEAM_LOAD,
) -> np.ndarray:
    """(steps, 2) disturbances (hub torque [N·m], beam load [N/m]) of the
    noise model, from ``numpy.random.default_rng([seed, stream])``."""
    return cast(np.ndarray, _normal(steps, seed, [(stream, np.array([hub_torque, beam_load]))])[0])


def sensor_noise(steps: int, seed: int, stream: int = STREAM_RUN_SENSOR) -> np.ndarray:
    """(steps, 6) measurement errors, one row per control step, in the order
    of :data:`SENSED` (std :data:`SENSOR_NOISE`), from
    ``numpy.random.default_rng([seed, stream])``."""
    return cast(np.ndarray, _normal(steps, seed, [(stream, _SENSOR_STD)])[0])


def _normal(
    steps: int, seed: int, draws: Sequence[tuple[int, np.ndarray] | None]
) -> list[np.ndarray | None]:
    """For each (stream, std) of ``draws`` a (steps, len(std)) array of
    independent normal errors of standard deviations ``std`` (their units),
    from ``numpy.random.default_rng([seed, stream])``; None for a None."""
    steps, seed = check_integer("steps", steps, 1), check_integer("seed", seed, 0)
    out: list[np.ndarray | None] = []
    for draw in draws:
        if draw is None:
            out.append(None)
        else:
            stream, std = draw
            rng = np.random.default_rng([seed, int(stream)])
            out.append(rng.standard_normal((steps, std.size)) * std)
    return out


# -- the sensors --------------------------------------------------------------
def sensed(measurement: Measurement, errors: np.ndarray) -> Measurement:
    """``measurement`` as the sensors give it: with ``errors`` (one per
    signal of :data:`SENSED`, in its units) added."""
    return dataclasses.replace(
        measurement,
        **{
            name: getattr(measurement, name) + float(error)
            for name, error in zip(SENSED, errors, strict=True)
        },
    )


def sensed_columns(values: np.ndarray, errors: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Rows of signals as the sensors give them: ``values`` (..., len(names)),
    column j the signal ``names[j]``, with each measured signal's error from
    ``errors`` (..., 6; columns :data:`SENSED`) added, the other columns
    (e.g. a reference) as they are; a new array."""
    measured = np.array(values, dtype=float)
    measured[..., [names.index(name) for name in SENSED]] += errors
    return measured


def signal_errors(errors: np.ndarray, name: str) -> np.ndarray:
    """The errors on the measured signal ``name`` (one of :data:`SENSED`)
    from rows of sensor errors (..., 6): their column, in its units."""
    return np.asarray(errors)[..., SENSED.index(check_choice("sensed signal", name, SENSED))]


# -- the suite's per-episode noise ---------------------------------------------
def _stretch_steps(duration: float, params: Params) -> int:
    """Control steps in ``duration`` [s] (at least one)."""
    return max(1, int(math.ceil(duration / params.control_dt - 1e-9)))


def _episode_seed(random: np.random.RandomState) -> int:
    """A stretch's seed, drawn from the episode's ``random``: in [0, 2³¹)."""
    return int(random.randint(0, 2**31 - 1))


class ScenarioNoise:
    """Process noise of the ``noise`` scenario in an episode of the suite:
    the sequence :func:`process_noise` gives (white Gaussian hub torque and
    uniform beam load, held per control period), one row (hub torque [N·m],
    beam load [N/m]) per control step.

    Each episode draws the realization's seed from the task's ``random``
    (an integer in [0, 2³¹)) at its first step, so the realization changes
    from episode to episode and is fixed by the task's seed.

    Args:
        duration: Episode length [s] the sequence is generated for at once;
            past it (an infinite time limit) further stretches of the same
            length follow, each with a freshly drawn seed.
    """

    def __init__(self, duration: float = STRETCH_DURATION) -> None:
        self.duration = duration if math.isfinite(duration) else STRETCH_DURATION

    def rows(self, params: Params, count: int = 1) -> Stretches:
        """The noise of ``count`` episodes (rows) on a plant of ``params``:
        row i's (hub torque, beam load) at step k is ``rows.value(i, k)``."""
        return Stretches(process_noise, _stretch_steps(self.duration, params), 2, count)


class ScenarioSensors:
    """Measurement noise of the ``sensor_noise`` scenario in an episode of
    the suite: the errors :func:`sensor_noise` gives (white Gaussian, one
    row per control step, columns :data:`SENSED`), added to the measured
    signals the task observes.

    Each episode draws the realization's seed from the task's ``random``
    (an integer in [0, 2³¹)) when its first observation is made.

    Args:
        duration: Episode length [s]; a stretch of errors covers its steps + 1
            observations (the reset's and one per step).  Past it (an
            infinite time limit) further stretches of the same length follow,
            each with a freshly drawn seed.
    """

    def __init__(self, duration: float = STRETCH_DURATION) -> None:
        self.duration = duration if math.isfinite(duration) else STRETCH_DURATION

    def rows(self, params: Params, count: int = 1) -> Stretches:
        """The errors of ``count`` episodes (rows) on a plant of ``params``:
        row i's errors at control step k are ``rows.value(i, k)``."""
        size = _stretch_steps(self.duration, params) + 1
        return Stretches(sensor_noise, size, len(SENSED), count)


class Stretches:
    """The lazily drawn noise of ``count`` episodes (rows), the one place
    the suite's environments keep it: row i's value at its step k is row
    k % size of the row's stretch k // size, drawn as ``draw(size, seed)``
    with a seed from the row's random (:meth:`restart`) when a step of it is
    first asked for.  Steps go forward only (each row keeps its current
    stretch; earlier ones are dropped)."""

    def __init__(
        self, draw: Callable[[int, int], np.ndarray], size: int, width: int, count: int
    ) -> None:
        self._draw, self.size = draw, size
        count = check_integer("count", count, 1, "episodes")
        self._values = np.zeros((count, size, width))
        self._index = np.full(count, -1, dtype=np.int64)  # each row's stretch
        self._randoms: list[np.random.RandomState | None] = [None] * count

    def restart(self, row: int, random: np.random.RandomState) -> None:
        """A new episode in ``row``, drawing its seeds from ``random`` (none
        is drawn yet)."""
        self._randoms[row] = random
        self._index[row] = -1

    def at(self, rows: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """(len(rows), width) values of ``rows`` (int array) at their
        ``steps`` (int array of control steps, one per row)."""
        stretch = steps // self.size
        if not np.array_equal(stretch, self._index[rows]):
            for i, k in zip(rows.tolist(), steps.tolist(), strict=True):
                self._reach(i, k)
        return self._values[rows, steps % self.size]

    def value(self, row: int, step: int) -> np.ndarray:
        """The (width,) values of ``row`` at control step ``step`` (one
        row's :meth:`at`, without arrays)."""
        if step // self.size != self._index[row]:
            self._reach(row, step)
        return self._values[row, step % self.size]

    def _reach(self, row: int, step: int) -> None:
        """Draw ``row``'s stretches up to the one of ``step``; a
        ParameterError for a step whose stretch is gone."""
        stretch = step // self.size
        if step < 0 or stretch < self._index[row]:
            raise ParameterError(
                f"the noise of step {step} is gone (the episode is at "
                f"stretch {int(self._index[row])} of {self.size} steps)"
            )
        random = self._randoms[row]
        if random is None:
            raise ParameterError(f"noise row {row} has no episode (restart it first)")
        while self._index[row] < stretch:
            self._values[row] = self._draw(self.size, _episode_seed(random))
            self._index[row] += 1
