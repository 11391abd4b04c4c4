"""Figures of a sweep (PNG, matplotlib: the ``plot`` extra).

``sweep_cost_cdf.png``: the empirical CDF of the cost of the runs that
finished, one curve per controller.  ``sweep_settle_<NAME>.png``, one per
swept field (but the controller and the seed): the settle rate of each
controller against that field -- per value for a grid of at most
``MAX_LEVELS`` values, else in ``BINS`` bins of equal counts.
"""

from __future__ import annotations

import itertools
import json
import os
import re
from typing import Any

import numpy as np

from mjsat.errors import ParameterError
from mjsat.figures import _figure, _matplotlib, save
from mjsat.sweep.export import check_target, spec_value, write_whole
from mjsat.sweep.store import Store

MAX_LEVELS = 12
BINS = 8
#: Line styles of the controllers (the curves often coincide).
STYLES = ("o-", "s--", "^:", "d-.")
#: Swept fields that get no settle-rate figure.
NOT_PLOTTED = ("controller", "seed")


def make_figures(directory: str, out: str | None = None) -> dict[str, Any]:
    """Write the figures of the sweep in ``directory`` to folder ``out``
    (default: ``directory``); returns ``files``."""
    _matplotlib()
    out = out or directory
    if not os.path.isdir(out):
        what = "is a file, not a folder" if os.path.exists(out) else "does not exist"
        raise ParameterError(f"figures folder {out!r} {what}")
    check_target(os.path.join(out, "sweep_cost_cdf.png"), "figure")
    with Store(directory) as store:
        rows, meta = store.rows(), store.meta()
    swept = [n for n in json.loads(meta.get("swept", "[]")) if n not in NOT_PLOTTED]
    files = [_write(cost_cdf(rows), os.path.join(out, "sweep_cost_cdf.png"))]
    for name in swept:
        slug = re.sub(r"[^A-Za-z0-9_]+", "_", name)
        files.append(_write(settle_rate(rows, name), os.path.join(out, f"sweep_settle_{slug}.png")))
    return {"files": files}


def _write(fig, path: str) -> str:
    """``fig`` as a PNG at ``path``, written whole or not at all."""

    def write(tmp: str) -> None:
        save(fig, tmp)

    return write_whole(path, write)


def _legend(ax) -> None:
    """The legend, or a note where nothing was drawn (matplotlib warns of
    an empty legend)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no finished runs", ha="center", va="center", transform=ax.transAxes)


def _controllers(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({r["controller"] for r in rows})


def cost_cdf(rows: list[dict[str, Any]]):
    """The cost CDF per controller (runs with status ok)."""
    fig = _figure(6.0, 4.0)
    ax = fig.add_subplot()
    for name in _controllers(rows):
        costs = np.sort(
            [
                r["cost"]
                for r in rows
                if r["controller"] == name and r["status"] == "ok" and r["cost"] is not None
            ]
        )
        if costs.size:
            ax.step(
                costs,
                np.arange(1, costs.size + 1) / costs.size,
                where="post",
                label=f"{name} ({costs.size} runs)",
            )
    ax.set_xlabel("cost [-]")
    ax.set_ylabel("fraction of runs with a lower cost")
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    _legend(ax)
    return fig


def settle_rate(rows: list[dict[str, Any]], name: str):
    """Settle rate per controller against swept field ``name``."""
    fig = _figure(6.0, 4.0)
    ax = fig.add_subplot()
    ran = [r for r in rows if r["status"] != "error"]
    values = [spec_value(r["spec"], name) for r in ran]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    levels = sorted(set(values), key=str) if not numeric else sorted(set(values))
    for controller, style in zip(_controllers(ran), itertools.cycle(STYLES)):
        mine = [
            (v, r["status"] == "ok" and r["settling_time"] is not None)
            for v, r in zip(values, ran, strict=True)
            if r["controller"] == controller
        ]
        if not numeric or len(levels) <= MAX_LEVELS:
            x, rate = _by_level(mine, levels)
        else:
            x, rate = _by_bin(mine)
        if numeric:
            ax.plot(x, rate, style, label=controller)
        else:
            ax.plot([str(v) for v in x], rate, style, label=controller)
    ax.set_xlabel(name)
    ax.set_ylabel("settle rate [-]")
    ax.set_title(f"Settle rate against {name} ({len(ran)} runs)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    _legend(ax)
    return fig


def _by_level(pairs: list[tuple[Any, bool]], levels: list[Any]) -> tuple[list, list]:
    x, rate = [], []
    for level in levels:
        hits = [s for v, s in pairs if v == level]
        if hits:
            x.append(level)
            rate.append(sum(hits) / len(hits))
    return x, rate


def _by_bin(pairs: list[tuple[float, bool]]) -> tuple[list, list]:
    """Rates in BINS bins of (nearly) equal counts, at each bin's mean value."""
    pairs = sorted(pairs)
    x, rate = [], []
    for chunk in np.array_split(np.arange(len(pairs)), min(BINS, len(pairs))):
        if chunk.size:
            x.append(float(np.mean([pairs[i][0] for i in chunk])))
            rate.append(float(np.mean([pairs[i][1] for i in chunk])))
    return x, rate
