"""Speed of the batched vector environment against Gymnasium's SyncVectorEnv.

Usage: ``python benchmarks/gym_vector.py [--backend fe] [--task slew]
[--threads N] [--num-envs 64] [--steps 400] [--repeats 5] [--smoke]``; prints one JSON
object.  Both vector environments hold ``num_envs`` episodes of
``mjsat/FlexSat-<Task>-v0`` on the ``backend``'s plant (``fe`` or
``mujoco``): ``make_vec(..., vectorization_mode="vector_entry_point")``
(:class:`mjsat.suite.gym_vector.FlexSatVectorEnv`: on FE one matrix product
per step, on MuJoCo one ``mujoco.rollout`` call on one thread per core) and
``make_vec(..., vectorization_mode="sync")`` (one ``FlexSatEnv`` per
episode, stepped one after another).
Timed: ``steps`` calls of ``step`` with uniform random actions drawn
beforehand, after a seeded ``reset`` (construction and reset not timed).
Steps/s counts sub-environment steps (num_envs per call).  The two are
timed in turn, ``repeats`` times each.  Reported: the speedup, vector
steps/s ÷ sync steps/s of the best repeat of each (other jobs on a shared
machine only ever slow a repeat down), as ``gym_vector_speedup`` for FE
(target ≥ 10) or ``gym_vector_speedup_mujoco`` for MuJoCo (target ≥ 3; the
other one null), and the same ratio of the medians.  Set
OPENBLAS_NUM_THREADS=1 on a shared machine (done here unless already set,
benchmarks/harness.py).  Keys: ``benchmark``, ``backend``, ``id``,
``num_envs``, ``steps``, ``repeats``, ``vector_steps_per_s``,
``sync_steps_per_s``, ``gym_vector_speedup``, ``gym_vector_speedup_mujoco``,
``gym_vector_speedup_median``, ``vector_steps_per_s_all``,
``sync_steps_per_s_all``, ``target``, ``pass``, ``load_average``, ``smoke``;
and by CPU time (this process's, steadier on a shared machine)
``vector_cpu_steps_per_s``, ``sync_cpu_steps_per_s`` (best repeats) and
``gym_vector_speedup_cpu`` (CPU time of every thread: for MuJoCo's rollout
threads it counts work, not waiting).
"""

from __future__ import annotations

import os
import sys
import time

import harness  # first: one BLAS thread, this checkout's mjsat

# isort: split
import gymnasium
import numpy as np

from mjsat.registration import GYM_IDS

#: Speedup targets by backend.
TARGETS = {"fe": 10.0, "mujoco": 3.0}
#: The headline key of each backend's run (the other's is null).
SPEEDUP_KEYS = {"fe": "gym_vector_speedup", "mujoco": "gym_vector_speedup_mujoco"}
KEYS = (
    "benchmark",
    "backend",
    "id",
    "num_envs",
    "steps",
    "repeats",
    "vector_steps_per_s",
    "sync_steps_per_s",
    "gym_vector_speedup",
    "gym_vector_speedup_mujoco",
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
OPTIONAL = {"gym_vector_speedup": None, "gym_vector_speedup_mujoco": None}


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
    parser.add_argument("--backend", default="fe", choices=sorted(TARGETS))
    parser.add_argument("--task", default="slew", choices=sorted(GYM_IDS))
    parser.add_argument(
        "--threads", type=int, default=None, help="MuJoCo rollout threads (default: one per core)"
    )
    parser.add_size("--num-envs", 64, 4, "episodes in each vector environment")
    parser.add_size("--steps", 400, 20, "step calls per repeat")
    parser.add_size("--repeats", 5, 1, "timed runs of each vector environment")
    args = parser.parse_args(argv)
    env_id = GYM_IDS[args.task]
    threads = {} if args.threads is None else {"threads": args.threads}
    envs = {
        "vector_entry_point": gymnasium.make_vec(
            env_id,
            num_envs=args.num_envs,
            vectorization_mode="vector_entry_point",
            backend=args.backend,
            **threads,
        ),
        "sync": gymnasium.make_vec(
            env_id, num_envs=args.num_envs, vectorization_mode="sync", backend=args.backend
        ),
    }
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (args.steps, args.num_envs, 1))
    rates: dict[str, list[float]] = {mode: [] for mode in envs}
    cpu_rates: dict[str, list[float]] = {mode: [] for mode in envs}
    for _ in range(args.repeats):
        for mode, env in envs.items():
            rate, cpu_rate = steps_per_second(env, actions)
            rates[mode].append(rate)
            cpu_rates[mode].append(cpu_rate)
    vector_cpu, sync_cpu = (max(cpu_rates[m]) for m in ("vector_entry_point", "sync"))
    target = TARGETS[args.backend]
    times = harness.compared(
        rates, {"vector_entry_point": "vector", "sync": "sync"}, "gym_vector_speedup"
    )
    speedup = times.pop("gym_vector_speedup")
    speedups = {key: None for key in SPEEDUP_KEYS.values()}
    speedups[SPEEDUP_KEYS[args.backend]] = speedup
    result = {
        "benchmark": "gym_vector",
        "backend": args.backend,
        "id": env_id,
        "num_envs": args.num_envs,
        "steps": args.steps,
        "repeats": args.repeats,
        **speedups,
        **times,
        "target": target,
        "pass": speedup >= target,
        "load_average": os.getloadavg()[0],
        "smoke": args.smoke,
        "vector_cpu_steps_per_s": vector_cpu,
        "sync_cpu_steps_per_s": sync_cpu,
        "gym_vector_speedup_cpu": vector_cpu / sync_cpu,
    }
    for env in envs.values():
        env.close()
    print(harness.to_json(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
