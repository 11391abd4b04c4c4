"""``mjsat evaluate`` end to end: the command as a user runs it, timed as a
whole process (start-up, every baseline, the scorecard and its figures).

    python benchmarks/evaluate_speed.py [--smoke]

prints one JSON object, everything under the key ``evaluate``:

- ``quick_s``: ``mjsat evaluate lyapunov --track quick`` into a new folder
  (target <= 10 s on 2 cores);
- ``paper_s``: ``--track paper`` on both plants (target <= 30 s);
- ``robustness_s``: ``--track robustness --plants fe --workers 2`` (100 FE
  plants; target <= 90 s), and ``robustness_ray_s`` the same with
  ``--engine ray`` (a local Ray cluster started by the command);
  ``ray_vs_local`` = robustness_s / robustness_ray_s (target >= 0.9) and
  ``ray_rows_equal`` (1 when both scorecards' rows are equal, else 0);
  ``ray_fixed_s``, what a local Ray cluster costs whatever it runs (a process
  that imports ray, starts a 2-CPU cluster, warms two workers with the
  episode code and shuts down), and ``ray_vs_local_steady`` = robustness_s /
  (robustness_ray_s - ray_fixed_s): the episodes' rate on Ray against local;
- ``second``: ``mjsat evaluate pd --track quick`` into the folder of the
  first, ``ran``, ``reused`` and ``baselines_reused`` (every baseline row
  reused: ``baselines_ran`` is 0);
- every run evaluates the controller beside all seven baselines;
  ``load_average_start``, ``load_average_end``, ``machine``, ``smoke``.

``--smoke`` runs the quick track in place of the others, with one baseline,
to check that the script runs and prints every key (not a benchmark).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import harness  # first: one BLAS thread in this process too, this checkout's mjsat

KEYS = (
    "evaluate.quick_s",
    "evaluate.paper_s",
    "evaluate.robustness_s",
    "evaluate.robustness_ray_s",
    "evaluate.ray_vs_local",
    "evaluate.ray_rows_equal",
    "evaluate.ray_fixed_s",
    "evaluate.ray_vs_local_steady",
    "evaluate.second.ran",
    "evaluate.second.reused",
    "evaluate.second.baselines_reused",
    "evaluate.second.baselines_ran",
    "evaluate.load_average_start",
    "evaluate.load_average_end",
    "evaluate.machine",
    "evaluate.smoke",
)
REQUIRES = ("ray",)


def evaluate(out: str, *args: str) -> tuple[float, dict]:
    """(wall time [s], --json result) of ``mjsat evaluate ARGS --out OUT``."""
    cmd = [*harness.MJSAT, "evaluate", *args, "--out", out, "--json"]
    start = time.perf_counter()
    done = subprocess.run(
        cmd, capture_output=True, text=True, env=harness.SUBPROCESS_ENV, cwd=harness.ROOT
    )
    wall = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()}")
    return wall, json.loads(done.stdout)


RAY_FIXED = """
import ray
ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
warm = ray.remote(lambda: __import__("mjsat.sweep.worker") and 1)
ray.get([warm.remote() for _ in range(2)])
ray.shutdown()
"""


def ray_fixed() -> float:
    """Wall time [s] of a process that only starts, warms and stops a local
    Ray cluster of 2 CPUs."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", RAY_FIXED], check=True, capture_output=True,
        env=harness.SUBPROCESS_ENV, cwd=harness.ROOT,
    )  # fmt: skip
    return time.perf_counter() - start


def rows(out: str) -> list:
    with open(os.path.join(out, "scorecard.json"), encoding="utf-8") as handle:
        card = json.load(handle)
    # the timings differ from run to run; every other number is the same arithmetic
    timing = ("step_us", "step_p99_us")
    return [{k: v for k, v in r.items() if k not in timing} for r in card["rows"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--smoke", action="store_true", help="tiny runs: check the keys only")
    args = parser.parse_args()
    extra = ["--baselines", "pd"] if args.smoke else []
    track = (lambda name: "quick") if args.smoke else (lambda name: name)
    load_start = harness.load_average()
    with tempfile.TemporaryDirectory() as tmp:
        first = os.path.join(tmp, "quick")
        quick_s, _ = evaluate(first, "lyapunov", "--track", "quick", *extra)
        _, second = evaluate(first, "pd", "--track", "quick", *extra)
        paper_s, _ = evaluate(
            os.path.join(tmp, "paper"), "lyapunov", "--track", track("paper"), *extra
        )
        robust = ["lyapunov", "--track", track("robustness"), "--plants", "fe", "--workers", "2"]
        local_s, _ = evaluate(os.path.join(tmp, "local"), *robust, *extra)
        ray_s, _ = evaluate(os.path.join(tmp, "ray"), *robust, "--engine", "ray", *extra)
        equal = rows(os.path.join(tmp, "local")) == rows(os.path.join(tmp, "ray"))
        fixed = ray_fixed()
    result = {
        "evaluate": {
            "quick_s": quick_s,
            "paper_s": paper_s,
            "robustness_s": local_s,
            "robustness_ray_s": ray_s,
            "ray_vs_local": local_s / ray_s,
            "ray_rows_equal": int(equal),
            "ray_fixed_s": fixed,
            "ray_vs_local_steady": local_s / max(ray_s - fixed, 1e-9),
            "second": {
                "ran": second["ran"],
                "reused": second["reused"],
                "baselines_reused": second["baselines"]["reused"],
                "baselines_ran": second["baselines"]["ran"],
            },
            "load_average_start": load_start,
            "load_average_end": harness.load_average(),
            "machine": harness.machine(),
            "smoke": args.smoke,
        }
    }
    print(harness.to_json(result))


if __name__ == "__main__":
    main()
