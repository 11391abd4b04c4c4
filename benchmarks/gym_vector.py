"""Speed of the batched FE vector environment against Gymnasium's SyncVectorEnv.

Usage: ``python benchmarks/gym_vector.py [--task slew] [--num-envs 64]
[--steps 400] [--repeats 5] [--smoke]``; prints one JSON object.  Both vector
environments hold ``num_envs`` FE episodes of ``mjsat/FlexSat-<Task>-v0``:
``make_vec(..., vectorization_mode="vector_entry_point", backend="fe")``
(:class:`mjsat.suite.gym_vector.FlexSatVectorEnv`, one matrix product per
step) and ``make_vec(..., vectorization_mode="sync", backend="fe")`` (one
``FlexSatEnv`` per episode, each driving its dm_control environment).
Timed: ``steps`` calls of ``step`` with uniform random actions drawn
beforehand, after a seeded ``reset`` (construction and reset not timed).
Steps/s counts sub-environment steps (num_envs per call).  The two are
timed in turn, ``repeats`` times each.  Reported: ``gym_vector_speedup`` =
vector steps/s ÷ sync steps/s of the best repeat of each (other jobs on a
shared machine only ever slow a repeat down), and the same ratio of the
medians; target ≥ 10.  Set OPENBLAS_NUM_THREADS=1 on a shared machine (done
here unless already set, benchmarks/harness.py).  Keys: ``benchmark``,
``id``, ``num_envs``, ``steps``, ``repeats``, ``vector_steps_per_s``,
``sync_steps_per_s``, ``gym_vector_speedup``, ``gym_vector_speedup_median``,
``vector_steps_per_s_all``, ``sync_steps_per_s_all``, ``target``, ``pass``,
``load_average``, ``smoke``.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time

import harness  # first: one BLAS thread, this checkout's mjsat

# isort: split
import gymnasium
import numpy as np

from mjsat.registration import GYM_IDS

TARGET = 10.0
KEYS = (
    "benchmark",
    "id",
    "num_envs",
    "steps",
    "repeats",
    "vector_steps_per_s",
    "sync_steps_per_s",
    "gym_vector_speedup",
    "gym_vector_speedup_median",
    "vector_steps_per_s_all",
    "sync_steps_per_s_all",
    "target",
    "pass",
    "load_average",
    "smoke",
)


def steps_per_second(envs, actions: np.ndarray) -> float:
    """Sub-environment steps per second over ``actions`` (steps, n, 1)."""
    envs.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        envs.step(a)
    return actions.shape[0] * actions.shape[1] / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = harness.SizedParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="slew", choices=sorted(GYM_IDS))
    parser.add_size("--num-envs", 64, 4, "episodes in each vector environment")
    parser.add_size("--steps", 400, 20, "step calls per repeat")
    parser.add_size("--repeats", 5, 1, "timed runs of each vector environment")
    args = parser.parse_args(argv)
    env_id = GYM_IDS[args.task]
    envs = {
        mode: gymnasium.make_vec(
            env_id, num_envs=args.num_envs, vectorization_mode=mode, backend="fe"
        )
        for mode in ("vector_entry_point", "sync")
    }
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (args.steps, args.num_envs, 1))
    rates = {mode: [] for mode in envs}
    for _ in range(args.repeats):
        for mode, env in envs.items():
            rates[mode].append(steps_per_second(env, actions))
    vector, sync = (max(rates[m]) for m in ("vector_entry_point", "sync"))
    median = {m: statistics.median(r) for m, r in rates.items()}
    result = {
        "benchmark": "gym_vector",
        "id": env_id,
        "num_envs": args.num_envs,
        "steps": args.steps,
        "repeats": args.repeats,
        "vector_steps_per_s": vector,
        "sync_steps_per_s": sync,
        "gym_vector_speedup": vector / sync,
        "gym_vector_speedup_median": median["vector_entry_point"] / median["sync"],
        "vector_steps_per_s_all": rates["vector_entry_point"],
        "sync_steps_per_s_all": rates["sync"],
        "target": TARGET,
        "pass": vector / sync >= TARGET,
        "load_average": os.getloadavg()[0],
        "smoke": args.smoke,
    }
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
