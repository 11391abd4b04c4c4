"""The command line's entry into this package: ``mjsat evaluate`` and
``mjsat leaderboard`` as parsed by :mod:`mjsat.cli`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mjsat.errors import ParameterError
from mjsat.evaluate import command, tracks
from mjsat.evaluate.leaderboard import leaderboard as make_leaderboard
from mjsat.sweep.driver import Launch, check_engine


def _common(args: argparse.Namespace, default_tracks: tuple[str, ...]) -> dict[str, Any]:
    """The flags ``evaluate`` and ``leaderboard`` share, checked."""
    if args.param:
        raise ParameterError("--param does not apply: a track's episodes are frozen")
    if args.out is None:
        raise ParameterError("--out DIR (the results folder) is required")
    check_engine(args.engine, args.address)
    names = [n.strip() for flag in (args.track or []) for n in flag.split(",") if n.strip()]
    plants = [p.strip() for p in args.plants.split(",") if p.strip()]
    if not plants:
        raise ParameterError(f"--plants {args.plants!r} names no plant")
    return {
        "track_names": names or list(default_tracks),
        "plants": plants,
        "out": args.out,
        "launch": Launch(
            args.engine, args.workers, args.address, progress=not args.json, notify=_note
        ),
    }


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """``mjsat evaluate``."""
    options = _common(args, ("quick",))
    baselines = [b.strip() for b in args.baselines.split(",") if b.strip()]
    return _interruptible(
        lambda: command.evaluate(args.controller, baselines=baselines, label=args.label, **options)
    )


def leaderboard(args: argparse.Namespace) -> dict[str, Any]:
    """``mjsat leaderboard``."""
    options = _common(args, tracks.TRACKS)
    result = _interruptible(lambda: make_leaderboard(extra=args.extra, **options))
    if args.write:
        with open(args.write, "w", encoding="utf-8") as handle:
            handle.write(result["markdown"])
        result["written"] = args.write
    del result["markdown"]
    return result


def _interruptible(run):
    try:
        return run()
    except KeyboardInterrupt:
        print(
            "mjsat: interrupted; every episode stored so far is kept: run the same command "
            "again to resume",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def show(result: dict[str, Any]) -> None:
    """The result as a few lines of text."""
    base = result["baselines"]
    print(
        f"{result['controller']} on {', '.join(result['tracks'])} ({', '.join(result['plants'])}): "
        f"{result['episodes']} episodes, {result['ran']} ran, {result['reused']} reused, "
        f"{result['failed']} failed (baselines: {base['ran']} ran, {base['reused']} reused)"
    )
    gate = result["gate"]
    if result["controller"] != "baselines":
        print(
            "safety gate: "
            + ("passed" if gate["passed"] else "FAILED: " + "; ".join(gate["reasons"]))
        )
    for path in result["scorecard"].values():
        print(f"wrote {path}")
    if result.get("written"):
        print(f"wrote {result['written']}")


def _note(text: str) -> None:
    print(f"mjsat: note: {text}", file=sys.stderr, flush=True)
