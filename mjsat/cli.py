"""The ``mjsat`` command.

Every command takes ``--param NAME=VALUE`` (repeatable) and ``--json``.  Bad
input exits with status 2 and one line on stderr naming the value; a run that
fails at run time (a diverging simulation or closed loop, a solver that cannot
recover) exits with status 1 and one line saying when and why.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from typing import Any

from mjsat import __version__
from mjsat.errors import MjsatError, ParameterError, SimulationError
from mjsat.params import Params
from mjsat.spec import (
    DATA_SOURCES,
    DEFAULT_PRESET,
    PAPER_SCENARIOS,
    PRESETS,
    SCENARIOS,
    RunSpec,
    make_spec,
)

# Each command imports what it needs inside its function: rerun (1.1 s to
# import here), dm_control (1.3 s) and mujoco (0.3 s) load only for the
# commands that use them, so `mjsat modes` or a bad flag answers at once.


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def _add_preset(parser: argparse.ArgumentParser, default: str | None = DEFAULT_PRESET) -> None:
    parser.add_argument(
        "--preset",
        choices=PRESETS,
        default=default,
        help="controller settings: as_written (the paper read literally) "
        "or reproduce (documented departures, docs/REPRODUCTION.md); "
        f"default {DEFAULT_PRESET}",
    )


def _add_run_parser(sub, common: argparse.ArgumentParser) -> None:
    """``mjsat run``: flags for every RunSpec field a user sets by hand."""
    p = sub.add_parser("run", parents=[common], help="one closed-loop run")
    p.add_argument(
        "--spec",
        metavar="F.json",
        action="append",
        default=[],
        help="a run spec file (mjsat run --json's 'spec'); flags given "
        "override its fields; repeatable, later files override earlier",
    )
    p.add_argument("--plant", help="fe or mujoco (default fe)")
    p.add_argument(
        "--controller",
        help="none, pd, lyapunov, deepc, lqg, mpc, spc, a name registered under the "
        "entry-point group mjsat.controllers, or package.module:factory (default none)",
    )
    p.add_argument("--scenario", help="nominal, uncertainty, noise or saturation (default nominal)")
    p.add_argument("--reference", type=_finite, help="tip-angle reference [rad] (default 0.1)")
    p.add_argument("--duration", type=_finite, help="run length [s] (default 150)")
    p.add_argument(
        "--impulse",
        type=_finite,
        help="hub torque [N·m] during the first control period (default 0)",
    )
    p.add_argument("--seed", type=int, help="seed of the run's randomness (default 0)")
    p.add_argument(
        "--torque-limit",
        type=_finite,
        metavar="U",
        help="actuator limit ±U [N·m], U > 0 (default: the scenario's; "
        "saturation 0.5, else unlimited)",
    )
    _add_preset(p, default=None)
    p.add_argument(
        "--data-from",
        choices=DATA_SOURCES,
        help="DeePC's data: collected on the plant it controls (own, the "
        "default) or on the nominal plant",
    )
    p.add_argument("--save", metavar="F.npz", help="save the trajectory")
    p.add_argument("--rerun", metavar="F.rrd", help="write a rerun recording")


def _add_table_parser(sub, common: argparse.ArgumentParser) -> None:
    """``mjsat table``: the plants and scenarios of Table I."""
    p = sub.add_parser("table", parents=[common], help="the paper's Table I on each plant")
    p.add_argument("--plants", default="fe,mujoco", help="comma-separated plants")
    p.add_argument(
        "--scenarios",
        default=",".join(PAPER_SCENARIOS),
        help=f"comma-separated scenarios of {','.join(SCENARIOS)} "
        f"(default {','.join(PAPER_SCENARIOS)})",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the table's randomness")
    p.add_argument(
        "--controllers",
        default="lyapunov,deepc",
        help="comma-separated controllers (built-in or plug-in; default lyapunov,deepc)",
    )
    _add_preset(p)
    p.add_argument("--rerun", metavar="F.rrd", help="write a rerun recording")


def _add_sweep_parser(sub, common: argparse.ArgumentParser) -> None:
    """``mjsat sweep SPEC.toml --out DIR`` and ``mjsat sweep summary|export|figures DIR``."""
    p = sub.add_parser(
        "sweep",
        parents=[common],
        help="a study of many episodes",
        usage="mjsat sweep SPEC.toml --out DIR [--engine local|ray] "
        "[--workers N] [--address ADDR] [--json]\n"
        "       mjsat sweep summary|export|figures DIR [-o PATH] "
        "[--json]",
    )
    p.add_argument(
        "target",
        metavar="SPEC.toml|summary|export|figures",
        help="a sweep spec file to run, or what to read from a sweep's folder",
    )
    p.add_argument(
        "directory", nargs="?", metavar="DIR", help="the sweep's folder (summary, export, figures)"
    )
    p.add_argument("--out", metavar="DIR", help="folder of the results store (created)")
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local process pool (default) or Ray tasks",
    )
    p.add_argument("--workers", type=_positive_int, help="worker processes (default: CPUs)")
    p.add_argument("--address", metavar="ADDR", help="join this Ray cluster (--engine ray)")
    p.add_argument(
        "-o",
        "--output",
        metavar="PATH",
        help="export: FILE.csv or FILE.parquet; figures: folder (default DIR)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    common = _Parser(add_help=False)
    common.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter (repeatable), e.g. --param J=800",
    )
    common.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout and nothing else"
    )
    parser = _Parser(
        prog="mjsat",
        description="Flexible-spacecraft benchmark: "
        "FE and MuJoCo plants, Lyapunov and DeePC control.",
    )
    parser.add_argument("--version", action="version", version=f"mjsat {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("modes", parents=[common], help="natural frequencies")
    p.add_argument("--plant", choices=("analytic", "fe", "mujoco"), default="analytic")
    p.add_argument(
        "--count", type=_positive_int, default=4, help="number of flexible modes (default 4)"
    )

    _add_run_parser(sub, common)

    p = sub.add_parser(
        "score", parents=[common], help="metrics of a trajectory saved by 'mjsat run --save'"
    )
    p.add_argument("trajectory", metavar="F.npz", help="a saved trajectory")
    p.add_argument("--rerun", metavar="F.rrd", help="write a rerun recording of it")

    p = sub.add_parser("validate", parents=[common], help="FE vs MuJoCo vs analytic")
    p.add_argument("--rerun", metavar="F.rrd", help="write a rerun recording")

    _add_table_parser(sub, common)

    p = sub.add_parser("mjcf", parents=[common], help="write the generated MJCF")
    p.add_argument("-o", "--output", metavar="PATH", help="output file (default: assets/)")

    p = sub.add_parser("figures", parents=[common], help="PNG figures of the paper's kind")
    p.add_argument("directory", metavar="DIR", help="folder for the PNG files")

    p = sub.add_parser(
        "linearize",
        parents=[common],
        help="the plant's discrete linear model (A, B, C, D) at control_dt",
    )
    p.add_argument("--plant", default="fe", help="fe or mujoco")

    _add_sweep_parser(sub, common)
    return parser


def check_writable(path: str, what: str) -> str:
    """``path`` if a file can be written there, else a ParameterError naming it.

    Checked before a run starts, so a long run never ends in a failed write.
    """
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise ParameterError(f"{what} path {path!r} is a directory")
    if not os.path.isdir(folder):
        raise ParameterError(f"{what} path {path!r}: folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise ParameterError(f"{what} path {path!r} is not writable")
    return path


class Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty()
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        percent = int(100 * done / max(total, 1))
        if percent != self._last:
            self._last = percent
            bar = "#" * (percent // 4)
            sys.stderr.write(f"\r{self.label} [{bar:<25}] {percent:3d}%")
            if done >= total:
                sys.stderr.write("\n")
            sys.stderr.flush()


def _cmd_modes(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    if args.plant == "analytic":
        from mjsat.modal import frequencies

        omega = frequencies(params, args.count)
    elif args.plant == "fe":
        from mjsat.plants.fe import FEModel

        omega = FEModel.build(params).frequencies(args.count)
    else:
        from mjsat.plants.mujoco import frequencies

        omega = frequencies(params, args.count)
    return {"plant": args.plant, "omega": [float(w) for w in omega]}


def _print_modes(result: dict[str, Any]) -> None:
    print(f"flexible natural frequencies, plant {result['plant']} (rad/s):")
    for i, w in enumerate(result["omega"], 1):
        print(f"  mode {i}: {w:.6g}   (period {2 * math.pi / w:.4g} s)")


def run_spec(args: argparse.Namespace) -> RunSpec:
    """The RunSpec of ``mjsat run``: the ``--spec`` files in order, then the
    flags given (a new --controller or --preset starts from that preset's
    config), then ``--param`` on the spec's parameters."""
    spec = RunSpec()
    for path in args.spec:
        spec = RunSpec.from_json(_read_text(path, "--spec"))
    flags = {
        name: getattr(args, name)
        for name in (
            "plant",
            "controller",
            "scenario",
            "reference",
            "duration",
            "impulse",
            "seed",
            "preset",
            "torque_limit",
        )
        if getattr(args, name) is not None
    }
    if args.data_from is not None:
        flags["data.source"] = args.data_from
    if args.param:
        flags["params"] = Params.from_strings(args.param, base=spec.params)
    return make_spec(spec, **flags)


def _read_text(path: str, what: str) -> str:
    """The text of ``path``, or a ParameterError naming it."""
    try:
        with open(path, encoding="utf-8") as handle:
            return handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{what} {path!r} cannot be read: {exc}") from None


def _cmd_run(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import experiment

    spec = run_spec(args)
    if args.save:
        check_writable(args.save, "--save")
    if args.rerun:
        check_writable(args.rerun, "--rerun")
    result = experiment.run(spec, progress=Progress(f"{spec.plant}/{spec.controller}"))
    if args.save:
        result.trajectory.save(args.save)
    if args.rerun:
        from mjsat import record

        record.record_run(result.trajectory, args.rerun)
    out = {
        "plant": spec.plant,
        "controller": spec.controller,
        "scenario": spec.scenario,
        "preset": spec.preset,
        **result.metrics,
    }
    if "solver_failures" in result.diagnostics:
        out["solver_failures"] = result.diagnostics["solver_failures"]
    for name in ("controller_step_us", "controller_step_p99_us", "data_samples"):
        out[name] = result.diagnostics[name]
    return {**out, "key": spec.key, "spec": spec.to_dict()}


def _cmd_score(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import metrics
    from mjsat.trajectory import Trajectory

    if args.rerun:
        check_writable(args.rerun, "--rerun")
    traj = Trajectory.load(args.trajectory)
    if args.rerun:
        from mjsat import record

        record.record_run(traj, args.rerun)
    settings = traj.settings
    return {
        key: settings.get(key) for key in ("plant", "controller", "scenario")
    } | metrics.summary(traj)


def _print_mapping(result: dict[str, Any]) -> None:
    """One ``key  value`` line per scalar field (tables such as the spec
    are left to --json)."""
    width = max(len(k) for k in result)
    for key, value in result.items():
        if isinstance(value, dict):
            continue
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {text}")


def _cmd_validate(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import validate

    if args.rerun:
        check_writable(args.rerun, "--rerun")
    return validate.validate(params, rerun=args.rerun)


def _print_validate(result: dict[str, Any]) -> None:
    from mjsat import validate

    print(validate.format_report(result))


def _cmd_table(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import table

    plants = [p.strip() for p in args.plants.split(",") if p.strip()]
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    if args.rerun:
        check_writable(args.rerun, "--rerun")
    base = make_spec(params=params, seed=args.seed, preset=args.preset)
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    return table.table(
        plants,
        base,
        scenarios,
        rerun=args.rerun,
        progress=Progress("table"),
        controllers=controllers,
    )


def _print_table(result: dict[str, Any]) -> None:
    from mjsat import table

    print(table.format_table(result))


def _cmd_mjcf(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import mjcf

    if args.output:
        check_writable(args.output, "-o")
    return {"path": mjcf.write_mjcf(params, args.output)}


def _cmd_figures(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import figures

    if not os.path.isdir(args.directory):
        raise ParameterError(f"figures folder {args.directory!r} does not exist")
    check_writable(os.path.join(args.directory, "x.png"), "figures")
    return {"files": figures.make_figures(args.directory, params=params)}


def _cmd_linearize(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import linearize, modal

    model = linearize.linearize(args.plant, params)
    omega = model.frequencies()[:4]
    return model.to_dict() | {
        "substeps": model.substeps,
        "unit_eigenvalues": model.unit_eigenvalues(),
        "omega": omega.tolist(),
        "omega_analytic": modal.frequencies(params, omega.size).tolist(),
    }


def _print_linearize(result: dict[str, Any]) -> None:
    states, outputs = result["states"], result["outputs"]
    print(
        f"linear model of the {result['plant']} plant: x[k+1] = A x[k] + B tau[k], "
        f"y[k] = C x[k] + D tau[k]"
    )
    print(f"  states   {len(states)} ({states[0]} ... {states[-1]})")
    print("  input    hub torque tau [N·m], held over each period")
    print(f"  outputs  {len(outputs)} ({', '.join(outputs)})")
    steps = result["substeps"]
    print(f"  dt       {result['dt']:g} s ({steps} integrator step{'s' * (steps > 1)} a period)")
    print(f"  rigid rotation: {result['unit_eigenvalues']} eigenvalues at 1")
    print("  flexible modes from the eigenvalues of one integrator step h, |log(lambda)|/h:")
    print("  mode  omega [rad/s]  analytic [rad/s]  difference")
    for i, (w, a) in enumerate(zip(result["omega"], result["omega_analytic"], strict=True), 1):
        print(f"  {i:4d}  {w:13.6f}  {a:16.6f}  {100 * (w / a - 1):+9.3f} %")


def _cmd_sweep(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat.sweep import command

    return command.command(args, params)


def _print_sweep(result: dict[str, Any]) -> None:
    from mjsat.sweep import command

    command.show(result)


COMMANDS = {
    "modes": (_cmd_modes, _print_modes),
    "run": (_cmd_run, _print_mapping),
    "score": (_cmd_score, _print_mapping),
    "validate": (_cmd_validate, _print_validate),
    "table": (_cmd_table, _print_table),
    "mjcf": (_cmd_mjcf, lambda r: print(f"wrote {r['path']}")),
    "figures": (_cmd_figures, lambda r: print("\n".join(f"wrote {f}" for f in r["files"]))),
    "linearize": (_cmd_linearize, _print_linearize),
    "sweep": (_cmd_sweep, _print_sweep),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    # mjsat's matrices are small (at most 80 × 3961); on a loaded machine extra
    # OpenBLAS threads only contend (an FE DeePC run took 2.1–2.6 s instead of
    # 0.8 s, benchmarks/README.md).  numpy is not imported yet; set to override.
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    args = build_parser().parse_args(argv)
    command, show = COMMANDS[args.command]
    try:
        params = Params.from_strings(args.param)
        result = command(args, params)
    except MjsatError as exc:
        message = " ".join(str(exc).split())
        print(f"mjsat {args.command}: error: {message}", file=sys.stderr)
        return 1 if isinstance(exc, SimulationError) else 2
    try:
        if args.json:
            json.dump(result, sys.stdout, allow_nan=False)
            sys.stdout.write("\n")
        else:
            show(result)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: the reader has gone
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
