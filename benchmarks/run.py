"""mjsat's benchmarks, one module each behind a small harness
(benchmarks/harness.py), against their targets.

    python benchmarks/run.py [--quick | --smoke] [--json] [--out FILE] [--only NAMES]

Prints a report, or with ``--json`` one JSON object: each module's keys
(its ``KEYS``, described in its docstring: bench_plants, bench_batch,
bench_deepc, bench_episodes, bench_controllers), and ``targets`` (per target its measured
``value``, ``limit`` and whether it is met, ``pass``), ``machine`` (its
``date``, CPU and versions: ``mujoco``, ``cvxpy`` (null without the
``bench`` extra) and more), ``load_average_start``, ``load_average_end``,
``benchmark_s`` (the run's wall time), ``quick`` and ``smoke`` (the run
size).  ``--quick`` takes fewer samples and smaller grids; ``--smoke`` tiny
ones (seconds per module: it checks that every benchmark runs and gives
every key, benchmarks/smoke.py; its figures are not benchmarks).  Every
module times mjsat's public API only.
"""

from __future__ import annotations

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import harness  # first: it sets the BLAS threads before numpy loads

# isort: split
import argparse
import time

import bench_batch
import bench_controllers
import bench_deepc
import bench_episodes
import bench_plants

KEYS = (
    "targets.*.value",
    "targets.*.limit",
    "targets.*.pass",
    "machine.date",
    "machine.mujoco",
    "machine.cvxpy",
    "load_average_start",
    "load_average_end",
    "benchmark_s",
    "quick",
    "smoke",
)
#: How benchmarks/smoke.py runs this script: the JSON to a file ({out}), so
#: that the printed report is exercised too.
SMOKE_ARGS = ("--smoke", "--out", "{out}")
#: Keys that may be null, with the module whose absence allows it.
OPTIONAL = {
    "machine.cvxpy": "cvxpy",
    "targets.cvxpy_over_auto.value": "cvxpy",
    "targets.cvxpy_over_auto.pass": "cvxpy",
}

MODULES = {
    "plants": bench_plants,
    "batch": bench_batch,
    "deepc": bench_deepc,
    "episodes": bench_episodes,
    "controllers": bench_controllers,
}

T = harness.Target
TARGETS = [
    T(
        "deepc_auto_us",
        ("deepc_solve_us", "auto"),
        20.0,
        what="DeePC step, default solver, bounds inactive (median)",
    ),
    T(
        "deepc_auto_active_us",
        ("deepc_solve_us", "auto_active"),
        150.0,
        what="DeePC step, saturation scenario, bounds active (median)",
    ),
    T(
        "cvxpy_over_auto",
        lambda r: harness.ratio(r, ("deepc_solve_us", "cvxpy"), ("deepc_solve_us", "auto")),
        30.0,
        "min",
        what="cvxpy / auto",
    ),
    T(
        "full_over_reduced",
        lambda r: harness.ratio(r, ("deepc_solve_us", "full"), ("deepc_solve_us", "reduced")),
        20.0,
        "min",
        what="full / reduced, both by OSQP",
    ),
    T("fe_step_us", ("fe_step_us",), 10.0, what="FE plant step"),
    T(
        "mujoco_steps_per_s",
        ("mujoco_steps_per_s",),
        100_000.0,
        "min",
        what="MuJoCo 20 links, physics steps/s",
    ),
    T(
        "fe_deepc_episode_s",
        ("episode_s", "fe_deepc"),
        0.15,
        what="FE DeePC 150 s episode with its data, in process",
    ),
    T(
        "fe_deepc_cli_s",
        ("end_to_end_detail", "fe_deepc", "s"),
        1.0,
        what="mjsat run --plant fe --controller deepc",
    ),
    T(
        "mujoco_deepc_cli_s",
        ("end_to_end_detail", "mujoco_deepc", "s"),
        4.0,
        what="mjsat run --plant mujoco --controller deepc",
    ),
    T(
        "mujoco_over_floor",
        ("episode_s", "mujoco_over_floor"),
        1.5,
        what="MuJoCo DeePC episode / its physics floor",
    ),
    T("table_s", ("table_s",), 10.0, what="mjsat table (12 cells, both plants)"),
]
TARGETS += bench_controllers.TARGETS


def run_all(size: str, only: list[str] | None = None) -> dict:
    """Every module (or those in ``only``) at run size ``size``, the
    machine, the load and the targets."""
    result: dict = {
        "quick": size == "quick",
        "smoke": size == "smoke",
        "machine": harness.machine(),
        "load_average_start": harness.load_average(),
    }
    t_all = time.perf_counter()
    for name, module in MODULES.items():
        if only is None or name in only:
            result.update(module.run(size))
    result["load_average_end"] = harness.load_average()
    result["benchmark_s"] = time.perf_counter() - t_all
    result["targets"] = harness.check_targets(result, TARGETS)
    return result


def size_of(r: dict) -> str:
    """The run size of result ``r``."""
    return "smoke" if r["smoke"] else "quick" if r["quick"] else "full"


def print_report(r: dict, only: list[str] | None = None) -> None:
    """The human-readable report of result ``r`` (modules ``only``, default
    all)."""
    m = r["machine"]
    print(
        f"mjsat benchmarks ({size_of(r)}), {m['date']}, "
        f"{m['nproc']} × {m['cpu']}, load {r['load_average_start']:.2f} → "
        f"{r['load_average_end']:.2f}, {r['benchmark_s']:.0f} s"
    )
    print(
        f"  python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, mujoco "
        f"{m['mujoco']}, osqp {m['osqp']}, cvxpy {m['cvxpy']}"
    )
    print("\nTargets")
    for name, e in r["targets"].items():
        mark = {True: "pass", False: "MISS", None: "n/a"}[e["pass"]]
        sign = "<=" if e["kind"] == "max" else ">="
        print(
            f"  {name:<22} {harness.fmt(e['value']):>10}   {sign} "
            f"{harness.fmt(e['limit']):>8}   {mark}   {e['what']}"
        )
    for name, module in MODULES.items():
        if only is None or name in only:
            print()
            print("\n".join(module.report(r)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sizes = parser.add_mutually_exclusive_group()
    sizes.add_argument("--quick", action="store_true", help="fewer samples, smaller grids")
    sizes.add_argument(
        "--smoke",
        action="store_true",
        help="tiny sizes, seconds per module, the same keys (checks that it runs)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", metavar="FILE", help="also write the JSON object to FILE")
    parser.add_argument(
        "--only",
        metavar="NAMES",
        help=f"comma-separated modules of {','.join(MODULES)} (default all)",
    )
    args = parser.parse_args(argv)
    only = None if args.only is None else [n.strip() for n in args.only.split(",")]
    for name in only or ():
        if name not in MODULES:
            parser.error(f"unknown module {name!r}; valid choices: {', '.join(MODULES)}")
    result = run_all("smoke" if args.smoke else "quick" if args.quick else "full", only)
    text = harness.to_json(result)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json:
        print(text)
    else:
        print_report(result, only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
