"""Whole episodes: a DeePC run in process (data collection included), its
MuJoCo physics floor, and the command line end to end.

Keys:

- ``episode_s``: ``fe_deepc`` and ``mujoco_deepc``, the median wall time of
  ``experiment.run`` of a 150 s nominal DeePC run (default preset) in this
  process with every cache emptied first (DeePC's data, the pulse
  response's sample period, the DeePC build), after one warm-up run (so
  imports and first-call costs are not counted); ``*_cpu`` the same in CPU
  time.  ``mujoco_floor``: that MuJoCo run's physics steps (pulse response,
  data collection, closed loop: ``mujoco_physics_steps``) times the time of
  one bare ``mj_step`` (``mj_step_us``, measured around the runs), i.e. what
  the physics alone costs; ``mujoco_over_floor`` their ratio (``_cpu``: the
  same in CPU time, steadier on a shared machine).
- ``end_to_end_detail``: ``mjsat run --plant P --controller deepc --json``
  in a subprocess (process start, imports and data collection included),
  with the caller's BLAS threads and with one; ``import_s``; ``table``
  (``mjsat table --json``, both plants) and ``table_floor``, the physics
  steps of its MuJoCo cells (:func:`table_physics_steps`) times one bare
  ``mj_step``.  ``table_s``: the table's time.
"""

from __future__ import annotations

import functools
import statistics
import sys
import time

import harness
import mujoco

from mjsat import datacollect, experiment, table
from mjsat.control.deepc import clear_build_cache
from mjsat.plants.mujoco import MujocoPlant
from mjsat.spec import make_spec


def cold_run(spec) -> experiment.RunResult:
    """``experiment.run(spec)`` with every cache emptied first."""
    datacollect.CACHE.clear()
    datacollect.auto_sample_period.cache_clear()
    clear_build_cache()
    return experiment.run(spec)


def physics_steps(result: experiment.RunResult, nstep: int) -> int:
    """Physics steps of a DeePC run on MuJoCo: its pulse response, its data
    collection and its closed loop, each ``nstep`` per control period."""
    spec, dt = result.spec, result.spec.params.control_dt
    pulse = int(round(spec.data.pulse_duration / dt))
    data = spec.data.samples * result.diagnostics["hold"]
    return nstep * (pulse + data + spec.steps)


def table_physics_steps() -> int:
    """Physics steps of the MuJoCo half of ``mjsat table``: each closed
    loop, and for each DeePC cell its pulse response and data collection
    (the sample period from :func:`datacollect.auto_sample_period`)."""
    total = 0
    for spec in table.table_specs(["mujoco"]):
        nstep = MujocoPlant(spec.params).nstep
        total += nstep * spec.steps
        if spec.controller == "deepc":
            params, noisy, sensed, _ = datacollect.data_params(spec)
            period = datacollect.auto_sample_period(
                "mujoco", params, noisy, spec.seed, spec.data.pulse_duration, sensed
            )
            hold = int(round(period / params.control_dt))
            pulse = int(round(spec.data.pulse_duration / params.control_dt))
            total += nstep * (pulse + spec.data.samples * hold)
    return total


def mj_step_us(steps: int = 20_000, repeats: int = 5) -> tuple[float, float]:
    """Median wall and CPU time [µs] of one bare ``mj_step`` of the 20-link
    model from a deflected, moving state."""
    plant = MujocoPlant()
    walls, cpus = [], []
    for _ in range(repeats):
        plant.reset(tip_deflection=0.05, hub_rate=0.01)
        c0, t0 = time.process_time(), time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        walls.append((time.perf_counter() - t0) / steps)
        cpus.append((time.process_time() - c0) / steps)
    return 1e6 * statistics.median(walls), 1e6 * statistics.median(cpus)


def in_process(quick: bool) -> dict:
    """The in-process episodes and the MuJoCo floor (module docstring)."""
    out = {}
    for plant, repeats in (("fe", 3 if quick else 7), ("mujoco", 1 if quick else 3)):
        spec = make_spec(plant=plant, controller="deepc")
        result = cold_run(spec)  # warm-up
        step_before = mj_step_us() if plant == "mujoco" else None
        t = harness.timed(functools.partial(cold_run, spec), repeats)
        out[f"{plant}_deepc"], out[f"{plant}_deepc_cpu"] = t["s"], t["cpu_s"]
        out[f"{plant}_deepc_runs"] = t["runs"]
        if plant == "mujoco":
            step_after = mj_step_us()
            per_step = statistics.median([step_before[0], step_after[0]])
            per_step_cpu = statistics.median([step_before[1], step_after[1]])
            steps = physics_steps(result, MujocoPlant(spec.params).nstep)
            out.update(
                mj_step_us=per_step,
                mj_step_cpu_us=per_step_cpu,
                mujoco_physics_steps=steps,
                mujoco_floor=steps * per_step * 1e-6,
                mujoco_floor_cpu=steps * per_step_cpu * 1e-6,
            )
            out["mujoco_over_floor"] = out["mujoco_deepc"] / out["mujoco_floor"]
            out["mujoco_over_floor_cpu"] = out["mujoco_deepc_cpu"] / out["mujoco_floor_cpu"]
    return out


def end_to_end(quick: bool) -> dict:
    run = [*harness.MJSAT, "run", "--controller", "deepc", "--duration", "150", "--json"]
    return {
        "fe_deepc": harness.wall(run + ["--plant", "fe"], 1 if quick else 3),
        "fe_deepc_one_blas_thread": harness.wall(
            run + ["--plant", "fe"], 1 if quick else 3, harness.ONE_THREAD_ENV
        ),
        "mujoco_deepc": harness.wall(run + ["--plant", "mujoco"], 1 if quick else 2),
        "import_s": harness.wall([sys.executable, "-c", "import mjsat.cli"], 3),
        "table": harness.wall([*harness.MJSAT, "table", "--json"], 1),
    }


def run(quick: bool) -> dict:
    e2e = end_to_end(quick)
    steps = table_physics_steps()
    per_step, per_step_cpu = mj_step_us()
    e2e["table_floor"] = {
        "physics_steps": steps,
        "mj_step_us": per_step,
        "s": steps * per_step * 1e-6,
        "cpu_s": steps * per_step_cpu * 1e-6,
    }
    return {"episode_s": in_process(quick), "end_to_end_detail": e2e, "table_s": e2e["table"]["s"]}


def report(r: dict) -> list[str]:
    e, d, f = r["episode_s"], r["end_to_end_detail"], harness.fmt
    return [
        f"In process (s, caches emptied): fe deepc {f(e['fe_deepc'])} (cpu "
        f"{f(e['fe_deepc_cpu'])}), mujoco deepc {f(e['mujoco_deepc'])} (cpu "
        f"{f(e['mujoco_deepc_cpu'])}); MuJoCo floor {f(e['mujoco_floor'])} s = "
        f"{e['mujoco_physics_steps']:,} steps × {f(e['mj_step_us'])} µs; ratio "
        f"{f(e['mujoco_over_floor'])} (in CPU time {f(e['mujoco_over_floor_cpu'])})",
        f"End to end (s): fe deepc {f(d['fe_deepc']['s'])} (one BLAS thread "
        f"{f(d['fe_deepc_one_blas_thread']['s'])}), mujoco deepc "
        f"{f(d['mujoco_deepc']['s'])}, table {f(r['table_s'])} (its MuJoCo physics "
        f"alone {f(d['table_floor']['s'])}: {d['table_floor']['physics_steps']:,} steps), "
        f"import {f(d['import_s']['s'])}",
    ]
