"""Summary of a sweep: win rate, settle rates, cost medians with intervals.

Runs are *paired* when they are the same episode for different controllers:
the same plant sample, and a spec equal in everything but the controller's
fields (``controller``, ``config``, ``data``, ``preset``) -- the same plant,
parameters, scenario, seed, reference, duration and impulse.  Within a
group every DeePC run is compared with every Lyapunov run (one of each in
a plain grid).  DeePC *wins* a pair when its cost is lower; a diverged run
counts as an infinite cost (so it never wins, and loses to any run that
finished), and a pair with an ``error`` row is left out.

Per controller: the settle rate (runs that end inside the settling band,
over the runs that finished or diverged) and the median cost of the runs
that finished, with a 95 % percentile bootstrap interval
(``scipy.stats.bootstrap``, seeded: the same store gives the same interval).
The win rate has an exact (Clopper-Pearson) 95 % interval.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy import stats

from mjsat.spec import canonical_json
from mjsat.sweep.store import Store

CHALLENGER, BASELINE = "deepc", "lyapunov"
#: Spec fields that belong to the controller, not to the episode.
CONTROLLER_FIELDS = ("controller", "config", "data", "preset")
CONFIDENCE = 0.95
RESAMPLES = 9999
BOOTSTRAP_SEED = 0


def summary(directory: str) -> dict[str, Any]:
    """The summary of the sweep stored in folder ``directory``: ``sweep``,
    ``store``, ``episodes`` (rows of the study stored), ``planned`` (the
    study's episodes), ``ignored`` (rows that are no episode of the study,
    left out), ``controllers`` (per controller: ``episodes``, ``ok``,
    ``diverged``, ``error``, ``settled``, ``settle_rate``, ``cost_median``,
    ``cost_ci``, ``cost_n``) and ``deepc_vs_lyapunov`` (``pairs``, ``wins``,
    ``win_rate``, ``win_rate_ci``)."""
    with Store(directory) as store:
        rows, meta, ignored = store.rows(), store.meta(), store.foreign()
    planned = meta.get("episodes", "")
    return {
        "sweep": meta.get("name"),
        "store": store.path,
        "episodes": len(rows),
        "planned": int(planned) if planned.isdigit() else None,
        "ignored": ignored,
        **summarize(rows),
    }


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """``controllers`` and ``deepc_vs_lyapunov`` of stored ``rows``."""
    by_controller: dict[str, list[dict[str, Any]]] = collections.defaultdict(list)
    for row in rows:
        by_controller[row["controller"]].append(row)
    return {
        "controllers": {
            name: controller_stats(group) for name, group in sorted(by_controller.items())
        },
        "deepc_vs_lyapunov": win_rate(rows, CHALLENGER, BASELINE),
    }


def controller_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts, settle rate and median cost of one controller's rows."""
    count = collections.Counter(r["status"] for r in rows)
    ran = [r for r in rows if r["status"] != "error"]
    settled = sum(r["status"] == "ok" and r["settling_time"] is not None for r in ran)
    costs = np.array([r["cost"] for r in rows if r["status"] == "ok" and r["cost"] is not None])
    median, interval = median_interval(costs)
    return {
        "episodes": len(rows),
        "ok": count["ok"],
        "diverged": count["diverged"],
        "error": count["error"],
        "settled": settled,
        "settle_rate": settled / len(ran) if ran else None,
        "cost_median": median,
        "cost_ci": interval,
        "cost_n": int(costs.size),
    }


def median_interval(values: np.ndarray) -> tuple[float | None, list[float] | None]:
    """(median, [lo, hi]) with the 95 % percentile bootstrap interval of the
    median; no interval for fewer than two values."""
    if values.size == 0:
        return None, None
    median = float(np.median(values))
    if values.size < 2:
        return median, None
    if np.ptp(values) == 0.0:
        return median, [median, median]
    result = stats.bootstrap(
        (values,),
        np.median,
        n_resamples=RESAMPLES,
        confidence_level=CONFIDENCE,
        method="percentile",
        batch=max(1, 10_000_000 // values.size),
        random_state=np.random.default_rng(BOOTSTRAP_SEED),
    )
    ci = result.confidence_interval
    return median, [float(ci.low), float(ci.high)]


def pair_key(row: dict[str, Any]) -> str:
    """What makes two runs the same episode: the plant sample and the spec
    without the controller's fields."""
    episode = {k: v for k, v in row["spec"].items() if k not in CONTROLLER_FIELDS}
    return canonical_json([row["sample"], episode])


def win_rate(rows: Iterable[dict[str, Any]], challenger: str, baseline: str) -> dict[str, Any]:
    """How often ``challenger`` costs less than ``baseline`` on paired runs."""
    groups: dict[str, dict[str, list[float]]] = collections.defaultdict(
        lambda: collections.defaultdict(list)
    )
    for row in rows:
        if row["status"] == "error" or row["controller"] not in (challenger, baseline):
            continue
        cost = row["cost"] if row["status"] == "ok" and row["cost"] is not None else math.inf
        groups[pair_key(row)][row["controller"]].append(cost)
    pairs = wins = 0
    for group in groups.values():
        for a in group[challenger]:
            for b in group[baseline]:
                pairs += 1
                wins += a < b
    out: dict[str, Any] = {
        "challenger": challenger,
        "baseline": baseline,
        "pairs": pairs,
        "wins": wins,
        "win_rate": None,
        "win_rate_ci": None,
    }
    if pairs:
        ci = stats.binomtest(wins, pairs).proportion_ci(CONFIDENCE, method="exact")
        out.update(win_rate=wins / pairs, win_rate_ci=[float(ci.low), float(ci.high)])
    return out


def format_summary(result: dict[str, Any]) -> str:
    """The summary as a few lines of text."""
    planned = result.get("planned")
    of = f" of {planned}" if planned is not None and planned != result["episodes"] else ""
    lines = [
        f"sweep {result['sweep']}: {result['episodes']}{of} episodes ({result['store']})",
        (
            f"{'controller':<10} {'runs':>5} {'ok':>5} {'div':>4} {'err':>4} "
            f"{'settle':>7} {'cost median':>12}  95% interval"
        ),
    ]
    for name, c in result["controllers"].items():
        rate = "-" if c["settle_rate"] is None else f"{100 * c['settle_rate']:.1f}%"
        med = "-" if c["cost_median"] is None else f"{c['cost_median']:.6g}"
        ci = "-" if c["cost_ci"] is None else f"[{c['cost_ci'][0]:.6g}, {c['cost_ci'][1]:.6g}]"
        lines.append(
            f"{name:<10} {c['episodes']:>5} {c['ok']:>5} {c['diverged']:>4} "
            f"{c['error']:>4} {rate:>7} {med:>12}  {ci}"
        )
    w = result["deepc_vs_lyapunov"]
    if w["pairs"]:
        lo, hi = w["win_rate_ci"]
        lines.append(
            f"{w['challenger']} vs {w['baseline']}: {w['wins']}/{w['pairs']} paired "
            f"wins ({100 * w['win_rate']:.1f}%, 95% interval "
            f"{100 * lo:.1f}-{100 * hi:.1f}%)"
        )
    else:
        lines.append(f"{w['challenger']} vs {w['baseline']}: no paired runs")
    if result.get("ignored"):
        lines.append(f"ignored {result['ignored']} row(s) that are no episode of the study")
    return "\n".join(lines)
