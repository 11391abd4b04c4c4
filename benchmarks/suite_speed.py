"""Time one full episode of the MuJoCo-backed ``flexsat/slew`` task.

Usage: ``python benchmarks/suite_speed.py [--repeats N] [--plant mujoco|fe]
[--smoke]``; prints one JSON object.  An episode is 150 s, 3000 control steps of 0.05 s
(30,000 MuJoCo steps of 0.005 s), driven by a fixed policy: the PD law
(kp = 20 N·m/rad, kd = 200 N·m·s/rad) through ``ControllerPolicy``.  Timed:
``env.reset()`` and every ``env.step`` (observations, reward, policy
included); environment construction is not.  Single-threaded (MuJoCo's
stepping is).  Target: < 2 s per episode.  Keys: ``benchmark``, ``plant``,
``policy``, ``steps``, ``episode_seconds``, ``repeats``, ``min_s``,
``median_s``, ``max_s`` (per episode), ``median_cpu_s`` (the same in CPU
time, steadier on a shared machine), ``return`` (the first episode's),
``target_s``, ``pass``, ``smoke``.
"""

from __future__ import annotations

import sys

import harness  # first: one BLAS thread, this checkout's mjsat

from mjsat import suite
from mjsat.control.pd import PD
from mjsat.suite import policies

TARGET_S = 2.0
KEYS = (
    "benchmark", "plant", "policy", "steps", "episode_seconds", "repeats", "min_s",
    "median_s", "max_s", "median_cpu_s", "return", "target_s", "pass", "smoke",
)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = harness.SizedParser(description=__doc__.splitlines()[0])
    parser.add_size("--repeats", 3, 1, "timed episodes")
    parser.add_argument("--plant", default="mujoco", choices=suite.PLANTS)
    args = parser.parse_args(argv)
    env = suite.load("flexsat", "slew", environment_kwargs={"plant": args.plant})
    policy = policies.ControllerPolicy.for_environment(PD(), env)
    episodes = []  # (return, steps) of each timed episode
    timing = harness.timed(lambda: episodes.append(policies.run_episode(env, policy)), args.repeats)
    result = {
        "benchmark": "suite_slew_episode",
        "plant": args.plant,
        "policy": "pd(kp=20, kd=200)",
        "steps": episodes[-1][1],
        "episode_seconds": 150.0,
        "repeats": args.repeats,
        **harness.spread(timing),
        "return": episodes[0][0],
        **harness.verdict(timing["s"], TARGET_S, args.smoke),
    }
    print(harness.to_json(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
