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

The paper gives no noise model or size.  The sizes here are our choice: the
hub torque's std is about 4 % of the Lyapunov law's peak torque (1.28 N·m)
and the beam load's std puts a root moment ρ-independent of order
q L²/2 = 0.125 N·m on the hub; docs/REPRODUCTION.md gives their measured
effect on the cost.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsat.errors import ParameterError, check_choice
from mjsat.params import Params
from mjsat.plants.base import check_torque_limit
from mjsat.spec import SCENARIOS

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


@dataclasses.dataclass(frozen=True)
class Scenario:
    """What a scenario means for one run.

    Attributes:
        name: One of :data:`SCENARIOS`.
        plant_params: The parameters of the simulated plant.
        assumed_params: The parameters a model-based controller assumes.
        noisy: Whether process noise acts (in the run and in DeePC's data).
        torque_limit: The actuator's limit [N·m], or None (unlimited).
        sensed: Whether the measurements carry sensor noise (in the run and
            in DeePC's data).
    """

    name: str
    plant_params: Params
    assumed_params: Params
    noisy: bool
    torque_limit: float | None = None
    sensed: bool = False


def check_scenario(name: str) -> str:
    """``name`` if it is a scenario, else a ParameterError listing them."""
    return check_choice("scenario", name, SCENARIOS)


def make_scenario(
    name: str, params: Params | None = None, torque_limit: float | None = None
) -> Scenario:
    """The scenario ``name`` around the nominal ``params`` (default: the
    paper's); ``torque_limit`` [N·m], if given, is the actuator's limit
    instead of the scenario's."""
    check_scenario(name)
    nominal = params or Params()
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
        torque_limit=check_torque_limit(torque_limit),
        sensed=name == "sensor_noise",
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
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ParameterError(f"steps={steps!r} must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed={seed!r} must be an integer >= 0")
    rng = np.random.default_rng([int(seed), int(stream)])
    noise = rng.standard_normal((steps, 2))
    return noise * np.array([hub_torque, beam_load])


def sensor_noise(steps: int, seed: int, stream: int = STREAM_RUN_SENSOR) -> np.ndarray:
    """(steps, 6) measurement errors, one row per control step, in the order
    of :data:`SENSED` (std :data:`SENSOR_NOISE`), from
    ``numpy.random.default_rng([seed, stream])``."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ParameterError(f"steps={steps!r} must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed={seed!r} must be an integer >= 0")
    rng = np.random.default_rng([int(seed), int(stream)])
    return rng.standard_normal((steps, len(SENSED))) * np.array(
        [SENSOR_NOISE[name] for name in SENSED]
    )


#: The measured signals, in the column order of :func:`sensor_noise`.
SENSED = tuple(SENSOR_NOISE)
