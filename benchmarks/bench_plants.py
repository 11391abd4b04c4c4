"""Plant speed: one FE step, and MuJoCo physics steps per second, against
the model size.

Keys: ``fe_step_us`` (median of one ``FEPlant.step``, measurement
included; ``fe_step_cpu_us`` in CPU time), ``fe_step_us_default_blas`` (the
same in a subprocess with the BLAS threads the caller's environment gives),
``fe_scaling`` (rows: ``elements``, ``step_us``), ``mujoco_steps_per_s``
(``mj_step`` rate of the 20-link model) and ``mujoco_scaling`` (rows:
``links``, ``timestep``, ``steps_per_s``).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import harness
import mujoco

from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.plants.fe import FEPlant
from mjsat.plants.mujoco import MujocoPlant

KEYS = (
    "fe_step_us",
    "fe_step_cpu_us",
    "fe_step_us_default_blas",
    "fe_scaling.*.elements",
    "fe_scaling.*.step_us",
    "mujoco_steps_per_s",
    "mujoco_scaling.*.links",
    "mujoco_scaling.*.timestep",
    "mujoco_scaling.*.steps_per_s",
)


def fe_step_us(
    segments: int = 20, count: int = 2000, repeats: int = 7, clock=time.perf_counter
) -> float:
    """Median time [µs] of one FEPlant.step (measurement included)."""
    plant = FEPlant(Params(segments=segments))
    plant.reset(tip_deflection=0.1)
    return harness.per_call_us(lambda: plant.step(0.1), count, repeats, clock)


_FE_STEP_SNIPPET = """
import statistics, time
from mjsat.plants.fe import FEPlant
p = FEPlant(); p.reset(tip_deflection=0.1)
out = []
for _ in range(7):
    t0 = time.perf_counter()
    for _ in range({count}):
        p.step(0.1)
    out.append((time.perf_counter() - t0) / {count})
print(1e6 * statistics.median(out))
"""


def fe_step_us_default_blas(count: int = 2000) -> float | None:
    """fe_step_us in a subprocess with the BLAS threading as the caller's
    environment leaves it (OpenBLAS default: one thread per core)."""
    proc = subprocess.run(
        [sys.executable, "-c", _FE_STEP_SNIPPET.format(count=count)],
        capture_output=True,
        text=True,
        env=harness.SUBPROCESS_ENV,
        cwd=harness.ROOT,
    )
    return float(proc.stdout) if proc.returncode == 0 else None


def fe_scaling(grid, size: str) -> list[dict]:
    """FE step time against the number of elements."""
    rows = []
    for ne in grid:
        count = harness.pick(size, 100, 2000, 2000) if ne <= 40 else 300
        rows.append(
            {
                "elements": ne,
                "state_size": 3 * (2 * ne + 1),
                "step_us": round(fe_step_us(ne, count, harness.pick(size, 1, 3, 5)), 2),
            }
        )
    return rows


def mujoco_plant(links: int) -> MujocoPlant:
    """A MujocoPlant with ``links`` links at the largest stable time step
    dividing the control period among 5, 2.5, 1, 0.5, 0.25, 0.1 ms."""
    for dt in (0.005, 0.0025, 0.001, 0.0005, 0.00025, 0.0001):
        try:
            return MujocoPlant(Params(segments=links, mujoco_timestep=dt))
        except ParameterError:
            continue
    raise RuntimeError(f"no stable time step for {links} links")


def mujoco_rate(plant: MujocoPlant, steps: int, repeats: int) -> float:
    """Median physics steps/s of ``mj_step(m, d, steps)`` from a deflected,
    moving state."""
    rates = []
    for _ in range(repeats):
        plant.reset(tip_deflection=0.05, hub_rate=0.01)
        t0 = time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


#: Links of the MuJoCo scaling rows (quick and full runs).
GRID = (5, 10, 20, 40, 80)


def mujoco_scaling(grid, size: str) -> list[dict]:
    """MuJoCo steps/s against the number of links (links model)."""
    rows = []
    for links in grid:
        plant = mujoco_plant(links)
        dt = plant.model.opt.timestep
        rate = mujoco_rate(
            plant, harness.pick(size, 2000, 20_000, 100_000), harness.pick(size, 1, 3, 5)
        )
        rows.append(
            {
                "links": links,
                "nv": int(plant.model.nv),
                "timestep": dt,
                "steps_per_s": round(rate),
                "realtime_factor": round(rate * dt, 1),
            }
        )
    return rows


def run(size: str) -> dict:
    """The module's keys (module docstring) at run size ``size``."""
    count, repeats = harness.pick(size, (200, 3), (2000, 7), (2000, 7))
    return {
        "fe_step_us": fe_step_us(count=count, repeats=repeats),
        "fe_step_cpu_us": fe_step_us(count=count, repeats=repeats, clock=time.process_time),
        "fe_step_us_default_blas": fe_step_us_default_blas(count),
        "fe_scaling": fe_scaling(
            harness.pick(size, (5, 20), (5, 10, 20, 40, 80), (5, 10, 20, 40, 80, 160)), size
        ),
        "mujoco_steps_per_s": mujoco_rate(
            mujoco_plant(20), harness.pick(size, 5000, 50_000, 200_000), 5
        ),
        "mujoco_scaling": mujoco_scaling(harness.pick(size, (5, 20), GRID, GRID), size),
    }


def report(r: dict) -> list[str]:
    lines = [
        f"FE step {r['fe_step_us']:.3g} µs (CPU {r['fe_step_cpu_us']:.3g} µs) with one "
        "BLAS thread, "
        f"{harness.fmt(r['fe_step_us_default_blas'])} µs with the default BLAS threads",
        "FE step against elements",
    ]
    lines += [
        f"  {row['elements']:>4} elements (state {row['state_size']:>4}): {row['step_us']} µs"
        for row in r["fe_scaling"]
    ]
    lines.append(f"MuJoCo 20 links: {r['mujoco_steps_per_s']:,.0f} steps/s; against links")
    lines += [
        f"  {row['links']:>3} links, dt {row['timestep']:g} s: {row['steps_per_s']:>9,} "
        f"steps/s ({row['realtime_factor']}× real time)"
        for row in r["mujoco_scaling"]
    ]
    return lines
