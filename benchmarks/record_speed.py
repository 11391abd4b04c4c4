"""Time logging a 150 s run (3000 control steps, 21 beam points) to rerun.

Usage: ``python benchmarks/record_speed.py [--repeats N] [--smoke]``; prints
one JSON object.  The run is simulated once on the FE plant (5 N·m impulse,
no control); only :func:`mjsat.record.record_run` is timed, writing to a
temporary ``.rrd`` file, including the flush to disk.  Keys: ``benchmark``,
``steps`` (control steps), ``beam_points``, ``repeats``, ``min_s``,
``median_s``, ``max_s``, ``median_cpu_s`` (CPU time of this process, rerun's
threads included), ``file_bytes``, ``target_s`` (0.2 s), ``pass``
(median below it), ``smoke``.  The exit status is 0 whether or not the
target is met (a benchmark reports, it does not gate).
"""

from __future__ import annotations

import os
import sys
import tempfile

import harness  # first: one BLAS thread, this checkout's mjsat

from mjsat import experiment, record
from mjsat.spec import make_spec

TARGET_S = 0.2
KEYS = (
    "benchmark", "steps", "beam_points", "repeats", "min_s", "median_s", "max_s",
    "median_cpu_s", "file_bytes", "target_s", "pass", "smoke",
)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = harness.SizedParser(description=__doc__.splitlines()[0])
    parser.add_size("--repeats", 5, 1, "timed repetitions")
    args = parser.parse_args(argv)
    spec = make_spec(plant="fe", controller="none", duration=150.0, impulse=5.0)
    traj = experiment.run(spec).trajectory
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "run.rrd")
        record.record_run(traj, path)  # warm-up: imports, first-call setup
        timing = harness.timed(lambda: record.record_run(traj, path), args.repeats)
        size = os.path.getsize(path)
    result = {
        "benchmark": "record_run",
        "steps": len(traj),
        "beam_points": int(traj.beam_points.shape[1]),
        "repeats": args.repeats,
        **harness.spread(timing),
        "file_bytes": size,
        **harness.verdict(timing["s"], TARGET_S, args.smoke),
    }
    print(harness.to_json(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
