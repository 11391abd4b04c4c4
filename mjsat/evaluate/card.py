"""A scorecard: the scoring rule's rows for a controller and its baselines
on a set of tracks, written as JSON, Markdown, figures and one
self-contained HTML page.

``scorecard.json`` (schema :data:`SCHEMA`) holds ``rows``: one per (track,
plant, controller), with the track's name, version and hash, the
controller's label and role (``candidate`` or ``baseline``) and the fields
of :data:`mjsat.evaluate.scoring.FIELDS`; a baseline row also holds the
candidate's paired win rate against it (``win_rate_pct`` with its interval
``win_lo_pct``, ``win_hi_pct``, over ``pairs``).  ``gate`` says whether the
candidate passed the safety gate, and why not.

In ``scorecard.html`` every number of a table is a cell
``<td data-row="I" data-field="NAME">`` showing ``rows[I][NAME]`` to four
significant digits (``—`` for none): the browser test reads them back.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import warnings
from typing import Any

SCHEMA = "mjsat-scorecard/1"
#: The fields the Markdown and HTML tables show, with their headers.
SHOWN = (
    ("cost_median", "cost (median)"),
    ("cost_cvar95", "cost CVaR95"),
    ("settle_rate_pct", "settled %"),
    ("settling_time_median", "settling [s]"),
    ("overshoot_pct", "overshoot %"),
    ("peak_tip_deflection", "peak tip [m]"),
    ("tip_rms_tail", "tip RMS tail [m]"),
    ("torque_rms_tail", "torque RMS tail [N·m]"),
    ("modal_energy_1", "E₁ tail [J]"),
    ("modal_energy_2", "E₂ tail [J]"),
    ("modal_energy_3", "E₃ tail [J]"),
    ("step_us", "µs/step"),
    ("step_p99_us", "p99 µs"),
    ("data_samples", "data"),
    ("diverged", "diverged"),
    ("over_limit_steps", "over limit"),
    ("win_rate_pct", "candidate wins %"),
)


def number(value: Any) -> str:
    """``value`` as the tables show it: four significant digits (positional
    from 1e-3 to 1e6, else in exponent form), integers whole, ``—`` for
    none."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return "∞" if value > 0 else "−∞"
    if value == 0.0:
        return "0"
    exponent = math.floor(math.log10(abs(value)))
    if -3 <= exponent < 6:  # positional: 30000 rather than 3e+04, 0.03290 keeps its digits
        return f"{value:.{max(0, 3 - exponent)}f}"
    return f"{value:.3e}"


def write(card: dict[str, Any], out: str, figures: dict[str, bytes]) -> dict[str, str]:
    """Write ``card`` as ``scorecard.json``, ``scorecard.md``, the PNG
    ``figures`` (name -> bytes) and ``scorecard.html`` into folder ``out``;
    returns the paths written, by kind."""
    os.makedirs(out, exist_ok=True)
    paths = {
        "json": os.path.join(out, "scorecard.json"),
        "md": os.path.join(out, "scorecard.md"),
        "html": os.path.join(out, "scorecard.html"),
    }
    with open(paths["json"], "w", encoding="utf-8") as handle:
        json.dump(card, handle, indent=1, allow_nan=False)
        handle.write("\n")
    for name, data in figures.items():
        paths[name] = os.path.join(out, name)
        with open(paths[name], "wb") as handle:
            handle.write(data)
    with open(paths["md"], "w", encoding="utf-8") as handle:
        handle.write(markdown(card, list(figures)))
    with open(paths["html"], "w", encoding="utf-8") as handle:
        handle.write(page(card, figures))
    return paths


def groups(card: dict[str, Any]) -> list[tuple[str, str, list[int]]]:
    """(track label, plant, row indices) of each table, in the card's order."""
    order: dict[tuple[str, str], list[int]] = {}
    for i, row in enumerate(card["rows"]):
        order.setdefault((f"{row['track']}@{row['version']}", row["plant"]), []).append(i)
    return [(track, plant, rows) for (track, plant), rows in order.items()]


def gate_line(card: dict[str, Any]) -> str:
    """The verdict at the top of the card."""
    gate = card["gate"]
    if gate["passed"]:
        return f"Safety gate passed: {card['controller']} on every episode."
    return f"Safety gate FAILED: {card['controller']}: " + "; ".join(gate["reasons"]) + "."


def markdown(card: dict[str, Any], figure_names: list[str]) -> str:
    """The card as Markdown (GitHub tables)."""
    lines = [
        f"# Scorecard: {card['controller']}",
        "",
        f"**{gate_line(card)}**",
        "",
        f"mjsat {card['mjsat_version']}; tracks "
        + ", ".join(f"`{t['name']}@{t['version']}` ({t['hash']})" for t in card["tracks"])
        + f"; the scoring rule is {card['rule']}.",
        "",
    ]
    for track, plant, indices in groups(card):
        lines += [f"## {track} on {plant}", ""]
        lines.append("| controller | " + " | ".join(h for _, h in SHOWN) + " |")
        lines.append("|---" * (len(SHOWN) + 1) + "|")
        for i in indices:
            row = card["rows"][i]
            name = f"**{row['controller']}**" if row["role"] == "candidate" else row["controller"]
            lines.append(f"| {name} | " + " | ".join(number(row.get(f)) for f, _ in SHOWN) + " |")
        lines.append("")
    for name in figure_names:
        lines += [f"![{name}]({name})", ""]
    return "\n".join(lines)


def page(card: dict[str, Any], figures: dict[str, bytes]) -> str:
    """The card as one self-contained HTML page (figures inline)."""
    title = html.escape(f"mjsat scorecard: {card['controller']}")
    verdict = "passed" if card["gate"]["passed"] else "failed"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{title}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{title}</h1>",
        f'<p id="gate" class="{verdict}">{html.escape(gate_line(card))}</p>',
        "<p>mjsat "
        + html.escape(card["mjsat_version"])
        + "; tracks "
        + ", ".join(
            f"<code>{html.escape(t['name'])}@{t['version']}</code> ({html.escape(t['hash'])})"
            for t in card["tracks"]
        )
        + ".</p>",
    ]
    for track, plant, indices in groups(card):
        parts.append(f"<h2>{html.escape(track)} on {html.escape(plant)}</h2>")
        parts.append(_table(card, indices))
    for name, data in figures.items():
        encoded = base64.b64encode(data).decode("ascii")
        parts.append(
            f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{encoded}">'
            f"<figcaption>{html.escape(name)}</figcaption></figure>"
        )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _table(card: dict[str, Any], indices: list[int]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for _, h in SHOWN)
    body = []
    for i in indices:
        row = card["rows"][i]
        cls = ' class="candidate"' if row["role"] == "candidate" else ""
        cells = "".join(
            f'<td data-row="{i}" data-field="{f}">{html.escape(number(row.get(f)))}</td>'
            for f, _ in SHOWN
        )
        body.append(f"<tr{cls}><th>{html.escape(row['controller'])}</th>{cells}</tr>")
    return (
        '<table class="scorecard"><thead><tr><th>controller</th>'
        + head
        + "</tr></thead><tbody>"
        + "".join(body)
        + "</tbody></table>"
    )


_CSS = (
    "body{font-family:system-ui,sans-serif;margin:2em;color:#222}"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.85em}"
    "th,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:right}"
    "tbody th{text-align:left}tr.candidate{background:#eef5ff;font-weight:bold}"
    "#gate{font-size:1.2em;padding:0.5em;border-radius:4px}"
    "#gate.passed{background:#e6f4e6}#gate.failed{background:#fde8e8;color:#900}"
    "img{max-width:100%}"
)


def figures(card: dict[str, Any]) -> dict[str, bytes]:
    """PNG figures of the card (none without matplotlib, the ``plot``
    extra): the median cost and the residual modal energy of every
    controller, one panel per track and plant."""
    # An older matplotlib (3.8, the floor) calls pyparsing's deprecated names as it is
    # imported and as it draws: warnings about matplotlib's code, not mjsat's, that the
    # command would print.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            return {}
        return _draw(card, plt)


def _draw(card: dict[str, Any], plt: Any) -> dict[str, bytes]:
    """The figures of :func:`figures`, drawn with ``plt`` (matplotlib.pyplot)."""
    tables = groups(card)
    out = {}
    for name, fields, label in (
        ("cost.png", ("cost_median",), "median cost [-]"),
        (
            "modal_energy.png",
            ("modal_energy_1", "modal_energy_2", "modal_energy_3"),
            "residual modal energy [J]",
        ),
    ):
        fig, axes = plt.subplots(
            1, len(tables), figsize=(4.2 * len(tables), 3.6), squeeze=False, layout="constrained"
        )
        for ax, (track, plant, indices) in zip(axes[0], tables, strict=True):
            rows = [card["rows"][i] for i in indices]
            names = [r["controller"] for r in rows]
            width = 0.8 / len(fields)
            for j, field in enumerate(fields):
                values = [r.get(field) or 0.0 for r in rows]
                ax.bar([k + j * width for k in range(len(rows))], values, width, label=field)
            ax.set_xticks([k + 0.4 - width / 2 for k in range(len(rows))], names, rotation=45)
            ax.set_yscale("log")
            ax.set_title(f"{track} on {plant}", fontsize=9)
            ax.set_ylabel(label)
            if len(fields) > 1:
                ax.legend(["mode 1", "mode 2", "mode 3"], fontsize=7)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=90)
        plt.close(fig)
        out[name] = buffer.getvalue()
    return out
