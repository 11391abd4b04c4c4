"""Physics steps per second of the generated MuJoCo models, on one core.

    python benchmarks/mujoco_speed.py [--steps N] [--repeats R]

Prints one JSON object: for each model kind (20 segments, default time step)
the best-of-R rate of ``mujoco.mj_step(m, d, N)`` from a deflected, moving
state, and the wall time of one ``MujocoPlant.step`` (one control period,
including the measurement).  Target (issue 3): links >= 100,000 steps/s.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco

from mjsat.params import Params
from mjsat.plants.mujoco import MujocoPlant


def physics_rate(plant: MujocoPlant, steps: int, repeats: int) -> float:
    """Best physics steps/s over ``repeats`` runs of ``steps`` steps."""
    best = 0.0
    for _ in range(repeats):
        plant.reset(tip_deflection=0.05, hub_rate=0.01)
        start = time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        best = max(best, steps / (time.perf_counter() - start))
    return best


def control_step_us(plant: MujocoPlant, count: int = 2000) -> float:
    """Mean wall time [µs] of one plant step (one control period)."""
    plant.reset(tip_deflection=0.05)
    start = time.perf_counter()
    for _ in range(count):
        plant.step(0.0)
    return 1e6 * (time.perf_counter() - start) / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    result = {"mujoco_version": mujoco.__version__}
    for kind in ("links", "flexcomp"):
        params = Params(mujoco_model=kind)
        plant = MujocoPlant(params)
        result[kind] = {
            "segments": params.segments,
            "timestep": plant.params.mujoco_timestep,
            "nv": int(plant.model.nv),
            "steps_per_s": round(physics_rate(plant, args.steps, args.repeats)),
            "control_step_us": round(control_step_us(plant), 1),
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
