"""``mjsat sweep``: the command line's entry into this package.

``mjsat sweep SPEC.toml --out DIR [--engine local|ray] [--workers N]
[--address ADDR] [--timeout S]`` runs a study; ``mjsat sweep summary DIR``, ``mjsat sweep
export DIR -o FILE.csv|FILE.parquet`` and ``mjsat sweep figures DIR [-o
OUTDIR]`` read one.  The first argument is a sub-command's name or else the
spec file.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mjsat.errors import ParameterError
from mjsat.params import Params
from mjsat.sweep import driver, export, figures, specfile, summary

READERS = ("summary", "export", "figures")
#: Options of a sweep run, with their defaults (unused by the readers).
RUN_OPTIONS = {"out": None, "engine": "local", "workers": None, "address": None, "timeout": None}


def command(args: argparse.Namespace, params: Params) -> dict[str, Any]:
    """Run ``mjsat sweep`` as parsed in ``args``; ``params`` holds the
    ``--param`` values (fields set on top of the spec file's [base])."""
    if args.target in READERS:
        return _read(args)
    if args.directory is not None:
        raise ParameterError(
            f"unexpected argument {args.directory!r}: run a sweep with "
            "'mjsat sweep SPEC.toml --out DIR'"
        )
    if args.output is not None:
        raise ParameterError(
            "-o is for 'sweep export' and 'sweep figures'; a sweep writes to --out DIR"
        )
    if args.out is None:
        raise ParameterError("--out DIR (the folder of the results store) is required")
    names = [text.partition("=")[0].strip() for text in args.param]
    overrides = {name: getattr(params, name) for name in names}
    timeout = None if args.timeout is None else specfile.check_timeout("--timeout", args.timeout)
    try:
        launch = driver.Launch(
            args.engine, args.workers, args.address, timeout, progress=not args.json, notify=_note
        )
        return driver.run_sweep(args.target, args.out, overrides, launch)
    except KeyboardInterrupt:
        print(
            "mjsat sweep: interrupted; every row stored so far is kept: run the same "
            "command again to resume",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def _note(text: str) -> None:
    print(f"mjsat sweep: note: {text}", file=sys.stderr, flush=True)


def _read(args: argparse.Namespace) -> dict[str, Any]:
    what = args.target
    if args.directory is None:
        raise ParameterError(f"'mjsat sweep {what}' needs the sweep's folder DIR")
    given = [f"--{k}" for k, default in RUN_OPTIONS.items() if getattr(args, k) != default]
    if args.param:
        given.append("--param")
    if given:
        raise ParameterError(f"{given[0]} is for running a sweep, not 'sweep {what}'")
    if what == "summary":
        if args.output is not None:
            raise ParameterError("-o is for 'sweep export' and 'sweep figures'")
        return summary.summary(args.directory)
    if what == "export":
        if args.output is None:
            raise ParameterError("'mjsat sweep export DIR' needs -o FILE.csv|FILE.parquet")
        return export.export(args.directory, args.output)
    return figures.make_figures(args.directory, args.output)


def show(result: dict[str, Any]) -> None:
    """Print the result of any ``mjsat sweep`` command for a reader."""
    if "controllers" in result:
        print(summary.format_summary(result))
    elif "files" in result:
        print("\n".join(f"wrote {f}" for f in result["files"]))
    elif "format" in result:
        print(f"wrote {result['rows']} rows to {result['path']}")
    else:
        print(
            f"sweep {result['sweep']}: {result['episodes']} episodes, ran "
            f"{result['ran']}, reused {result['reused']}, failed {result['failed']}; "
            f"store {result['store']}"
        )
