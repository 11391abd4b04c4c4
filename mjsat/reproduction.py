"""The measurements behind docs/REPRODUCTION.md, each a list of RunSpecs:
``python -m mjsat.reproduction NAME [PLANTS]`` prints one JSON row per run.

- ``lyapunov``: every curvature source, on each plant, nominal and
  uncertainty; plus the printed law evaluated every 0.01 s
  (``control_dt=0.01``, cost on the 0.05 s grid).
- ``deepc-period``: DeePC's sampling period and start, nominal, FE.
- ``deepc-rank``: the SVD cutoff r, nominal and noise, FE.
- ``deepc-data``: DeePC on the uncertain plant with its own or nominal data.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsat import experiment, metrics
from mjsat.errors import ParameterError, SimulationError, check_choice
from mjsat.spec import RunSpec, make_spec
from mjsat.trajectory import Trajectory

STUDIES = ("lyapunov", "deepc-period", "deepc-rank", "deepc-data")

#: The cost's grid [s] (the paper's control period).
PAPER_GRID = 0.05


def cell(spec: RunSpec) -> dict[str, Any]:
    """One run's cost and settling times on the paper's grid (None where it
    diverged), with DeePC's sample period and kept rank."""
    try:
        result = experiment.run(spec)
    except SimulationError as exc:
        return {
            "cost": None,
            "settling_time": None,
            "hub_settling_time": None,
            "diverged": str(exc),
        }
    s = metrics.summary(on_paper_grid(result.trajectory))
    out = {
        "cost": s["cost"],
        "settling_time": s["settling_time"],
        "hub_settling_time": s["hub_settling_time"],
        "max_torque": s["max_torque"],
    }
    if spec.controller == "deepc":
        out.update(
            sample_period=result.diagnostics["sample_period"],
            r_kept=result.diagnostics["rank_kept"],
        )
    return out


def on_paper_grid(traj: Trajectory, dt: float = PAPER_GRID) -> Trajectory:
    """The trajectory sampled on the paper's 0.05 s grid (the cost's grid);
    a ParameterError if that grid is not a whole multiple of the run's."""
    ratio = dt / traj.params.control_dt
    step = int(round(ratio))
    if step < 1 or abs(ratio - step) > 1e-9 * ratio:
        raise ParameterError(
            f"the {dt} s cost grid is not a whole multiple of "
            f"control_dt={traj.params.control_dt!r} s"
        )
    if step == 1:
        return traj
    fields = {
        f.name: getattr(traj, f.name)[::step]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    return dataclasses.replace(traj, **fields)


Runs = list[tuple[dict, RunSpec]]


def _lyapunov_runs(plants: Sequence[str]) -> Runs:
    """Every curvature source at 0.05 s, and the printed law at 0.01 s."""
    runs: Runs = []
    for plant in plants:
        for scenario in ("nominal", "uncertainty"):
            for curvature in ("sensor", "hub_balance", "difference", "none"):
                labels = {
                    "plant": plant,
                    "scenario": scenario,
                    "curvature": curvature,
                    "control_dt": 0.05,
                }
                spec = make_spec(
                    plant=plant,
                    controller="lyapunov",
                    scenario=scenario,
                    **{"config.curvature": curvature},
                )
                runs.append((labels, spec))
            labels = {
                "plant": plant,
                "scenario": scenario,
                "curvature": "sensor",
                "control_dt": 0.01,
            }
            spec = make_spec(
                plant=plant,
                controller="lyapunov",
                scenario=scenario,
                control_dt=0.01,
                duration=600.0,
                **{"config.curvature": "sensor"},
            )
            runs.append((labels, spec))
    return runs


def _deepc_period_runs(plants: Sequence[str]) -> Runs:
    """DeePC's sample period and start, nominal, FE."""
    return [
        (
            {"plant": "fe", "sample_period_option": period, "start": start},
            make_spec(
                controller="deepc", **{"config.sample_period": period, "config.start": start}
            ),
        )
        for period in (0.05, 0.1, 0.25, 0.5, "auto", 1.0)
        for start in ("paper", "rest")
    ]


def _deepc_rank_runs(plants: Sequence[str]) -> Runs:
    """The SVD cutoff r, nominal and noise, FE."""
    return [
        (
            {"plant": "fe", "rank": rank, "scenario": scenario},
            make_spec(controller="deepc", scenario=scenario, **{"config.rank": rank}),
        )
        for rank in ("full", "turning", 60, 45)
        for scenario in ("nominal", "noise")
    ]


def _deepc_data_runs(plants: Sequence[str]) -> Runs:
    """DeePC on the uncertain plant with its own or the nominal plant's data."""
    return [
        (
            {"plant": plant, "data_from": source},
            make_spec(
                plant=plant, controller="deepc", scenario="uncertainty", **{"data.source": source}
            ),
        )
        for plant in plants
        for source in ("own", "nominal")
    ]


_STUDY_RUNS = {
    "lyapunov": _lyapunov_runs,
    "deepc-period": _deepc_period_runs,
    "deepc-rank": _deepc_rank_runs,
    "deepc-data": _deepc_data_runs,
}


def study_specs(name: str, plants: Sequence[str] = ("fe", "mujoco")) -> Runs:
    """(labels, spec) of every run of study ``name`` (module docstring)."""
    check_choice("study", name, STUDIES)
    return _STUDY_RUNS[name](plants)


def study(name: str, plants: Sequence[str] = ("fe", "mujoco")) -> list[dict]:
    """The rows of study ``name``: its labels and :func:`cell` of each run."""
    return [{**labels, **cell(spec)} for labels, spec in study_specs(name, plants)]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m mjsat.reproduction NAME [PLANTS]``: one JSON row per run."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        print(
            f"usage: python -m mjsat.reproduction {{{','.join(STUDIES)}}} [fe,mujoco]",
            file=sys.stderr,
        )
        return 2
    plants = args[1].split(",") if len(args) > 1 else ("fe", "mujoco")
    for row in study(args[0], plants):
        print(json.dumps(row, default=str))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
