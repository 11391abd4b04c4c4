"""``mjsat leaderboard``: every built-in controller (and any controller
file given) on every track, ranked, as one Markdown page.

``docs/leaderboard.md`` is this command's output::

    mjsat leaderboard --out out/leaderboard --write docs/leaderboard.md \\
        --extra examples/rl/ppo_controller.json

Each (track, plant) is one table, ranked by the track's score (the median
cost on ``tracking`` tracks, the median residual modal energy on
``vibration`` tracks; see :mod:`mjsat.evaluate.scoring`); a controller that
fails the safety gate there is ranked after those that pass.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from mjsat.evaluate import card as cards
from mjsat.evaluate import command, scoring, tracks
from mjsat.metrics import MODAL_MODES
from mjsat.spec import PLANTS
from mjsat.sweep.driver import Launch

#: The columns of a leaderboard table: (header, row field or None for a
#: computed one).  The two timing columns differ from run to run: a test
#: that recomputes a table compares the others.
COLUMNS = (
    ("rank", None),
    ("controller", "controller"),
    ("gate", None),
    ("score", None),
    ("cost (median)", "cost_median"),
    ("cost CVaR95", "cost_cvar95"),
    ("settled %", "settle_rate_pct"),
    ("peak tip [m]", "peak_tip_deflection"),
    ("tip RMS tail [m]", "tip_rms_tail"),
    ("modal energy tail [J]", None),
    ("data", "data_samples"),
    ("µs/step", "step_us"),
    ("p99 µs", "step_p99_us"),
)
TIMING_COLUMNS = ("µs/step", "p99 µs")


def leaderboard(
    track_names: Sequence[str] = tracks.TRACKS,
    plants: Sequence[str] = PLANTS,
    out: str = "out/leaderboard",
    extra: Sequence[str] = (),
    launch: Launch | None = None,
) -> dict[str, Any]:
    """Run the baselines and the controller files ``extra`` on the tracks
    into ``out``, as ``launch`` says (:class:`mjsat.sweep.driver.Launch`);
    returns the evaluation's counts (:func:`command.evaluate`) with
    ``markdown`` (the page) and ``rows`` (the scorecard rows)."""
    result = command.evaluate(None, track_names, plants, out, extra=extra, launch=launch)
    card = _read_card(result["scorecard"]["json"])
    command_line = " ".join(
        ["mjsat leaderboard"]
        + ([f"--track {','.join(track_names)}"] if tuple(track_names) != tracks.TRACKS else [])
        + ([f"--plants {','.join(plants)}"] if tuple(plants) != PLANTS else [])
        + ["--out DIR --write docs/leaderboard.md"]
        + [f"--extra {path}" for path in extra]
    )
    return {**result, "markdown": markdown(card, command_line), "rows": card["rows"]}


def _read_card(path: str) -> dict[str, Any]:
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def markdown(card: dict[str, Any], command_line: str = "mjsat leaderboard") -> str:
    """The leaderboard page of a baselines-only scorecard, made by
    ``command_line``."""
    scores = {t["name"]: t["score"] for t in card["tracks"]}
    lines = [
        "# Leaderboard",
        "",
        "Every built-in controller on every track, with its default settings, and the",
        "controller files given with `--extra`. Ranked by the track's score: the median cost",
        "on tracking tracks, the median residual modal energy (summed over the first three",
        "flexible modes) on the vibration track. A controller that fails the safety gate (a",
        "diverged or failed episode, or a torque asked beyond the actuator limit) is ranked",
        "last. The scoring rule: [Scoring](guides/scoring.md). This page is the output of",
        "",
        "<!-- no-run: every track, about 8 minutes on 2 cores -->",
        "```sh",
        command_line,
        "```",
        "",
        f"mjsat {card['mjsat_version']}; tracks: "
        + ", ".join(f"`{t['name']}@{t['version']}` ({t['hash']})" for t in card["tracks"])
        + ".",
        "",
    ]
    for track, plant, indices in cards.groups(card):
        name = track.split("@")[0]
        rows = [card["rows"][i] for i in indices]
        lines += [f"## {track} on {plant}", ""]
        lines += table(rows, scores[name])
        lines.append("")
    return "\n".join(lines)


def table(rows: list[dict[str, Any]], score: str) -> list[str]:
    """The ranked Markdown table of one track's rows on one plant."""
    # Ranked by the score as shown (four digits), then by name: two controllers within
    # rounding of each other (lqg and mpc without active bounds are the same law) keep
    # one order on every CPU, whose BLAS kernels move the last bits.
    ranked = sorted(
        rows, key=lambda r: (bool(scoring.gate(r)), _shown(_score(r, score)), r["controller"])
    )
    lines = [
        "| " + " | ".join(h for h, _ in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for rank, row in enumerate(ranked, 1):
        cells = []
        for header, field in COLUMNS:
            if header == "rank":
                cells.append(str(rank))
            elif header == "gate":
                cells.append("fail" if scoring.gate(row) else "pass")
            elif header == "score":
                cells.append(cards.number(_finite_or_none(_score(row, score))))
            elif header.startswith("modal energy"):
                cells.append(cards.number(_modal_total(row)))
            else:
                value = row.get(field) if field else None
                cells.append(f"`{value}`" if header == "controller" else cards.number(value))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def parse_table(text: str, heading: str) -> list[dict[str, str]]:
    """The rows of the table under ``## heading`` in a leaderboard page, as
    {header: cell} (for the test that recomputes one)."""
    lines = text.splitlines()
    start = lines.index(f"## {heading}")
    rows: list[str] = []
    for line in lines[start + 1 :]:
        if line.startswith("|"):
            rows.append(line)
        elif rows:
            break
    headers = [c.strip() for c in rows[0].strip("|").split("|")]
    return [
        dict(zip(headers, (c.strip() for c in row.strip("|").split("|")), strict=True))
        for row in rows[2:]
    ]


def _score(row: dict[str, Any], score: str) -> float:
    value = _modal_total(row) if score == "vibration" else row.get("cost_median")
    return math.inf if value is None else float(value)


def _shown(value: float) -> float:
    """``value`` rounded as the table shows it (∞ stays ∞)."""
    return float(cards.number(value)) if math.isfinite(value) else math.inf


def _modal_total(row: dict[str, Any]) -> float | None:
    values = [row.get(f"modal_energy_{i}") for i in range(1, MODAL_MODES + 1)]
    return None if any(v is None for v in values) else float(sum(values))  # type: ignore[arg-type]


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None
