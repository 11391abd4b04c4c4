"""Physics steps per second of the generated MuJoCo models, on one core.

    python benchmarks/mujoco_speed.py [--steps N] [--repeats R] [--smoke]

Prints one JSON object: ``mujoco_version``, ``smoke``, and for each model
kind, ``links`` and ``flexcomp`` (20 segments, default time step: its
``segments``, ``timestep`` [s], ``nv``), the best-of-R rate of
``mujoco.mj_step(m, d, N)`` from a deflected, moving state
(``steps_per_s``; by CPU time ``cpu_steps_per_s``), and the wall time of
one ``MujocoPlant.step`` (one control period, including the measurement:
``control_step_us``).  Target:
links >= 100,000 steps/s.  One BLAS thread (benchmarks/harness.py).
"""

from __future__ import annotations

import json
import time

import harness  # first: one BLAS thread, this checkout's mjsat
import mujoco

from mjsat.params import Params
from mjsat.plants.mujoco import MujocoPlant

KEYS = (
    "mujoco_version",
    "smoke",
    "links.segments",
    "links.timestep",
    "links.nv",
    "links.steps_per_s",
    "links.cpu_steps_per_s",
    "links.control_step_us",
    "flexcomp.segments",
    "flexcomp.timestep",
    "flexcomp.nv",
    "flexcomp.steps_per_s",
    "flexcomp.cpu_steps_per_s",
    "flexcomp.control_step_us",
)


def physics_rate(plant: MujocoPlant, steps: int, repeats: int) -> tuple[float, float]:
    """Best physics steps/s over ``repeats`` runs of ``steps`` steps, by wall
    and by CPU time."""
    best, best_cpu = 0.0, 0.0
    for _ in range(repeats):
        plant.reset(tip_deflection=0.05, hub_rate=0.01)
        cpu, start = time.process_time(), time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        best = max(best, steps / (time.perf_counter() - start))
        best_cpu = max(best_cpu, steps / max(time.process_time() - cpu, 1e-9))
    return best, best_cpu


def control_step_us(plant: MujocoPlant, count: int = 2000) -> float:
    """Mean wall time [µs] of one plant step (one control period)."""
    plant.reset(tip_deflection=0.05)
    start = time.perf_counter()
    for _ in range(count):
        plant.step(0.0)
    return 1e6 * (time.perf_counter() - start) / count


def main(argv: list[str] | None = None) -> None:
    parser = harness.SizedParser(description=__doc__.splitlines()[0])
    parser.add_size("--steps", 200_000, 2000, "physics steps per timed run")
    parser.add_size("--repeats", 3, 1, "timed runs (the best is reported)")
    parser.add_size("--count", 2000, 100, "plant steps timed for control_step_us")
    args = parser.parse_args(argv)
    result: dict = {"mujoco_version": mujoco.__version__, "smoke": args.smoke}
    for kind in ("links", "flexcomp"):
        params = Params(mujoco_model=kind)
        plant = MujocoPlant(params)
        rate, cpu_rate = physics_rate(plant, args.steps, args.repeats)
        result[kind] = {
            "segments": params.segments,
            "timestep": plant.params.mujoco_timestep,
            "nv": int(plant.model.nv),
            "steps_per_s": round(rate),
            "cpu_steps_per_s": round(cpu_rate),
            "control_step_us": round(control_step_us(plant, args.count), 1),
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
