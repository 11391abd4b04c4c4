"""Whole episodes: a DeePC run in process (data collection included), its
MuJoCo physics floor, and the command line end to end.

Keys:

- ``episode_s``: ``fe_deepc`` and ``mujoco_deepc``, the median wall time of
  ``experiment.run`` of a 150 s nominal DeePC run (default preset) in this
  process with every cache emptied first (DeePC's data, the pulse
  response's sample period, the DeePC build), after one warm-up run (so
  imports and first-call costs are not counted); ``fe_deepc_cpu`` and
  ``mujoco_deepc_cpu`` the same in CPU time.  ``mujoco_floor``: that MuJoCo
  run's physics steps (pulse response, data collection, closed loop:
  ``mujoco_physics_steps``) times the time of one bare ``mj_step``
  (``mj_step_us``, measured around the runs), i.e. what the physics alone
  costs; ``mujoco_over_floor`` their ratio (``mujoco_floor_cpu`` and
  ``mujoco_over_floor_cpu``: the same in CPU time, steadier on a shared
  machine).
- ``end_to_end_detail``: each a subprocess's median wall time ``s`` and CPU
  time ``cpu_s``: ``fe_deepc`` and ``mujoco_deepc`` (``mjsat run --plant P
  --controller deepc --json``, process start, imports and data collection
  included, with the caller's BLAS threads), ``fe_deepc_one_blas_thread``
  (with one), ``import_s`` (``import mjsat.cli``), ``table`` (``mjsat table
  --json``, both plants); and ``table_floor``, the ``physics_steps`` of the
  table's MuJoCo cells (:func:`table_physics_steps`) times one bare
  ``mj_step`` (``s``, and ``cpu_s`` in CPU time).
- ``table_s``: the table's wall time.

Run sizes: ``smoke`` runs DeePC on T = 1000 samples (in process and through
``mjsat run --spec``), one repeat each, and the table's ``nominal`` row
only (4 cells), in seconds.
"""

from __future__ import annotations

import functools
import os
import statistics
import sys
import tempfile
import time

import harness
import mujoco

from mjsat import datapolicy, experiment, table
from mjsat.control.deepc import clear_build_cache
from mjsat.plants.mujoco import MujocoPlant
from mjsat.scenarios import Scenario
from mjsat.spec import PAPER_SCENARIOS, RunSpec, make_spec

KEYS = (
    "episode_s.fe_deepc",
    "episode_s.fe_deepc_cpu",
    "episode_s.mujoco_deepc",
    "episode_s.mujoco_deepc_cpu",
    "episode_s.mujoco_floor",
    "episode_s.mujoco_floor_cpu",
    "episode_s.mujoco_over_floor",
    "episode_s.mujoco_over_floor_cpu",
    "episode_s.mujoco_physics_steps",
    "episode_s.mj_step_us",
    "end_to_end_detail.fe_deepc.s",
    "end_to_end_detail.fe_deepc.cpu_s",
    "end_to_end_detail.fe_deepc_one_blas_thread.s",
    "end_to_end_detail.mujoco_deepc.s",
    "end_to_end_detail.mujoco_deepc.cpu_s",
    "end_to_end_detail.import_s.s",
    "end_to_end_detail.table.s",
    "end_to_end_detail.table.cpu_s",
    "end_to_end_detail.table_floor.s",
    "end_to_end_detail.table_floor.physics_steps",
    "table_s",
)
#: Data length T of the smoke run's DeePC episodes.
SMOKE_SAMPLES = 1000
#: The table's scenarios in the smoke run (the full table: the paper's three).
SMOKE_SCENARIOS = ("nominal",)


def deepc_spec(plant: str, size: str) -> RunSpec:
    """The 150 s nominal DeePC run on ``plant`` at run size ``size``."""
    fields = {"data.samples": SMOKE_SAMPLES} if size == "smoke" else {}
    return make_spec(plant=plant, controller="deepc", **fields)


def cold_run(spec) -> experiment.RunResult:
    """``experiment.run(spec)`` with every cache emptied first."""
    datapolicy.CACHE.clear()
    datapolicy.PERIODS.clear()
    clear_build_cache()
    return experiment.run(spec)


def physics_steps(result: experiment.RunResult, nstep: int) -> int:
    """Physics steps of a DeePC run on MuJoCo: its pulse response, its data
    collection and its closed loop, each ``nstep`` per control period."""
    spec, dt = result.spec, result.spec.params.control_dt
    pulse = int(round(spec.data.pulse_duration / dt))
    data = spec.data.samples * result.diagnostics["hold"]
    return nstep * (pulse + data + spec.steps)


def table_physics_steps(scenarios=PAPER_SCENARIOS) -> int:
    """Physics steps of the MuJoCo half of ``mjsat table`` (its rows
    ``scenarios``): each closed loop, and for each DeePC cell its pulse
    response and data collection (the sample period from
    :func:`datapolicy.cached_sample_period`)."""
    total = 0
    for spec in table.table_specs(["mujoco"], scenarios=scenarios):
        nstep = MujocoPlant(spec.params).nstep
        total += nstep * spec.steps
        if spec.controller == "deepc":
            world = Scenario.from_spec(spec).for_data(spec.data.source)
            params = world.plant_params
            period = datapolicy.cached_sample_period(
                "mujoco", params, world.noisy, spec.seed, spec.data.pulse_duration, world.sensed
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


def in_process(size: str) -> dict:
    """The in-process episodes and the MuJoCo floor (module docstring)."""
    out = {}
    steps = harness.pick(size, (5000, 3), (20_000, 5), (20_000, 5))
    for plant, repeats in (
        ("fe", harness.pick(size, 1, 3, 7)),
        ("mujoco", harness.pick(size, 1, 1, 3)),
    ):
        spec = deepc_spec(plant, size)
        result = cold_run(spec)  # warm-up
        step_before = mj_step_us(*steps) if plant == "mujoco" else None
        t = harness.timed(functools.partial(cold_run, spec), repeats)
        out[f"{plant}_deepc"], out[f"{plant}_deepc_cpu"] = t["s"], t["cpu_s"]
        out[f"{plant}_deepc_runs"] = t["runs"]
        if plant == "mujoco":
            step_after = mj_step_us(*steps)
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


def end_to_end(size: str, folder: str) -> dict:
    """The command lines (module docstring); ``folder`` for the smoke run's
    spec files."""
    run = [*harness.MJSAT, "run", "--controller", "deepc", "--duration", "150", "--json"]
    if size == "smoke":
        path = os.path.join(folder, "spec.json")
        with open(path, "w") as f:
            f.write(deepc_spec("fe", size).to_json())
        run += ["--spec", path]
    table_cmd = [*harness.MJSAT, "table", "--json"]
    if size == "smoke":
        table_cmd += ["--scenarios", ",".join(SMOKE_SCENARIOS)]
    repeats = harness.pick(size, 1, 1, 3)
    return {
        "fe_deepc": harness.wall(run + ["--plant", "fe"], repeats),
        "fe_deepc_one_blas_thread": harness.wall(
            run + ["--plant", "fe"], repeats, harness.ONE_THREAD_ENV
        ),
        "mujoco_deepc": harness.wall(run + ["--plant", "mujoco"], harness.pick(size, 1, 1, 2)),
        "import_s": harness.wall(
            [sys.executable, "-c", "import mjsat.cli"], harness.pick(size, 1, 3, 3)
        ),
        "table": harness.wall(table_cmd, 1),
    }


def run(size: str) -> dict:
    """The module's keys (module docstring) at run size ``size``."""
    with tempfile.TemporaryDirectory() as folder:
        e2e = end_to_end(size, folder)
    steps = table_physics_steps(SMOKE_SCENARIOS if size == "smoke" else PAPER_SCENARIOS)
    per_step, per_step_cpu = mj_step_us(*harness.pick(size, (5000, 3), (20_000, 5), (20_000, 5)))
    e2e["table_floor"] = {
        "physics_steps": steps,
        "mj_step_us": per_step,
        "s": steps * per_step * 1e-6,
        "cpu_s": steps * per_step_cpu * 1e-6,
    }
    return {"episode_s": in_process(size), "end_to_end_detail": e2e, "table_s": e2e["table"]["s"]}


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
