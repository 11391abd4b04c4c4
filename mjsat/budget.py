"""What a run will cost, estimated from its spec before it starts, and the limits on it.

:func:`estimate` adds up the memory [B] and time [s] of a :class:`~mjsat.spec.RunSpec` from
every input that scales its cost: the duration and control period (control steps), the
segments (the FE period map is (6·segments + 3)² floats; a MuJoCo physics step grows with the
cube of the links), ``fe_substeps``, the MuJoCo time step (given, or the ``auto`` step from the
stiffest mode), and for DeePC the data (samples, the sample period or the first mode's period
it is chosen from, the pulse response's length) and the Hankel depth ``t_ini + horizon``.
:func:`check_budget` refuses, with a :class:`~mjsat.errors.ParameterError` that gives the
estimate, a run beyond :data:`MAX_SECONDS` or :data:`MAX_MEMORY`.

The constants were measured on the development machine (one thread of a 2-core x86-64, numpy's
OpenBLAS, mujoco 4; the commands are in the comments): the estimate aims to be within a few
times of the truth and rather above it, which is all a guard against runs of hours or of tens
of gigabytes needs.  The limits are raised with the environment variables
``MJSAT_MAX_SECONDS`` and ``MJSAT_MAX_MEMORY_MB`` (read at every check).
"""

from __future__ import annotations

import dataclasses
import math
import os

from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.scenarios import Scenario
from mjsat.spec import RunSpec

#: Longest estimated time of one run [s] (environment: ``MJSAT_MAX_SECONDS``).
MAX_SECONDS = 600.0
#: Largest estimated memory of one run [B] (environment: ``MJSAT_MAX_MEMORY_MB``, in MiB).
MAX_MEMORY = 4 * 2**30

# -- measured costs ----------------------------------------------------------------------
#: Memory of the interpreter with numpy, scipy and mujoco loaded [B] (max RSS of a default
#: run: 100 MB FE, 150 MB MuJoCo).
BASE_BYTES = 200 * 2**20
#: The driver's time per control step beside the plant [s] (14 µs FE without control, 28 µs
#: FE DeePC, about 37 µs beside the physics on MuJoCo).
STEP_SECONDS = 40e-6
#: Memory per control step [B]: the recorded trajectory (21 beam points × 3 and 9 columns of
#: float64) and the noise streams (8 float64).
STEP_BYTES = 640
#: FE: memory per entry of the (3n)² period map during its build [B] (peak 195 MB at 400
#: segments, 779 MB at 800: 4.2 maps of 8 B).
FE_BYTES_PER_ENTRY = 36
#: FE: time of the build per (3n)³ and integrator step [s] (2.9 s at 400 segments, 18 s at
#: 800, 0.29 s at 20 segments with fe_substeps=1000).
FE_BUILD_SECONDS = 1.5e-10
#: FE: time of one control step per entry of the period map [s] (4 ms at 400 segments,
#: 43 ms at 800).
FE_STEP_SECONDS = 2e-9
#: MuJoCo: time of one physics step [s] is a·links + b·links³ (alone on the machine 8 µs at
#: 20 links, 84 µs at 100, 375 µs at 200, 2.5 ms at 400; 18 µs at 20 links within a DeePC
#: run on a loaded machine).
MUJOCO_STEP_LINEAR = 0.9e-6
MUJOCO_STEP_CUBIC = 4e-11
#: MuJoCo: time to build the model and its modes [s] per link³ (2 s at 400 links).
MUJOCO_BUILD_SECONDS = 3e-8
#: The stiffest mode of the MuJoCo appendage, ω_max ≈ c·√(EI/ρ)·(segments/L)² [rad/s]: c for
#: the links model (347.5 rad/s at the paper's 20 links, within 1 % from 1 to 100 links) and
#: for flexcomp (whose stable step is 2.2 times the links model's: a bound from above).
OMEGA_MAX_FACTOR = {"links": 8.87, "flexcomp": 4.0}
#: mjsat.mjmodes.STABILITY_MARGIN and MAX_AUTO_TIMESTEP (not imported: they load mujoco).
STABILITY_MARGIN = 0.9
MAX_AUTO_TIMESTEP = 0.005
#: DeePC: memory per Hankel entry [B] (the matrix, its SVD factors and the reduced copy) and
#: time of its SVD per rows² · columns [s]; time of one solve per row² [s].
HANKEL_BYTES_PER_ENTRY = 32
HANKEL_SVD_SECONDS = 1e-8
DEEPC_SOLVE_SECONDS = 1e-7
#: Samples of DeePC's horizon that span the first mode's period (sample_period="auto").
AUTO_HORIZON = 20
#: βL of the first clamped-free mode: the hub-beam's first mode is at least this fast.
CLAMPED_FREE_BETA = 1.8751


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A run's estimated cost.

    Attributes:
        seconds: Time [s], the sum of ``parts``.
        memory: Peak memory [B].
        parts: Time [s] by stage (``plant``, ``steps``, ``data``, ``controller``).
    """

    seconds: float
    memory: float
    parts: dict[str, float]

    def describe(self) -> str:
        """One line: the time, its largest part and the memory."""
        big = max(self.parts, key=lambda k: self.parts[k])
        return f"about {_seconds(self.seconds)} (mostly {big}) and {_bytes(self.memory)} of memory"


def limits() -> tuple[float, float]:
    """(seconds, bytes): the limits in force, from the environment or the defaults."""
    return (
        _env_number("MJSAT_MAX_SECONDS", MAX_SECONDS),
        _env_number("MJSAT_MAX_MEMORY_MB", MAX_MEMORY / 2**20) * 2**20,
    )


def check_budget(spec: RunSpec, scenario: Scenario | None = None) -> Estimate:
    """The estimate of ``spec`` (in its world ``scenario``, default
    :meth:`Scenario.from_spec` of ``spec``); a ParameterError giving it when it
    exceeds the limits."""
    cost = estimate(spec, scenario)
    seconds, memory = limits()
    if cost.seconds > seconds or cost.memory > memory:
        raise ParameterError(
            f"this run would take {cost.describe()}; the limits are {_seconds(seconds)} "
            f"(MJSAT_MAX_SECONDS) and {_bytes(memory)} (MJSAT_MAX_MEMORY_MB): shorten it "
            "(duration, segments, fe_substeps, data.samples, ...) or raise them"
        )
    return cost


def check_modes(plant: str, count: int, params: Params) -> None:
    """A ParameterError unless ``mjsat modes --plant plant --count count`` fits the limits:
    the analytic roots cost about 1.3 ms a mode (1.3 s for 1000), the discrete models an
    eigenvalue problem of their size (bounded by the plant's own estimate)."""
    if plant == "analytic":
        seconds = 1.5e-3 * count
        limit, _ = limits()
        if seconds > limit:
            raise ParameterError(
                f"--count {count} would take about {_seconds(seconds)}; the limit is "
                f"{_seconds(limit)} (MJSAT_MAX_SECONDS)"
            )
    else:
        check_params(params, (plant,))


def check_linearize(plant: str, params: Params) -> None:
    """A ParameterError unless ``mjsat linearize --plant plant`` fits the limits: the plant's
    build, the period map composed from its integrator steps (MuJoCo: one product of the
    2·(segments + 1) square transition per physics step) and the eigenvalues of one step
    (about 10 n³ flops)."""
    check_params(params, (plant,))
    if plant == "fe":
        size = 3 * (2 * params.segments + 1)
        seconds = 10 * FE_BUILD_SECONDS * size**3
    else:
        size = 2 * (params.segments + 1)
        seconds = FE_BUILD_SECONDS * size**3 * (2 * mujoco_substeps(params) + 10)
    limit, _ = limits()
    if seconds > limit:
        raise ParameterError(
            f"linearizing the {plant} plant with segments={params.segments} would take about "
            f"{_seconds(seconds)}; the limit is {_seconds(limit)} (MJSAT_MAX_SECONDS)"
        )


def check_params(
    params: Params,
    plants: tuple[str, ...] = ("fe", "mujoco"),
    duration: float | None = None,
    controller: str = "none",
) -> None:
    """The limits on the runs of a command that builds plants from ``--param`` without a
    spec (``validate``, ``figures``, ``mjcf``, ``linearize``): a run of ``controller`` for
    ``duration`` [s] (default one control period: the plant's build) on each of ``plants``
    stands for them."""
    for plant in plants:
        spec = RunSpec(
            plant=plant,
            controller=controller,
            params=params,
            duration=params.control_dt if duration is None else duration,
        )
        check_budget(spec)


def estimate(spec: RunSpec, scenario: Scenario | None = None) -> Estimate:
    """The time and memory of ``spec`` in its world ``scenario`` (default
    :meth:`Scenario.from_spec` of ``spec``; module docstring; no plant is built)."""
    scenario = scenario or Scenario.from_spec(spec)
    steps = spec.steps
    plant_build, plant_step, plant_bytes = plant_cost(spec.plant, scenario.plant_params)
    parts = {"plant": plant_build, "steps": steps * (STEP_SECONDS + plant_step)}
    memory = BASE_BYTES + plant_bytes + steps * STEP_BYTES
    if spec.controller == "deepc":
        p = scenario.for_data(spec.data.source).plant_params
        build, step, size = plant_cost(spec.plant, p)
        data_seconds, data_bytes, hold, rows = _data_cost(spec, p, step, size)
        data_seconds += build
        parts["data"] = data_seconds
        parts["controller"] = (steps / hold) * (DEEPC_SOLVE_SECONDS * rows**2 + STEP_SECONDS)
        memory += data_bytes
    return Estimate(sum(parts.values()), memory, parts)


def plant_cost(plant: str, p: Params) -> tuple[float, float, float]:
    """(build [s], one control step [s], memory [B]) of ``plant`` with ``p``."""
    if plant == "fe":
        size = 3 * (2 * p.segments + 1)
        build = FE_BUILD_SECONDS * size**3 * (1 + p.fe_substeps)
        return build, FE_STEP_SECONDS * size**2, FE_BYTES_PER_ENTRY * size**2
    links = p.segments
    physics = MUJOCO_STEP_LINEAR * links + MUJOCO_STEP_CUBIC * links**3
    return MUJOCO_BUILD_SECONDS * links**3, mujoco_substeps(p) * physics, 0.0


def mujoco_substeps(p: Params) -> float:
    """Physics steps per control period on MuJoCo: control_dt / mujoco_timestep, or for
    ``auto`` from the estimated stiffest mode (as :func:`mjsat.mjmodes.physics_timestep`)."""
    if p.mujoco_timestep != "auto":
        return max(1.0, p.control_dt / float(p.mujoco_timestep))
    factor = OMEGA_MAX_FACTOR.get(p.mujoco_model, max(OMEGA_MAX_FACTOR.values()))
    omega_max = factor * math.sqrt(p.EI / p.rho) * (p.segments / p.L) ** 2
    step = min(MAX_AUTO_TIMESTEP, STABILITY_MARGIN * 2.0 / omega_max)
    return float(math.ceil(p.control_dt / step))


def _data_cost(
    spec: RunSpec, p: Params, plant_step: float, plant_bytes: float
) -> tuple[float, float, int, int]:
    """DeePC's data: (time [s], memory [B], control periods per sample, Hankel rows).

    The FE plant collects one sample per matrix-vector product (its period map to the power
    of the hold, one more map in memory); MuJoCo steps its physics through every period.
    """
    data, config = spec.data, spec.config
    dt = p.control_dt
    if config.sample_period == "auto":
        # N samples over the first mode's period, which is at most the clamped-free beam's.
        omega_1 = CLAMPED_FREE_BETA**2 * math.sqrt(p.EI / (p.rho * p.L**4))
        if omega_1 * dt > math.pi:
            # Then the pulse response aliases the mode and the period it measures (up to
            # 8 pulse durations) has nothing to do with the plant: no estimate holds.
            raise ParameterError(
                f"DeePC sample_period='auto' cannot measure a first mode above the control "
                f"rate's Nyquist limit (it is at least {omega_1:.3g} rad/s, control_dt="
                f"{dt!r} s): give config.sample_period"
            )
        hold = max(1, round(2 * math.pi / omega_1 / (AUTO_HORIZON * dt)))
        pulse = data.pulse_duration / dt
    else:
        hold = max(1, round(config.sample_period / dt))
        pulse = 0.0
    periods = data.samples * hold
    if spec.plant == "fe":
        # One period map per sample, after the hold's torque and load columns.
        seconds = (data.samples + pulse + 2 * hold) * (plant_step + STEP_SECONDS)
        columns_bytes = 2 * hold * 3 * (2 * p.segments + 1) * 8
    else:
        seconds = data.samples * STEP_SECONDS + (periods + pulse) * plant_step
        columns_bytes = 0
    depth = config.t_ini + config.horizon
    rows, columns = 2 * depth, max(1, data.samples - depth + 1)
    seconds += HANKEL_SVD_SECONDS * rows**2 * columns
    memory = (
        plant_bytes
        + columns_bytes
        + (periods + pulse) * 8 * 8
        + HANKEL_BYTES_PER_ENTRY * rows * columns
        + 8 * 4 * rows**2
    )
    return seconds, memory, hold, rows


def _env_number(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None or not text.strip():
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"environment variable {name}={text[:200]!r} must be a number > 0")
    return value


def _seconds(value: float) -> str:
    if value < 120:
        return f"{value:.3g} s"
    if value < 7200:
        return f"{value / 60:.3g} min"
    return f"{value / 3600:.3g} h"


def _bytes(value: float) -> str:
    for unit, size in (("GB", 2**30), ("MB", 2**20)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value / 2**10:.3g} kB"
