"""mjsat's benchmarks, one module each behind a small harness
(benchmarks/harness.py), against their targets.

    python benchmarks/run.py [--quick] [--json] [--out FILE] [--only NAMES]

Prints a report, or with ``--json`` one JSON object: each module's keys
(bench_deepc: ``deepc_solve_us``, ``deepc_detail``, ``deepc_scaling``;
bench_plants: ``fe_step_us``, ``fe_step_us_default_blas``, ``fe_scaling``,
``mujoco_steps_per_s``, ``mujoco_scaling``; bench_batch: ``fe_batch``,
``mujoco_rollout``; bench_episodes: ``episode_s``, ``end_to_end_detail``,
``table_s``), and ``targets``, ``machine``, ``load_average_start`` /
``_end``, ``benchmark_s``, ``quick``.  ``--quick`` takes fewer samples and
smaller grids.  Every module times mjsat's public API only.
"""

from __future__ import annotations

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import argparse
import time

import bench_batch
import bench_deepc
import bench_episodes
import bench_plants
import harness  # (each bench module imports it first: it sets the BLAS threads)

MODULES = {
    "plants": bench_plants,
    "batch": bench_batch,
    "deepc": bench_deepc,
    "episodes": bench_episodes,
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


def run_all(quick: bool, only: list[str] | None = None) -> dict:
    result: dict = {
        "quick": quick,
        "machine": harness.machine(),
        "load_average_start": harness.load_average(),
    }
    t_all = time.perf_counter()
    for name, module in MODULES.items():
        if only is None or name in only:
            result.update(module.run(quick))
    result["load_average_end"] = harness.load_average()
    result["benchmark_s"] = time.perf_counter() - t_all
    result["targets"] = harness.check_targets(result, TARGETS)
    return result


def print_report(r: dict) -> None:
    m = r["machine"]
    print(
        f"mjsat benchmarks ({'quick' if r['quick'] else 'full'}), {m['date']}, "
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
    for module in MODULES.values():
        try:
            lines = module.report(r)
        except KeyError:  # not run (--only)
            continue
        print()
        print("\n".join(lines))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples, smaller grids")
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
    result = run_all(args.quick, only)
    text = harness.to_json(result)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json:
        print(text)
    else:
        print_report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
