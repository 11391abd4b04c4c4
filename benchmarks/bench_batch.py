"""Batched episodes: a batched FEPlant's episodes as matrix products against
the one-at-a-time loop, and open-loop MuJoCo episodes through
``mujoco.rollout`` against plant and bare ``mj_step`` loops.

Keys: ``fe_batch`` {``noise_seeds`` (rows: ``episodes``,
``batch_episodes_per_s``, ``loop_episodes_per_s``, ``speedup``),
``perturbed_params`` (``batch_episodes_per_s``, ``speedup_vs_loop``)} and
``mujoco_rollout`` (``rollout_1_thread_episodes_per_s``,
``rollout_2_thread_episodes_per_s``, ``plant_loop_episodes_per_s``,
``mj_step_loop_episodes_per_s``).
"""

from __future__ import annotations

import time

import harness
import mujoco
import numpy as np

from mjsat import experiment, metrics, mjcf
from mjsat.control.pd import PD
from mjsat.params import Params
from mjsat.plants.base import Disturbance
from mjsat.plants.fe import FEPlant
from mjsat.plants.mujoco import MujocoPlant, mujoco_initial_states, rollout_mujoco

KEYS = (
    "fe_batch.noise_seeds.*.episodes",
    "fe_batch.noise_seeds.*.batch_episodes_per_s",
    "fe_batch.noise_seeds.*.loop_episodes_per_s",
    "fe_batch.noise_seeds.*.speedup",
    "fe_batch.perturbed_params.batch_episodes_per_s",
    "fe_batch.perturbed_params.speedup_vs_loop",
    "mujoco_rollout.rollout_1_thread_episodes_per_s",
    "mujoco_rollout.rollout_2_thread_episodes_per_s",
    "mujoco_rollout.plant_loop_episodes_per_s",
    "mujoco_rollout.mj_step_loop_episodes_per_s",
)


def fe_batch(sizes, size: str) -> dict:
    """Episodes/s of B noisy closed-loop 150 s PD episodes: the batched FEPlant vs the
    one-at-a-time loop (FEPlant.step + the PD law + a Disturbance)."""
    p, duration, ref = Params(), 150.0, 0.1
    K = experiment.steps_for(duration, p.control_dt)
    pd = PD()
    rows = []
    loop_rate = None
    for B in sizes:
        noise = np.random.default_rng(B).normal(scale=[0.05, 0.01], size=(B, K, 2))
        fb = FEPlant(p, episodes=B)
        fb.reset()
        t0 = time.perf_counter()
        bt = experiment.simulate(fb, pd, duration, reference=ref, disturbances=noise)
        tb = time.perf_counter() - t0
        if loop_rate is None:  # the per-episode loop cost does not depend on B
            n_loop = harness.pick(size, 1, 3, 10)
            plant = FEPlant(p)
            t0 = time.perf_counter()
            for i in range(n_loop):
                m = plant.reset()
                for k in range(K):
                    m = plant.step(pd(m, ref), Disturbance(*noise[i % B, k]))
            loop_rate = n_loop / (time.perf_counter() - t0)
        rows.append(
            {
                "episodes": B,
                "batch_episodes_per_s": round(B / tb, 1),
                "loop_episodes_per_s": round(loop_rate, 1),
                "speedup": round(B / tb / loop_rate, 1),
                "cost_mean": float(np.mean(metrics.cost(bt))),
            }
        )
    # Parameter perturbations: a stacked Φ, one batched matmul per period.
    B = sizes[-1] if size != "full" else min(sizes[-1], 200)
    rng = np.random.default_rng(1)
    plist = [p.replace(J=p.J * f1, rho=p.rho * f2) for f1, f2 in rng.uniform(0.8, 1.2, size=(B, 2))]
    t0 = time.perf_counter()
    fb = FEPlant(plist)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    experiment.simulate(fb, pd, duration, reference=ref)
    tb = time.perf_counter() - t0
    perturbed = {
        "episodes": B,
        "build_s": round(t_build, 3),
        "batch_episodes_per_s": round(B / tb, 1),
        "speedup_vs_loop": round(B / tb / loop_rate, 1),
    }
    return {"noise_seeds": rows, "perturbed_params": perturbed}


def mujoco_rollout(B: int, size: str) -> dict:
    """Episodes/s of B open-loop 150 s episodes (random torques held per
    control period): mujoco.rollout vs MujocoPlant.step one at a time vs a
    bare mj_step loop."""
    p = Params()
    K = experiment.steps_for(150.0, p.control_dt)
    nstep = mjcf.substeps(p)  # physics steps per control period, "auto" resolved
    torques = np.random.default_rng(0).normal(scale=2.0, size=(B, K))
    models, X0 = mujoco_initial_states(p, B)
    out = {"episodes": B, "physics_steps_per_episode": K * nstep}
    for threads in (1, 2):
        t0 = time.perf_counter()
        rollout_mujoco(models[0], X0, torques, nstep, threads=threads)
        out[f"rollout_{threads}_thread_episodes_per_s"] = round(B / (time.perf_counter() - t0), 2)
    plant = MujocoPlant(p)
    n_loop = 1 if size != "full" else 3
    t0 = time.perf_counter()
    for i in range(n_loop):
        plant.reset()
        for k in range(K):
            plant.step(torques[i, k])
    out["plant_loop_episodes_per_s"] = round(n_loop / (time.perf_counter() - t0), 2)
    m, d = plant.model, plant.data
    t0 = time.perf_counter()
    for i in range(n_loop):
        mujoco.mj_resetData(m, d)
        for k in range(K):
            d.ctrl[0] = torques[i, k]
            mujoco.mj_step(m, d, nstep)
    out["mj_step_loop_episodes_per_s"] = round(n_loop / (time.perf_counter() - t0), 2)
    return out


def run(size: str) -> dict:
    """The module's keys (module docstring) at run size ``size``."""
    return {
        "fe_batch": fe_batch(harness.pick(size, (1, 4), (1, 10, 100), (1, 10, 100, 1000)), size),
        "mujoco_rollout": mujoco_rollout(harness.pick(size, 2, 4, 16), size),
    }


def report(r: dict) -> list[str]:
    lines = ["Batched FE (150 s noisy PD episodes)"]
    lines += [
        f"  B={row['episodes']:>5}: {row['batch_episodes_per_s']:>8} episodes/s vs loop "
        f"{row['loop_episodes_per_s']} ({row['speedup']}×)"
        for row in r["fe_batch"]["noise_seeds"]
    ]
    pp = r["fe_batch"]["perturbed_params"]
    lines.append(
        f"  perturbed parameters, B={pp['episodes']}: {pp['batch_episodes_per_s']} "
        f"episodes/s ({pp['speedup_vs_loop']}× the loop)"
    )
    lines.append(
        "MuJoCo rollout (150 s open-loop episodes): "
        + ", ".join(f"{k} {v}" for k, v in r["mujoco_rollout"].items())
    )
    return lines
