"""Speed of the SB3 adapter over the batched FE env against SB3's make_vec_env.

Usage: ``python benchmarks/sb3_vec.py [--task slew] [--num-envs 64]
[--steps 400] [--repeats 5] [--smoke]``; prints one JSON object.  Needs the
``rl`` extra (stable-baselines3, torch).  Both are SB3 ``VecEnv`` objects
holding ``num_envs`` FE episodes of ``mjsat/FlexSat-<Task>-v0``:
``mjsat.suite.sb3.make_sb3_vec_env`` (:class:`~mjsat.suite.sb3.FlexSatVecEnv`
over the batched vector env, one matrix product per step) and
``stable_baselines3.common.env_util.make_vec_env(id, num_envs,
env_kwargs={"backend": "fe"})`` (a ``DummyVecEnv`` of Monitor-wrapped
single environments).  Timed: ``steps`` calls of ``step`` with uniform
random float32 actions drawn beforehand, after a seeded ``reset``
(construction and reset not timed); episodes end (and restart) inside the
timed loop only if ``steps`` exceeds 3000.  Steps/s counts sub-environment
steps.  The two are timed in turn, ``repeats`` times each.  Reported:
``sb3_vec_speedup`` = adapter steps/s ÷ make_vec_env steps/s of the best
repeat of each (other jobs on a shared machine only ever slow a repeat
down), and the same ratio of the medians; target ≥ 10.  ``--smoke``: 8
envs, 20 steps, 1 repeat (a few seconds; the same keys).  Set
OPENBLAS_NUM_THREADS=1 on a shared machine (benchmarks/harness.py does, unless
it is already set).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import harness  # first: one BLAS thread, this checkout's mjsat

# isort: split
import numpy as np
from stable_baselines3.common.env_util import make_vec_env

from mjsat.registration import GYM_IDS
from mjsat.suite.sb3 import make_sb3_vec_env

TARGET = 10.0


def steps_per_second(envs, actions: np.ndarray) -> float:
    """Sub-environment steps per second over ``actions`` (steps, n, 1)."""
    envs.seed(0)
    envs.reset()
    start = time.perf_counter()
    for a in actions:
        envs.step(a)
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="slew", choices=sorted(GYM_IDS))
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=400, help="step calls per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, a few seconds")
    args = parser.parse_args(argv)
    if args.smoke:
        args.num_envs, args.steps, args.repeats = 8, 20, 1
    env_id = GYM_IDS[args.task]
    envs = {
        "adapter": make_sb3_vec_env(env_id, n_envs=args.num_envs),
        "make_vec_env": make_vec_env(env_id, n_envs=args.num_envs, env_kwargs={"backend": "fe"}),
    }
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (args.steps, args.num_envs, 1)).astype(np.float32)
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.repeats):
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, actions))
    times = harness.compared(
        rates, {"adapter": "adapter", "make_vec_env": "make_vec_env"}, "sb3_vec_speedup"
    )
    result = {
        "benchmark": "sb3_vec",
        "id": env_id,
        "num_envs": args.num_envs,
        "steps": args.steps,
        "repeats": args.repeats,
        "smoke": args.smoke,
        **times,
        "target": TARGET,
        "pass": times["sb3_vec_speedup"] >= TARGET,
        "load_average": os.getloadavg()[0],
    }
    print(harness.to_json(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
