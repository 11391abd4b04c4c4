"""The paper's Table I on each plant: {lyapunov, deepc} × {nominal,
uncertainty, noise}, with the paper's figures beside ours.

The paper's figures (Table I; it gives no settling time for the noise case)
are in :data:`PAPER`.  Every cell is a RunSpec (:func:`table_specs`) run by
:func:`mjsat.experiment.run`; DeePC's data are collected once per process
for identical data specs (mjsat.datapolicy).
"""

from __future__ import annotations

import concurrent.futures
import os
import threading
from collections.abc import Callable, Sequence

from mjsat import experiment, mjcf
from mjsat.errors import ParameterError, SimulationError, check_choice
from mjsat.spec import PAPER_SCENARIOS, PLANTS, SCENARIOS, RunSpec, make_spec

TABLE_CONTROLLERS = ("lyapunov", "deepc")
#: Cells run at once at most (threads; :func:`table`).
WORKERS = 2

#: The paper's Table I: (cost, settling time [s] or None).
PAPER = {
    ("lyapunov", "nominal"): (2741.0, 58.6),
    ("lyapunov", "uncertainty"): (3870.0, 90.6),
    ("lyapunov", "noise"): (2801.0, None),
    ("deepc", "nominal"): (2287.0, 62.8),
    ("deepc", "uncertainty"): (2623.0, 64.3),
    ("deepc", "noise"): (2290.0, None),
}


def table_specs(
    plants: Sequence[str],
    base: RunSpec | None = None,
    scenarios: Sequence[str] = PAPER_SCENARIOS,
    configs: dict[str, dict] | None = None,
    controllers: Sequence[str] = TABLE_CONTROLLERS,
) -> list[RunSpec]:
    """The RunSpecs of the table's cells: plant × controller × scenario.

    Args:
        plants: Plants to run, e.g. ``["fe", "mujoco"]``.
        base: Everything else (parameters, seed, preset, duration, reference,
            DeePC's data spec); default the paper's.
        scenarios: The scenarios' rows (default the paper's three; the
            paper has no figures for ``saturation``).
        configs: Per-controller config overrides, e.g.
            ``{"deepc": {"rank": 60}}``.
        controllers: The controllers' columns (default the paper's two; any
            built-in or plug-in name, :mod:`mjsat.plugins`).
    """
    plants, scenarios = list(plants), list(scenarios)
    for label, names, valid in (("plant", plants, PLANTS), ("scenario", scenarios, SCENARIOS)):
        if not names:
            raise ParameterError(f"no {label}s given; valid choices: {', '.join(valid)}")
        for name in names:
            check_choice(label, name, valid)
        if len(set(names)) != len(names):
            raise ParameterError(f"{label}s {','.join(names)!r} name a {label} twice")
    base = base or RunSpec()
    configs = configs or {}
    return [
        make_spec(
            base,
            plant=p,
            controller=c,
            scenario=s,
            **({"config": configs[c]} if c in configs else {}),
        )
        for p in plants
        for c in _controllers(controllers)
        for s in scenarios
    ]


def _controllers(names: Sequence[str]) -> list[str]:
    """``names`` as a list, refusing none or a repeated one."""
    names = list(names)
    if not names:
        raise ParameterError("no controllers given")
    if len(set(names)) != len(names):
        raise ParameterError(f"controllers {','.join(names)!r} name a controller twice")
    return names


def table(
    plants: Sequence[str],
    base: RunSpec | None = None,
    scenarios: Sequence[str] = PAPER_SCENARIOS,
    configs: dict[str, dict] | None = None,
    rerun: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    workers: int | None = None,
    controllers: Sequence[str] = TABLE_CONTROLLERS,
) -> dict:
    """Run every cell of Table I on each plant in ``plants``.

    Args:
        base, scenarios, configs, controllers: The cells (:func:`table_specs`).
        rerun: If a path, all runs are written there (mjsat.record).
        progress: Called as ``progress(done, total)`` in control steps.
        workers: Cells run at once, on threads (default: one per core, at
            most :data:`WORKERS`).  MuJoCo's ``mj_step`` releases the GIL and
            MuJoCo's physics is most of a table, so two cells nearly halve
            its time on two free cores; every cell is the same run as alone.

    Returns:
        {"rows": [{plant, controller, scenario, cost, settling_time,
        paper_cost, paper_settling_time, cost_ratio, hub_settling_time,
        overshoot, max_torque, max_tip_deflection, solver_failures, key}],
        "seed", "preset", "duration", "reference", "params"}.
    """
    specs = table_specs(plants, base, scenarios, configs, controllers)
    base = specs[0]
    counter = None if progress is None else _Progress(progress, sum(s.steps for s in specs))
    rows, trajectories = [], []
    for spec, outcome in zip(specs, _run_cells(specs, counter, workers), strict=True):
        if isinstance(outcome, SimulationError):
            rows.append(_diverged_row(spec, str(outcome)))
            continue
        trajectories.append(outcome.trajectory)
        rows.append(_row(outcome))
    if rerun:
        from mjsat import record  # rerun takes 1.1 s to import: only when asked

        record.record_table(trajectories, rerun)
    params = base.params
    if "mujoco" in plants:  # record the physics step "auto" gave
        params = mjcf.resolve_timestep(params)
    return {
        "rows": rows,
        "seed": base.seed,
        "preset": base.preset,
        "duration": base.duration,
        "reference": base.reference,
        "params": params.to_dict(),
    }


def _run_cells(
    specs: list[RunSpec], progress: Callable[[int, int], None] | None, workers: int | None
) -> list:
    """Each cell's RunResult, or the SimulationError it ended in, in the
    order of ``specs``; the longest cells (DeePC on MuJoCo: its data) start
    first."""

    def cell(spec: RunSpec):
        try:
            return experiment.run(spec, progress=progress)
        except SimulationError as exc:
            return exc

    workers = workers or min(WORKERS, os.cpu_count() or 1)
    if workers <= 1:
        return [cell(spec) for spec in specs]
    order = sorted(
        range(len(specs)),
        key=lambda i: (specs[i].plant != "mujoco", specs[i].controller != "deepc"),
    )
    with concurrent.futures.ThreadPoolExecutor(workers) as pool:
        futures = {i: pool.submit(cell, specs[i]) for i in order}
        return [futures[i].result() for i in range(len(specs))]


class _Progress:
    """``progress(done, total)`` over several cells at once: each cell's
    step adds one to a shared count."""

    def __init__(self, progress: Callable[[int, int], None], total: int) -> None:
        self.progress, self.total, self.done = progress, total, 0
        self._lock = threading.Lock()

    def __call__(self, k: int, steps: int) -> None:
        with self._lock:
            self.done += 1
            self.progress(self.done, self.total)


def _paper(spec: RunSpec) -> tuple[float | None, float | None]:
    return PAPER.get((spec.controller, spec.scenario), (None, None))


def _row(result: experiment.RunResult) -> dict:
    spec, summary = result.spec, result.metrics
    paper_cost, paper_settling = _paper(spec)
    row = {
        "plant": spec.plant,
        "controller": spec.controller,
        "scenario": spec.scenario,
        "cost": summary["cost"],
        "settling_time": summary["settling_time"],
        "paper_cost": paper_cost,
        "paper_settling_time": paper_settling,
        "cost_ratio": None if paper_cost is None else summary["cost"] / paper_cost,
        "hub_settling_time": summary["hub_settling_time"],
        "overshoot": summary["overshoot"],
        "max_torque": summary["max_torque"],
        "max_tip_deflection": summary["max_tip_deflection"],
    }
    if "solver_failures" in result.diagnostics:
        row["solver_failures"] = result.diagnostics["solver_failures"]
    row["key"] = spec.key
    return row


def _diverged_row(spec: RunSpec, message: str) -> dict:
    paper_cost, paper_settling = _paper(spec)
    return {
        "plant": spec.plant,
        "controller": spec.controller,
        "scenario": spec.scenario,
        "cost": None,
        "settling_time": None,
        "paper_cost": paper_cost,
        "paper_settling_time": paper_settling,
        "cost_ratio": None,
        "hub_settling_time": None,
        "overshoot": None,
        "max_torque": None,
        "max_tip_deflection": None,
        "diverged": message,
        "key": spec.key,
    }


def _fmt(value: float | None, spec: str, missing: str = "never") -> str:
    """``value`` in ``spec``, ``missing`` for None; huge values (a loop that
    grew without diverging outright) in 3 significant digits to keep the
    columns."""
    if value is None:
        return missing
    return format(value, ".3g") if abs(value) >= 1e6 else format(value, spec)


def format_table(result: dict) -> str:
    """The table as text: our cost and settling time beside the paper's."""
    head = (
        f"{'plant':<7}{'controller':<11}{'scenario':<12}{'cost':>10}{'paper':>8}"
        f"{'ratio':>9}{'settle[s]':>11}{'paper':>7}{'hub[s]':>8}{'max|tau|':>11}"
    )
    lines = [
        f"Table I (preset {result.get('preset')}, seed {result.get('seed')}, "
        f"{result.get('duration')} s, reference {result.get('reference')} rad)",
        head,
        "-" * len(head),
    ]
    for r in result["rows"]:
        if r.get("diverged"):
            lines.append(
                f"{r['plant']:<7}{r['controller']:<11}{r['scenario']:<12}"
                f"{'diverged':>10}{_fmt(r['paper_cost'], '.0f', '-'):>8}"
                f"   ({r['diverged']})"
            )
            continue
        paper_ts = _fmt(r["paper_settling_time"], ".1f", "-")
        lines.append(
            f"{r['plant']:<7}{r['controller']:<11}{r['scenario']:<12}"
            f"{_fmt(r['cost'], '.1f'):>10}{_fmt(r['paper_cost'], '.0f', '-'):>8}"
            f"{_fmt(r['cost_ratio'], '.2f', '-'):>9}"
            f"{_fmt(r['settling_time'], '.2f'):>11}{paper_ts:>7}"
            f"{_fmt(r['hub_settling_time'], '.2f'):>8}{_fmt(r['max_torque'], '.3f'):>11}"
            + (f"  solver failures {r['solver_failures']}" if r.get("solver_failures") else "")
        )
    return "\n".join(lines)
