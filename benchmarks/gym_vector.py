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
``load_average``, ``smoke``; and by CPU time (this process's, steadier on a
shared machine) ``vector_cpu_steps_per_s``, ``sync_cpu_steps_per_s`` (best
repeats) and ``gym_vector_speedup_cpu``.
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
    "vector_cpu_steps_per_s",
    "sync_cpu_steps_per_s",
    "gym_vector_speedup_cpu",
)


def steps_per_second(envs, actions: np.ndarray) -> tuple[float, float]:
    """Sub-environment steps per second over ``actions`` (steps, n, 1), by
    wall and by CPU time."""
    envs.reset(seed=0)
    cpu, start = time.process_time(), time.perf_counter()
    for a in actions:
        envs.step(a)
    steps = actions.shape[0] * actions.shape[1]
    # (the CPU clock ticks in ns on Linux; the max only guards a coarse one)
    cpu_s = max(time.process_time() - cpu, 1e-9)
    return steps / (time.perf_counter() - start), steps / cpu_s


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
    rates: dict[str, list[float]] = {mode: [] for mode in envs}
    cpu_rates: dict[str, list[float]] = {mode: [] for mode in envs}
    for _ in range(args.repeats):
        for mode, env in envs.items():
            rate, cpu_rate = steps_per_second(env, actions)
            rates[mode].append(rate)
            cpu_rates[mode].append(cpu_rate)
    vector, sync = (max(rates[m]) for m in ("vector_entry_point", "sync"))
    vector_cpu, sync_cpu = (max(cpu_rates[m]) for m in ("vector_entry_point", "sync"))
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
        "vector_cpu_steps_per_s": vector_cpu,
        "sync_cpu_steps_per_s": sync_cpu,
        "gym_vector_speedup_cpu": vector_cpu / sync_cpu,
    }
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
