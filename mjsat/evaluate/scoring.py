"""The scoring rule: stored episode rows in, one scorecard row per
(track, plant, controller) out.  Written once here; docs/guides/scoring.md
explains it.

1. **Safety gate.**  A controller passes when none of its episodes diverged
   or failed (``diverged``, ``error``) and it never asked for more torque than
   the actuator limit it was told (``over_limit_steps``, counted before the
   actuator clips: :func:`mjsat.experiment.over_limit_steps`).
2. **Performance.**  The paper's cost (median, and the CVaR at 95 %: the
   mean of the worst 5 % of the episodes' costs), the settle rate and the
   median settling time, the median overshoot.
3. **Vibration.**  The largest tip deflection, the residual tip deflection
   and torque RMS over the last 30 s, and the residual energy of each of
   the first three flexible modes (:func:`mjsat.metrics.modal_energy_tail`):
   medians over the episodes (the peak is the largest).
4. **Compute.**  The controller's time per control step, median and 99th
   percentile [µs] (medians over the episodes), and the data samples it
   used.
5. **Robustness.**  Against each baseline, on the same episodes: the paired
   win rate (a win is a lower score; a diverged episode scores +∞) with its
   exact Clopper–Pearson 95 % interval.

What a win means depends on the track's ``score``: the cost on
``tracking`` tracks, the residual modal energy (summed over the modes) on
``vibration`` tracks.  Costs of diverged episodes are left out of the
medians and the CVaR: the gate reports them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from mjsat.metrics import MODAL_MODES

#: The fraction of worst episodes the CVaR averages.
CVAR_TAIL = 0.05
#: The fields of a scorecard row, in the order the tables show them.
FIELDS = (
    "episodes",
    "diverged",
    "error",
    "over_limit_steps",
    "cost_median",
    "cost_cvar95",
    "settle_rate_pct",
    "settling_time_median",
    "overshoot_pct",
    "peak_tip_deflection",
    "tip_rms_tail",
    "torque_rms_tail",
    *(f"modal_energy_{i}" for i in range(1, MODAL_MODES + 1)),
    "step_us",
    "step_p99_us",
    "data_samples",
)
#: Units of the fields, for the tables' headers.
UNITS = {
    "cost_median": "-",
    "cost_cvar95": "-",
    "settling_time_median": "s",
    "peak_tip_deflection": "m",
    "tip_rms_tail": "m",
    "torque_rms_tail": "N·m",
    "step_us": "µs",
    "step_p99_us": "µs",
    **{f"modal_energy_{i}": "J" for i in range(1, MODAL_MODES + 1)},
}


def score_rows(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The scorecard fields (:data:`FIELDS`) of one controller's stored rows
    on one track and plant."""
    ok = [r for r in rows if r["status"] == "ok"]
    metric = lambda name: [r["metrics"].get(name) for r in ok]  # noqa: E731 - a local lookup
    diag = lambda name: [r["diagnostics"].get(name) for r in ok]  # noqa: E731
    costs = _finite(metric("cost"))
    settled = [t for t in metric("settling_time") if t is not None]
    modal = np.array([m for m in metric("modal_energy_tail") if m], dtype=float)
    out: dict[str, Any] = {
        "episodes": len(rows),
        "diverged": sum(r["status"] == "diverged" for r in rows),
        "error": sum(r["status"] == "error" for r in rows),
        "over_limit_steps": int(sum(v or 0 for v in diag("over_limit_steps"))),
        "cost_median": _median(costs),
        "cost_cvar95": cvar(costs),
        "settle_rate_pct": 100.0 * len(settled) / len(rows) if rows else None,
        "settling_time_median": _median(settled),
        "overshoot_pct": _scaled(_median(_finite(metric("overshoot"))), 100.0),
        "peak_tip_deflection": _max(_finite(metric("max_tip_deflection"))),
        "tip_rms_tail": _median(_finite(metric("tip_rms_tail"))),
        "torque_rms_tail": _median(_finite(metric("torque_rms_tail"))),
        "step_us": _median(_finite(diag("controller_step_us"))),
        "step_p99_us": _median(_finite(diag("controller_step_p99_us"))),
        "data_samples": _max(_finite(diag("data_samples"))),
    }
    for i in range(MODAL_MODES):
        column = modal[:, i].tolist() if modal.size else []
        out[f"modal_energy_{i + 1}"] = _median(column)
    if out["data_samples"] is not None:
        out["data_samples"] = int(out["data_samples"])
    return out


def cvar(costs: list[float], tail: float = CVAR_TAIL) -> float | None:
    """Conditional value at risk of ``costs``: the mean of the worst
    ⌈``tail`` · n⌉ of them (the largest; at least one)."""
    if not costs:
        return None
    count = max(1, math.ceil(tail * len(costs) - 1e-9))
    return float(np.mean(sorted(costs)[-count:]))


def gate(row: dict[str, Any]) -> list[str]:
    """Why a scorecard row fails the safety gate (empty: it passes)."""
    reasons = []
    if row["diverged"]:
        reasons.append(f"{row['diverged']} of {row['episodes']} episodes diverged")
    if row["error"]:
        reasons.append(f"{row['error']} of {row['episodes']} episodes failed with an error")
    if row["over_limit_steps"]:
        reasons.append(
            f"asked beyond the actuator limit at {row['over_limit_steps']} control steps"
        )
    return reasons


def episode_score(row: dict[str, Any], score: str) -> float:
    """What a paired comparison compares for one stored row: its cost
    (``tracking``) or its summed residual modal energy [J] (``vibration``);
    +∞ for a diverged episode."""
    if row["status"] != "ok":
        return math.inf
    if score == "vibration":
        energies = row["metrics"].get("modal_energy_tail") or []
        return float(sum(energies)) if energies else math.inf
    value = row["metrics"].get("cost")
    return math.inf if value is None else float(value)


def paired_wins(
    candidate: list[dict[str, Any]], baseline: list[dict[str, Any]], score: str
) -> dict[str, Any]:
    """The candidate's paired win rate against one baseline on the same
    episodes (:func:`mjsat.sweep.summary.win_rate`: its exact
    Clopper–Pearson interval), by :func:`episode_score`."""
    from mjsat.sweep.summary import win_rate  # here: scipy.stats takes a second to import

    rows = [_as_scored(r, "candidate", score) for r in candidate]
    rows += [_as_scored(r, "baseline", score) for r in baseline]
    return win_rate(rows, "candidate", "baseline")


def _as_scored(row: dict[str, Any], label: str, score: str) -> dict[str, Any]:
    value = episode_score(row, score)
    return {
        "controller": label,
        "status": "ok" if math.isfinite(value) else "diverged",
        "cost": value if math.isfinite(value) else None,
        "sample": row["sample"],
        "spec": row["spec"],
    }


def _finite(values: Iterable[Any]) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _max(values: list[float]) -> float | None:
    return float(max(values)) if values else None


def _scaled(value: float | None, factor: float) -> float | None:
    return None if value is None else value * factor
