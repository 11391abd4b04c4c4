"""The paper's Table I on each plant: {lyapunov, deepc} × {nominal,
uncertainty, noise}, with the paper's figures beside ours.

The paper's figures (Table I; it gives no settling time for the noise case)
are in :data:`PAPER`.  DeePC's collected data are cached within one table
run, so identical collections are never repeated.
"""

from __future__ import annotations

from typing import Callable, Sequence

from mjsat import metrics
from mjsat.control import DEFAULT_PRESET
from mjsat.errors import ParameterError, SimulationError
from mjsat.params import Params
from mjsat.scenarios import SCENARIOS

TABLE_CONTROLLERS = ("lyapunov", "deepc")

#: The paper's Table I: (cost, settling time [s] or None).
PAPER = {
    ("lyapunov", "nominal"): (2741.0, 58.6),
    ("lyapunov", "uncertainty"): (3870.0, 90.6),
    ("lyapunov", "noise"): (2801.0, None),
    ("deepc", "nominal"): (2287.0, 62.8),
    ("deepc", "uncertainty"): (2623.0, 64.3),
    ("deepc", "noise"): (2290.0, None),
}


def table(plants: Sequence[str], params: Params | None = None, seed: int = 0,
          rerun: str | None = None, progress: Callable[[int, int], None] | None = None,
          duration: float = 150.0, reference: float = 0.1, preset: str = DEFAULT_PRESET,
          options: dict | None = None, data_options: dict | None = None) -> dict:
    """Run every cell of Table I on each plant in ``plants``.

    Args:
        params: Nominal parameters (default: the paper's).
        seed: Seed of the process noise and of DeePC's data.
        rerun: If a path, all runs are written there (mjsat.record).
        progress: Called as ``progress(done, total)`` in control steps.
        preset, options: Controller settings (mjsat.control.PRESETS);
            ``options`` maps a controller name to overrides.
        data_options: DeePC's data collection (mjsat.datacollect.collect),
            e.g. ``{"samples": 400}`` for quick checks.

    Returns:
        {"rows": [{plant, controller, scenario, cost, settling_time,
        paper_cost, paper_settling_time, cost_ratio, hub_settling_time,
        overshoot, max_torque, max_tip_deflection, solver_failures}],
        "seed", "preset", "duration", "reference", "params"}.
    """
    from mjsat import experiment
    from mjsat.plants import PLANTS

    plants = list(plants)
    if not plants:
        raise ParameterError("no plants given; valid choices: " + ", ".join(PLANTS))
    for name in plants:
        if name not in PLANTS:
            raise ParameterError(f"unknown plant {name!r}; valid choices: {', '.join(PLANTS)}")
    if len(set(plants)) != len(plants):
        raise ParameterError(f"plants {','.join(plants)!r} name a plant twice")
    params = params or Params()
    options = options or {}
    cells = [(p, c, s) for p in plants for c in TABLE_CONTROLLERS for s in SCENARIOS]
    steps = experiment.steps_for(duration, params.control_dt)
    total = steps * len(cells)
    cache: dict = {}
    rows, trajectories = [], []
    for index, (plant, controller, scenario) in enumerate(cells):
        def step_progress(k: int, K: int, offset: int = index * steps) -> None:
            if progress is not None:
                progress(offset + k, total)
        try:
            traj = experiment.run(plant=plant, controller=controller, scenario=scenario,
                                  params=params, reference=reference, duration=duration,
                                  seed=seed, progress=step_progress, preset=preset,
                                  options=options.get(controller), cache=cache,
                                  data_options=data_options)
        except SimulationError as exc:
            rows.append(_diverged_row(plant, controller, scenario, str(exc)))
            continue
        trajectories.append(traj)
        rows.append(_row(plant, controller, scenario, traj))
    if rerun:
        from mjsat import record
        record.record_table(trajectories, rerun)
    if "mujoco" in plants:  # record the physics step "auto" gave
        from mjsat import mjcf
        params = mjcf.resolve_timestep(params)
    return {"rows": rows, "seed": seed, "preset": preset, "duration": duration,
            "reference": reference, "params": params.to_dict()}


def _row(plant: str, controller: str, scenario: str, traj) -> dict:
    summary = metrics.summary(traj)
    paper_cost, paper_settling = PAPER[(controller, scenario)]
    row = {"plant": plant, "controller": controller, "scenario": scenario,
           "cost": summary["cost"], "settling_time": summary["settling_time"],
           "paper_cost": paper_cost, "paper_settling_time": paper_settling,
           "cost_ratio": summary["cost"] / paper_cost,
           "hub_settling_time": summary["hub_settling_time"],
           "overshoot": summary["overshoot"], "max_torque": summary["max_torque"],
           "max_tip_deflection": summary["max_tip_deflection"]}
    if "solver_failures" in traj.settings:
        row["solver_failures"] = traj.settings["solver_failures"]
    return row


def _diverged_row(plant: str, controller: str, scenario: str, message: str) -> dict:
    paper_cost, paper_settling = PAPER[(controller, scenario)]
    return {"plant": plant, "controller": controller, "scenario": scenario, "cost": None,
            "settling_time": None, "paper_cost": paper_cost,
            "paper_settling_time": paper_settling, "cost_ratio": None,
            "hub_settling_time": None, "overshoot": None, "max_torque": None,
            "max_tip_deflection": None, "diverged": message}


def _fmt(value: float | None, spec: str) -> str:
    """``value`` in ``spec``, "never" for None; huge values (a loop that grew
    without diverging outright) in 3 significant digits to keep the columns."""
    if value is None:
        return "never"
    return format(value, ".3g") if abs(value) >= 1e6 else format(value, spec)


def format_table(result: dict) -> str:
    """The table as text: our cost and settling time beside the paper's."""
    head = (f"{'plant':<7}{'controller':<11}{'scenario':<12}{'cost':>10}{'paper':>8}"
            f"{'ratio':>9}{'settle[s]':>11}{'paper':>7}{'hub[s]':>8}{'max|tau|':>11}")
    lines = [f"Table I (preset {result.get('preset')}, seed {result.get('seed')}, "
             f"{result.get('duration')} s, reference {result.get('reference')} rad)",
             head, "-" * len(head)]
    for r in result["rows"]:
        if r.get("diverged"):
            lines.append(f"{r['plant']:<7}{r['controller']:<11}{r['scenario']:<12}"
                         f"{'diverged':>10}{r['paper_cost']:>8.0f}   ({r['diverged']})")
            continue
        paper_ts = "-" if r["paper_settling_time"] is None else f"{r['paper_settling_time']:.1f}"
        lines.append(
            f"{r['plant']:<7}{r['controller']:<11}{r['scenario']:<12}"
            f"{_fmt(r['cost'], '.1f'):>10}{r['paper_cost']:>8.0f}{_fmt(r['cost_ratio'], '.2f'):>9}"
            f"{_fmt(r['settling_time'], '.2f'):>11}{paper_ts:>7}"
            f"{_fmt(r['hub_settling_time'], '.2f'):>8}{_fmt(r['max_torque'], '.3f'):>11}"
            + (f"  solver failures {r['solver_failures']}" if r.get("solver_failures") else ""))
    return "\n".join(lines)


# -- the studies behind docs/REPRODUCTION.md -------------------------------
def _cell(plant: str, controller: str, scenario: str, **kw) -> dict:
    """One run's cost and settling times (None where it diverged)."""
    from mjsat import experiment
    try:
        traj = experiment.run(plant=plant, controller=controller, scenario=scenario, **kw)
    except SimulationError as exc:
        return {"cost": None, "settling_time": None, "hub_settling_time": None,
                "diverged": str(exc)}
    grid = _on_paper_grid(traj)
    s = metrics.summary(grid)
    return {"cost": s["cost"], "settling_time": s["settling_time"],
            "hub_settling_time": s["hub_settling_time"], "max_torque": s["max_torque"],
            **({"sample_period": traj.settings["sample_period"],
                "r_kept": traj.settings["r_kept"]} if controller == "deepc" else {})}


def _on_paper_grid(traj, dt: float = 0.05):
    """The trajectory sampled on the paper's 0.05 s grid (the cost's grid);
    a ParameterError if that grid is not a whole multiple of the run's."""
    import dataclasses
    import numpy as np
    ratio = dt / traj.params.control_dt
    step = int(round(ratio))
    if step < 1 or abs(ratio - step) > 1e-9 * ratio:
        raise ParameterError(f"the {dt} s cost grid is not a whole multiple of "
                             f"control_dt={traj.params.control_dt!r} s")
    if step == 1:
        return traj
    fields = {f.name: getattr(traj, f.name)[::step] for f in dataclasses.fields(traj)
              if isinstance(getattr(traj, f.name), np.ndarray)}
    return dataclasses.replace(traj, **fields)


def study(name: str, plants: Sequence[str] = ("fe", "mujoco")) -> list[dict]:
    """The measurements of docs/REPRODUCTION.md (``python -m mjsat.table NAME``):

    - ``lyapunov``: every curvature source, on each plant, nominal and
      uncertainty; plus the printed law evaluated every 0.01 s
      (``control_dt=0.01``, cost on the 0.05 s grid).
    - ``deepc-period``: DeePC's sampling period and start, nominal, FE.
    - ``deepc-rank``: the SVD cutoff r, nominal and noise, FE.
    - ``deepc-data``: DeePC on the uncertain plant with its own or nominal data.
    """
    rows = []
    if name == "lyapunov":
        for plant in plants:
            for scenario in ("nominal", "uncertainty"):
                for curvature in ("sensor", "hub_balance", "difference", "none"):
                    rows.append({"plant": plant, "scenario": scenario, "curvature": curvature,
                                 "control_dt": 0.05, **_cell(plant, "lyapunov", scenario,
                                 options={"curvature": curvature})})
                fine = Params(control_dt=0.01)
                rows.append({"plant": plant, "scenario": scenario, "curvature": "sensor",
                             "control_dt": 0.01, **_cell(plant, "lyapunov", scenario,
                             params=fine, duration=600.0, options={"curvature": "sensor"})})
    elif name == "deepc-period":
        for period in (0.05, 0.1, 0.25, 0.5, "auto", 1.0):
            for start in ("paper", "rest"):
                rows.append({"plant": "fe", "sample_period_option": period, "start": start,
                             **_cell("fe", "deepc", "nominal",
                                     options={"sample_period": period, "start": start})})
    elif name == "deepc-rank":
        for rank in ("full", "turning", 60, 45):
            for scenario in ("nominal", "noise"):
                rows.append({"plant": "fe", "rank": rank, "scenario": scenario,
                             **_cell("fe", "deepc", scenario, options={"rank": rank})})
    elif name == "deepc-data":
        for plant in plants:
            for data_from in ("own", "nominal"):
                rows.append({"plant": plant, "data_from": data_from,
                             **_cell(plant, "deepc", "uncertainty", data_from=data_from)})
    else:
        raise ParameterError(f"unknown study {name!r}; valid choices: lyapunov, "
                             f"deepc-period, deepc-rank, deepc-data")
    return rows


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys
    for row in study(sys.argv[1], sys.argv[2].split(",") if len(sys.argv) > 2 else ("fe", "mujoco")):
        print(json.dumps(row, default=str))
