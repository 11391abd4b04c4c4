"""The ``mjsat`` command.

Every command takes ``--param NAME=VALUE`` (repeatable) and ``--json``.  Bad
input exits with status 2 and one line on stderr naming the value; a run that
fails at run time (a diverging simulation or closed loop, a solver that cannot
recover) exits with status 1 and one line saying when and why.
"""

from __future__ import annotations

import argparse
import atexit
import json
import math
import os
import re
import signal
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from typing import Any

from mjsat import __version__, plugins
from mjsat.errors import MAX_ECHO, MjsatError, ParameterError, SimulationError, shown
from mjsat.params import Params
from mjsat.spec import (
    DATA_SOURCES,
    DEFAULT_PRESET,
    PAPER_SCENARIOS,
    PLANTS,
    PRESETS,
    SCENARIOS,
    RunSpec,
    layer_specs,
    make_spec,
    read_spec_file,
)
from mjsat.threads import ONE_THREAD_ENV

#: Exit status of a command stopped by Ctrl-C (128 + SIGINT, as a shell reports it).
INTERRUPTED = 130
#: How long after a Ctrl-C the process may take to stop on its own before it is ended [s]:
#: a KeyboardInterrupt cannot arrive while numpy or MuJoCo is inside one long C call, and
#: the orderly stop can wait on threads still running (a table's runs).
INTERRUPT_DEADLINE = 0.8
#: Longest error message printed [characters] (beside the cut of each echoed value).
MAX_MESSAGE = 1000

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


def one_of(names: Sequence[str]) -> str:
    """``"a, b or c"``: a list of choices for a help text, from the list in the code."""
    return " or ".join(filter(None, (", ".join(names[:-1]), names[-1])))


def _add_preset(parser: argparse.ArgumentParser, default: str | None = DEFAULT_PRESET) -> None:
    parser.add_argument(
        "--preset",
        choices=PRESETS,
        default=default,
        help=f"controller settings, {one_of(PRESETS)}: as_written is the paper read "
        "literally, reproduce makes documented departures (docs/REPRODUCTION.md); "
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
        help="a run spec file (mjsat run --json's 'spec', whole or in part); "
        "repeatable: each file overrides the fields it names (in config, data and "
        "params too), a new controller or preset starts from that preset's config; "
        "flags given override the files",
    )
    p.add_argument("--plant", help=f"{one_of(PLANTS)} (default fe)")
    p.add_argument(
        "--controller",
        help=f"{', '.join(plugins.BUILTIN)}, a name registered under the entry-point group "
        "mjsat.controllers, or package.module:factory (default none)",
    )
    p.add_argument("--scenario", help=f"{one_of(SCENARIOS)} (default nominal)")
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
    p.add_argument(
        "--save", metavar="F.npz", help="save the trajectory to exactly this path (mjsat score)"
    )
    p.add_argument("--rerun", metavar="F.rrd", help="write a rerun recording")


def _add_table_parser(sub, common: argparse.ArgumentParser) -> None:
    """``mjsat table``: the plants and scenarios of Table I."""
    p = sub.add_parser("table", parents=[common], help="the paper's Table I on each plant")
    p.add_argument(
        "--plants",
        default=",".join(PLANTS),
        help=f"comma-separated plants of {','.join(PLANTS)} (default {','.join(PLANTS)})",
    )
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
        "[--workers N] [--address ADDR] [--timeout S] [--json]\n"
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
    _add_engine_flags(p)
    p.add_argument(
        "--timeout",
        type=float,
        metavar="S",
        help="seconds one episode may run (default: [sweep] timeout of the file, else 600)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="PATH",
        help="export: FILE.csv or FILE.parquet; figures: folder (default DIR)",
    )


def _add_engine_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="local process pool (default) or Ray tasks",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        help="worker processes (default and most: the CPUs, and the episodes to run)",
    )
    p.add_argument("--address", metavar="ADDR", help="join this Ray cluster (--engine ray)")


def _add_evaluate_parsers(sub, common: argparse.ArgumentParser) -> None:
    """``mjsat evaluate`` and ``mjsat leaderboard``."""
    from mjsat.evaluate.tracks import TRACKS
    from mjsat.plugins import BUILTIN as BASELINES  # what evaluate runs beside a controller

    def track_flags(p: argparse.ArgumentParser, default: str) -> None:
        p.add_argument(
            "--track",
            action="append",
            metavar="T",
            help=f"a track, repeatable or comma-separated: {one_of(TRACKS)} (default {default})",
        )
        p.add_argument(
            "--plants",
            default=",".join(PLANTS),
            metavar="LIST",
            help=f"plants to run, of each track's (default {','.join(PLANTS)})",
        )
        p.add_argument("--out", metavar="DIR", help="results folder (created; required)")
        _add_engine_flags(p)

    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="a controller and the baselines on the benchmark's tracks: a scorecard",
    )
    p.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="a controller name, package.module:factory, or a JSON file of its spec fields "
        "(controller, config, data, preset)",
    )
    track_flags(p, "quick")
    p.add_argument(
        "--baselines",
        default=",".join(BASELINES),
        metavar="LIST",
        help=f"controllers beside it (default {','.join(BASELINES)}; '' for none)",
    )
    p.add_argument("--label", help="the controller's name in the scorecard")

    p = sub.add_parser(
        "leaderboard",
        parents=[common],
        help="every built-in controller on every track, ranked (docs/leaderboard.md)",
    )
    track_flags(p, "all")
    p.add_argument("--write", metavar="FILE.md", help="write the page here")
    p.add_argument(
        "--extra",
        action="append",
        default=[],
        metavar="FILE.json",
        help="a controller file to rank beside the built-ins (repeatable)",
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
    p.add_argument("--plant", choices=("analytic", *PLANTS), default="analytic")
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
    p.add_argument("--plant", default="fe", help=f"{one_of(PLANTS)} (default fe)")

    _add_sweep_parser(sub, common)
    _add_evaluate_parsers(sub, common)
    return parser


def check_writable(path: str, what: str) -> str:
    """``path`` if a file can be written there, else a ParameterError naming it.

    Checked before a run starts, so a long run never ends in a failed write.
    """
    if not path:
        raise ParameterError(f"{what} path is empty")
    if "\0" in path:
        raise ParameterError(f"{what} path {shown(path)} contains a NUL character")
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
    from mjsat import budget

    budget.check_modes(args.plant, args.count, params)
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
    """The RunSpec of ``mjsat run``: the default spec, each ``--spec`` file
    layered on it in order (:func:`mjsat.spec.layer_specs`), then the flags
    given (a new --controller or --preset starts from that preset's config),
    then ``--param`` on the spec's parameters."""
    spec = layer_specs([read_spec_file(path, "--spec") for path in args.spec])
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


def _cmd_run(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import budget, experiment

    spec = run_spec(args)
    budget.check_budget(spec)
    if args.save is not None:
        check_writable(args.save, "--save")
    if args.rerun is not None:
        check_writable(args.rerun, "--rerun")
    result = experiment.run(spec, progress=Progress(f"{spec.plant}/{spec.controller}"))
    if args.save is not None:
        result.trajectory.save(args.save)
    if args.rerun is not None:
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
    for name in (
        "controller_step_us",
        "controller_step_p99_us",
        "data_samples",
        "over_limit_steps",
    ):
        out[name] = result.diagnostics[name]
    return {**out, "key": spec.key, "spec": spec.to_dict()}


def _cmd_score(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import metrics
    from mjsat.trajectory import Trajectory

    if args.rerun is not None:
        check_writable(args.rerun, "--rerun")
    traj = Trajectory.load(args.trajectory)
    if args.rerun is not None:
        from mjsat import record

        record.record_run(traj, args.rerun)
    settings = traj.settings
    labels = {key: settings.get(key) for key in ("plant", "controller", "scenario")}
    # What produced the run, as written in the file: shown only when it is a plain name.
    labels = {k: v if isinstance(v, str) and len(v) <= 100 else None for k, v in labels.items()}
    return labels | metrics.summary(traj)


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
    from mjsat import budget, validate

    if args.rerun is not None:
        check_writable(args.rerun, "--rerun")
    budget.check_params(params, duration=validate.SLEW_DURATION)
    return validate.validate(params, rerun=args.rerun)


def _print_validate(result: dict[str, Any]) -> None:
    from mjsat import validate

    print(validate.format_report(result))


def _cmd_table(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import budget, table

    plants = [p.strip() for p in args.plants.split(",") if p.strip()]
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    if args.rerun is not None:
        check_writable(args.rerun, "--rerun")
    base = make_spec(params=params, seed=args.seed, preset=args.preset)
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for plant in plants:
        for scenario in scenarios:
            if plant in PLANTS and scenario in SCENARIOS:  # else table names the bad one
                for controller in controllers:
                    budget.check_budget(
                        make_spec(base, plant=plant, scenario=scenario, controller=controller)
                    )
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
    from mjsat import budget, mjcf

    if args.output is not None:
        check_writable(args.output, "-o")
    budget.check_params(params, ("mujoco",))
    return {"path": mjcf.write_mjcf(params, args.output)}


def _cmd_figures(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import budget, figures

    if os.path.exists(args.directory) and not os.path.isdir(args.directory):
        raise ParameterError(f"figures folder {shown(args.directory)} is a file, not a folder")
    if not os.path.isdir(args.directory):
        raise ParameterError(f"figures folder {shown(args.directory)} does not exist")
    check_writable(os.path.join(args.directory, "x.png"), "figures")
    budget.check_params(params, duration=150.0, controller="deepc")
    return {"files": figures.make_figures(args.directory, params=params)}


def _cmd_linearize(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat import budget, linearize, modal

    if args.plant in PLANTS:  # else linearize names the bad one
        budget.check_linearize(args.plant, params)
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


def _cmd_evaluate(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat.evaluate import cli as evaluate_cli

    return evaluate_cli.evaluate(args)


def _cmd_leaderboard(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    from mjsat.evaluate import cli as evaluate_cli

    return evaluate_cli.leaderboard(args)


def _print_evaluate(result: dict[str, Any]) -> None:
    from mjsat.evaluate import cli as evaluate_cli

    evaluate_cli.show(result)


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
    "evaluate": (_cmd_evaluate, _print_evaluate),
    "leaderboard": (_cmd_leaderboard, _print_evaluate),
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    ``argv`` None is the real command line (``sys.argv``): then Ctrl-C is also
    watched for while a long C call holds the interpreter (:func:`_watch_interrupts`).
    """
    if argv is None:
        _watch_interrupts()
    try:
        return _main(argv)
    except KeyboardInterrupt:
        _interrupt["reported"] = True
        _write_stderr("mjsat: interrupted\n")
        if argv is None:
            # CPython remembers a KeyboardInterrupt that crossed some C code (an import of
            # numpy's) and then ends the process by SIGINT whatever main returns: end here.
            _exit(INTERRUPTED)
        return INTERRUPTED


def _main(argv: Sequence[str] | None) -> int:
    """:func:`main` inside its Ctrl-C handling."""
    # mjsat's matrices are small (at most 80 × 3961); on a loaded machine extra
    # OpenBLAS threads only contend (an FE DeePC run took 2.1–2.6 s instead of
    # 0.8 s, benchmarks/README.md).  numpy is not imported yet; set to override.
    for name, value in ONE_THREAD_ENV.items():
        os.environ.setdefault(name, value)
    _tolerate_encoding(sys.stdout)
    args = build_parser().parse_args(argv)
    command, show = COMMANDS[args.command]
    prefix = f"mjsat {args.command}"
    # Warnings are gathered, not printed as they come (numpy's take two lines, and a
    # diverging loop emits a dozen): an error stands alone; a success shows the first.
    with warnings.catch_warnings(record=True) as caught:
        try:
            params = Params.from_strings(args.param)
            result = command(args, params)
        except MjsatError as exc:
            _interrupted_meanwhile(exc)
            _write_stderr(f"{prefix}: error: {_cut(str(exc))}\n")
            return 1 if isinstance(exc, SimulationError) else 2
        except OSError as exc:  # a failed read or write the checks before could not foresee
            _interrupted_meanwhile(exc)
            _write_stderr(f"{prefix}: error: {_cut(str(exc))}\n")
            return 1
        except MemoryError as exc:
            _interrupted_meanwhile(exc)
            _write_stderr(f"{prefix}: error: out of memory (mjsat.budget sets the limits)\n")
            return 1
        except Exception as exc:
            _interrupted_meanwhile(exc)
            if os.environ.get("MJSAT_DEBUG"):
                raise
            _write_stderr(
                f"{prefix}: internal error: {type(exc).__name__}: {_cut(str(exc))} "
                "(a bug in mjsat: MJSAT_DEBUG=1 shows the traceback)\n"
            )
            return 1
    if caught:
        first = caught[0]
        more = f" (and {len(caught) - 1} more warnings)" if len(caught) > 1 else ""
        _write_stderr(
            f"{prefix}: warning: {first.category.__name__}: {_cut(str(first.message))}{more}\n"
        )
    return _write_result(prefix, result, args.json, show)


def _write_result(prefix: str, result: dict[str, Any], as_json: bool, show) -> int:
    """Print ``result`` (as JSON or by ``show``): 0, or 1 when stdout cannot take it."""
    try:
        if sys.stdout is None:  # started with stdout closed
            raise OSError("stdout is closed")
        if as_json:
            json.dump(result, sys.stdout, allow_nan=False)
            sys.stdout.write("\n")
        else:
            show(result)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: the reader has gone
        _silence_stdout()
    except (OSError, ValueError) as exc:  # ValueError: stdout was closed
        _silence_stdout()
        _write_stderr(f"{prefix}: error: cannot write the output: {_cut(str(exc))}\n")
        return 1
    return 0


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so that the interpreter's last flush at exit
    cannot fail again (and print what it could not write)."""
    try:
        if sys.stdout is None or sys.stdout.fileno() == 1:  # not a stream a caller passed in
            os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    except (OSError, ValueError):
        pass


def _tolerate_encoding(stream: Any) -> None:
    """Let ``stream`` replace what its encoding cannot show ("N·m" under
    PYTHONIOENCODING=ascii) instead of failing."""
    encoding = getattr(stream, "encoding", None)
    if not encoding or not hasattr(stream, "reconfigure"):
        return
    try:
        "N·m² ω θ".encode(encoding)
    except (UnicodeEncodeError, LookupError):
        stream.reconfigure(errors="replace")


def _write_stderr(text: str) -> None:
    """``text`` on stderr, whatever its encoding and state."""
    try:
        sys.stderr.write(text)
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError, UnicodeError):
        pass


def _cut(message: str) -> str:
    """One line, each word of it at most MAX_ECHO characters, the whole at most
    MAX_MESSAGE: a message that echoes a 100 MB value stays readable."""
    text = " ".join(message.split())
    text = re.sub(
        rf"\S{{{MAX_ECHO + 1},}}",
        lambda m: f"{m.group()[:MAX_ECHO]}...({len(m.group())} chars)",
        text,
    )
    return text if len(text) <= MAX_MESSAGE else f"{text[:MAX_MESSAGE]}..."


_interrupt = {"watching": False, "reported": False, "received": False}


def _interrupted_meanwhile(exc: BaseException) -> None:
    """Raise KeyboardInterrupt if a Ctrl-C came before ``exc``: the error is then its
    consequence (a KeyboardInterrupt that crossed C code, e.g. an extension module's import
    under way, can come back as a SystemError or an ImportError) and the command was
    interrupted, exit 130, not failed."""
    if _interrupt["received"]:
        raise KeyboardInterrupt from exc


def _watch_interrupts() -> None:
    """Make one Ctrl-C stop the program within a second, as exit 130 with one line.

    SIGINT raises KeyboardInterrupt, so that what is under way can close in order, and
    :func:`main` reports it.  A thread watches the signal's wakeup file descriptor too (a
    signal's Python handler runs only between bytecodes, never inside one long C call of
    numpy or MuJoCo, and the orderly path can wait on threads): INTERRUPT_DEADLINE after
    the Ctrl-C, or at a second one, the process ends whatever it is doing.
    """
    if _interrupt["watching"] or threading.current_thread() is not threading.main_thread():
        return
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    try:
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    except ValueError:  # not the main thread of the main interpreter
        os.close(read_fd)
        os.close(write_fd)
        return
    _interrupt["watching"] = True
    handled = [0]

    def handler(signum: int, frame: Any) -> None:
        _interrupt["received"] = True
        handled[0] += 1
        if handled[0] > 1:
            _end_now()
        raise KeyboardInterrupt

    def watch() -> None:
        while True:
            try:
                data = os.read(read_fd, 64)
            except OSError:
                return
            if not data:
                return
            if signal.SIGINT in data:
                time.sleep(INTERRUPT_DEADLINE)
                _end_now()

    signal.signal(signal.SIGINT, handler)
    threading.Thread(target=watch, name="mjsat-interrupt", daemon=True).start()


def _exit(status: int) -> None:
    """Exit with ``status`` now, after the exit handlers and a flush of stdout."""
    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)
    try:
        if run_exit_handlers is not None:
            run_exit_handlers()
        if sys.stdout is not None:
            sys.stdout.flush()
    except Exception:  # exiting anyway: a failing handler must not turn into a traceback
        pass
    finally:
        os._exit(status)


def _end_now() -> None:
    """End the process at once: exit 130, one line on stderr (unless main wrote it)."""
    try:
        if not _interrupt["reported"]:
            os.write(2, b"mjsat: interrupted\n")
    finally:
        os._exit(INTERRUPTED)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
