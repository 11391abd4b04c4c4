"""DeePC solve cost: the exact map (``auto``), OSQP on the reduced and the
full problem, cvxpy, and the bounded QP of the saturation scenario.

Setup: the FE plant, the paper's settings (T_ini = N = 20, Q = 1000,
R = 0.25e-3, λ_g = 1000, λ_y = 3e5, T = 4000 samples, Hankel 80 × 3961) and
the default preset.  A closed-loop 150 s run (``experiment.run``) gives the
problems: the (u_ini, y_ini, r) of each DeePC sample are read back from its
trajectory (:func:`pasts`; checked: the default solver's first input equals
the torque the run applied).  Each formulation then solves that sequence on
its own :class:`~mjsat.control.deepc.DeePCProblem` (warm started from its
own previous solve, as in a run), and every ``DeePCProblem.solve`` call is
timed.

Keys ``deepc_solve_us`` (medians [µs]): ``auto`` (the default solver; no
bounds, so every step is the exact KKT map), ``reduced`` (``solver="osqp"``
on the SVD-reduced g ∈ R⁸⁰), ``full`` (OSQP on the unreduced g ∈ R³⁹⁶¹, the
first few samples), ``cvxpy`` (benchmarks/cvxpy_deepc.py on the reduced
blocks; ``null`` without the ``bench`` extra), ``reduced_linear``
(``solver="linear"``), ``auto_active`` (the saturation scenario's run,
±0.5 N·m: the steps whose exact plan breaks the bounds, solved by OSQP on
the condensed QP), ``auto_saturation`` (all of that run's steps) and
``osqp_active`` (``solver="osqp"`` with the same bounds on the same active
steps).  ``deepc_detail`` says how many solves (``solves``),
the setups (``setup_s``), how far each formulation's first input is from
``auto``'s (``first_input_max_diff_vs_auto``) and, for the ``saturation``
run, how many steps were active and how far their plans are from a tightly
solved reference; ``deepc_scaling`` varies T
(rows: ``T``, ``reduced_us``, ``auto_us``, ``full_us``, the last ``null``
above the largest T whose full problem is solved).

Run sizes: ``full`` and ``quick`` differ in the solves of the full problem
and the largest T it is solved at; ``smoke`` takes T = 1000 samples (Hankel 80 × 961) and
the first 20 samples of the nominal run, in seconds.
"""

from __future__ import annotations

import time

import harness
import numpy as np

from mjsat import datapolicy, experiment
from mjsat.control.deepc import DeePCProblem, clear_build_cache
from mjsat.spec import DEFAULT_PRESET, RunSpec, make_spec

#: First-input agreement required of cvxpy with mjsat [N·m] (the solvers
#: stop at eps 1e-7; seen: ~1e-9).
CVXPY_AGREEMENT = 1e-5
#: Agreement required of the read-back pasts: the default solver's first
#: input against the torque the run applied [N·m].
REPLAY_AGREEMENT = 1e-9
#: OSQP settings of the reference for the active-bound steps.
TIGHT = {"eps_abs": 1e-11, "eps_rel": 1e-11, "polishing": True, "max_iter": 400000}
#: Data length T of the smoke run (the full problem's setup at T = 4000 takes
#: seconds to minutes: a dense KKT factorization).
SMOKE_SAMPLES = 1000

KEYS = (
    "deepc_solve_us.auto",
    "deepc_solve_us.reduced",
    "deepc_solve_us.full",
    "deepc_solve_us.cvxpy",
    "deepc_solve_us.reduced_linear",
    "deepc_solve_us.auto_active",
    "deepc_solve_us.auto_saturation",
    "deepc_solve_us.osqp_active",
    "deepc_detail.solves",
    "deepc_detail.setup_s",
    "deepc_detail.first_input_max_diff_vs_auto",
    "deepc_detail.saturation",
    "deepc_scaling.*.T",
    "deepc_scaling.*.reduced_us",
    "deepc_scaling.*.auto_us",
    "deepc_scaling.*.full_us",
)
#: Keys that may be null: cvxpy's figure without the ``bench`` extra, the
#: full problem above the T it is solved at, the nominal run's (absent)
#: torque bounds in its config.
OPTIONAL = {
    "deepc_solve_us.cvxpy": "cvxpy",
    "deepc_scaling.*.full_us": None,
    "deepc_detail.config.torque_bounds": None,
}


def pasts(result: experiment.RunResult) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The (u_ini [N·m], y_ini [rad], reference [rad]) of each DeePC sample
    of a DeePC run with ``start="rest"`` (the default preset), from its
    trajectory: sample j acts at control step j·hold; u_ini holds the
    torques of the T_ini samples before it (zero before t = 0), y_ini the
    tip angles measured at their ends (the first measurement before t = 0)."""
    spec, traj = result.spec, result.trajectory
    if spec.config.start != "rest":
        raise ValueError("pasts() reads runs with start='rest'")
    hold, t_ini = result.diagnostics["hold"], spec.config.t_ini
    torque, angle = traj.torque[::hold], traj.tip_angle[::hold]
    u = np.concatenate([np.zeros(t_ini), torque])
    y = np.concatenate([np.full(t_ini, angle[0]), angle])
    return [
        (u[j : j + t_ini].copy(), y[j + 1 : j + t_ini + 1].copy(), spec.reference)
        for j in range(angle.size)
    ]


def solve_all(problem: DeePCProblem, problems: list, limit: int | None = None) -> dict:
    """Time ``problem.solve`` on each of ``problems`` (the first ``limit``):
    the times [s], the plans, and which solves took the QP path."""
    times, plans, qp = [], [], []
    stats = getattr(problem, "stats", None)  # (cvxpy's has none)
    for past in problems[:limit]:
        before = stats.qp if stats else 0
        t0 = time.perf_counter()
        plan = problem.solve(*past)
        times.append(time.perf_counter() - t0)
        plans.append(plan)
        qp.append(bool(stats) and stats.qp > before)
    return {"times": times, "plans": plans, "qp": qp}


def first_input_diff(a: list, b: list) -> float | None:
    """Largest |a_i[0] − b_i[0]| [N·m] over the solves both completed."""
    diffs = [
        abs(float(x[0]) - float(y[0]))
        for x, y in zip(a, b, strict=False)
        if x is not None and y is not None
    ]
    return max(diffs) if diffs else None


def build(data, spec: RunSpec, **config) -> tuple[DeePCProblem, float]:
    """A fresh problem (its build not shared) and its setup time [s]."""
    clear_build_cache()
    t0 = time.perf_counter()
    problem = DeePCProblem(data, spec.params.control_dt, spec.config.replace(**config))
    return problem, time.perf_counter() - t0


def base_spec(size: str, **fields) -> RunSpec:
    """The FE DeePC spec of run size ``size`` (smoke: SMOKE_SAMPLES)."""
    if size == "smoke":
        fields["data.samples"] = SMOKE_SAMPLES
    return make_spec(plant="fe", controller="deepc", **fields)


def nominal(size: str, full_solves: int) -> dict:
    """The nominal run's solves by every formulation (module docstring)."""
    spec = base_spec(size)
    result = experiment.run(spec)
    data = datapolicy.deepc_data(spec)
    problems = pasts(result)[: 20 if size == "smoke" else None]
    runs, setup = {}, {}
    for name, config in (
        ("auto", {}),
        ("reduced", {"solver": "osqp"}),
        ("reduced_linear", {"solver": "linear"}),
        ("full", {"solver": "osqp", "rank": "none"}),
    ):
        problem, setup[name] = build(data, spec, **config)
        runs[name] = solve_all(problem, problems, full_solves if name == "full" else None)
    hold = result.diagnostics["hold"]
    applied = result.trajectory.torque[::hold][: len(problems)]
    replay = max(abs(float(p[0]) - a) for p, a in zip(runs["auto"]["plans"], applied, strict=True))
    if not replay < REPLAY_AGREEMENT:
        raise RuntimeError(f"the read-back pasts do not replay the run ({replay:g} N·m)")
    auto_problem = build(data, spec)[0]
    try:
        from cvxpy_deepc import CvxpyDeePC

        cvx = CvxpyDeePC(auto_problem)
        runs["cvxpy"] = solve_all(cvx, problems)
    except ImportError:
        pass
    diffs = {
        k: first_input_diff(v["plans"], runs["auto"]["plans"])
        for k, v in runs.items()
        if k != "auto"
    }
    if "cvxpy" in diffs and not diffs["cvxpy"] < CVXPY_AGREEMENT:
        raise RuntimeError(
            f"cvxpy's first input differs from mjsat's by {diffs['cvxpy']:g} "
            f"N·m (> {CVXPY_AGREEMENT:g}): not the same problem"
        )
    return {
        "solve_us": {k: harness.median_us(v["times"]) for k, v in runs.items()},
        "detail": {
            "preset": DEFAULT_PRESET,
            "config": spec.config.to_dict(),
            "hankel": list(auto_problem.hankel_shape),
            "r_kept": int(auto_problem.rank_kept),
            "full_g_size": int(data.u.size - auto_problem.depth + 1),
            "solves": {k: len(v["times"]) for k, v in runs.items()},
            "setup_s": setup,
            "first_input_max_diff_vs_auto": diffs,
            "replay_max_diff": replay,
            "cost": result.metrics["cost"],
            "solver_failures": result.diagnostics["solver_failures"],
        },
    }


def saturation(size: str) -> dict:
    """The saturation scenario's solves: the exact map where the bounds are
    inactive, the condensed QP where they are not (module docstring)."""
    spec = base_spec(size, scenario="saturation")
    result = experiment.run(spec)
    data = datapolicy.deepc_data(spec)
    problems = pasts(result)
    bounds = (-0.5, 0.5)
    auto = solve_all(build(data, spec, torque_bounds=bounds)[0], problems)
    active = [p for p, q in zip(problems, auto["qp"], strict=True) if q]
    auto_active = [t for t, q in zip(auto["times"], auto["qp"], strict=True) if q]
    auto_plans = [p for p, q in zip(auto["plans"], auto["qp"], strict=True) if q]
    osqp = solve_all(build(data, spec, solver="osqp", torque_bounds=bounds)[0], problems)
    osqp_active = [t for t, q in zip(osqp["times"], auto["qp"], strict=True) if q]
    osqp_plans = [p for p, q in zip(osqp["plans"], auto["qp"], strict=True) if q]
    reference = DeePCProblem(
        data,
        spec.params.control_dt,
        spec.config.replace(solver="osqp", torque_bounds=bounds),
        TIGHT,
    )
    exact = [reference.solve(*p) for p in active]

    def worst(plans):
        errors = [
            np.abs(a - b).max()
            for a, b in zip(plans, exact, strict=True)
            if a is not None and b is not None
        ]
        return float(max(errors)) if errors else None

    return {
        "solve_us": {
            "auto_active": harness.median_us(auto_active),
            "auto_saturation": harness.median_us(auto["times"]),
            "osqp_active": harness.median_us(osqp_active),
        },
        "detail": {
            "solves": len(problems),
            "active": len(active),
            "max_torque": result.metrics["max_torque"],
            "cost": result.metrics["cost"],
            "solver_failures": result.diagnostics["solver_failures"],
            "plan_max_error_vs_tight_reference": {
                "auto": worst(auto_plans),
                "osqp": worst(osqp_plans),
            },
        },
    }


def scaling(grid, full_max: int, size: str) -> list[dict]:
    """Solve time against the data length T: the reduced problem by OSQP
    and the exact map on the first samples of a closed loop, the full
    problem on a few (skipped above ``full_max``: its OSQP setup factorizes
    a dense (T − 39)-square KKT matrix, O(T³))."""
    rows = []
    samples = harness.pick(size, 10, 30, 60)
    for T in grid:
        spec = make_spec(plant="fe", controller="deepc", **{"data.samples": T})
        data = datapolicy.deepc_data(spec)
        result = experiment.run(make_spec(spec, duration=samples * data.sample_period))
        problems = pasts(result)
        reduced, t_reduced = build(data, spec, solver="osqp")
        row = {
            "T": T,
            "hankel_columns": T - 39,
            "reduced_setup_s": round(t_reduced, 3),
            "reduced_us": round(harness.median_us(solve_all(reduced, problems)["times"]), 1),
            "auto_us": round(
                harness.median_us(solve_all(build(data, spec)[0], problems)["times"]), 2
            ),
            "full_us": None,
        }
        if T <= full_max:
            full, row["full_setup_s"] = build(data, spec, solver="osqp", rank="none")
            times = solve_all(full, problems, 4 if size == "full" else 2)["times"]
            row["full_us"] = round(harness.median_us(times), 1)
            row["full_over_reduced"] = round(row["full_us"] / row["reduced_us"], 1)
        rows.append(row)
    return rows


#: T of the scaling rows (quick and full runs).
GRID = (1000, 2000, 4000, 8000, 16000)


def run(size: str) -> dict:
    """The module's keys (module docstring) at run size ``size``."""
    free = nominal(size, full_solves=harness.pick(size, 2, 3, 10))
    bounded = saturation(size)
    solve_us = {**free["solve_us"], **bounded["solve_us"]}
    solve_us.setdefault("cvxpy", None)  # without the bench extra
    return {
        "deepc_solve_us": solve_us,
        "deepc_detail": {**free["detail"], "saturation": bounded["detail"]},
        "deepc_scaling": scaling(
            harness.pick(size, (1000, 2000), GRID, GRID),
            full_max=harness.pick(size, 1000, 2000, 8000),
            size=size,
        ),
    }


def report(r: dict) -> list[str]:
    d, dd = r["deepc_solve_us"], r["deepc_detail"]
    f = harness.fmt
    lines = [
        f"DeePC step (µs, median): auto {f(d['auto'])}, reduced OSQP {f(d['reduced'])}, "
        f"full {f(d['full'])}, cvxpy {f(d.get('cvxpy'))}, linear {f(d['reduced_linear'])}",
        f"  saturation: auto on active steps {f(d['auto_active'])} (all steps "
        f"{f(d['auto_saturation'])}), osqp on active steps {f(d['osqp_active'])}; "
        f"{dd['saturation']['active']} of {dd['saturation']['solves']} active; "
        f"errors vs tight {dd['saturation']['plan_max_error_vs_tight_reference']}",
        f"  solves {dd['solves']}; first-input max diff vs auto "
        f"{dd['first_input_max_diff_vs_auto']}",
        "DeePC step against T (µs)",
        f"  {'T':>6} {'auto':>7} {'reduced':>9} {'full':>12} {'full/red':>9} {'setup full s':>13}",
    ]
    lines += [
        f"  {row['T']:>6} {f(row['auto_us']):>7} {f(row['reduced_us']):>9} "
        f"{f(row['full_us']):>12} {f(row.get('full_over_reduced')):>9} "
        f"{f(row.get('full_setup_s')):>13}"
        for row in r["deepc_scaling"]
    ]
    return lines
