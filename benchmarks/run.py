"""mjsat's benchmarks: DeePC solve cost (SVD-reduced vs full vs cvxpy),
plant speed, batched episodes, end-to-end times, against the targets of
issue 7.

    python benchmarks/run.py [--quick] [--json] [--out FILE]

Prints a table, or with ``--json`` one JSON object (keys below).  ``--quick``
(< 2 min) takes fewer samples and smaller scaling grids; the full run takes
several minutes (the unreduced DeePC's OSQP setup is O(T³)).

What is timed (all on one core unless a thread count is given; wall clock,
``time.perf_counter``):

- ``deepc_solve_us``: median time of one DeePC step's solve,
  :meth:`DeePC.plan` (q and bounds update, OSQP solve, U_f g), over a
  closed-loop 150 s run on the FE plant with the paper's settings (T_ini =
  N = 20, Q = 1000, R = 0.25e-3, λ_g = 1000, λ_y = 3e5, T = 4000 samples,
  Hankel 80 × 3961) and the default preset (mjsat.control.PRESETS).  The
  SVD-reduced controller (rank ``full``: 80 × 80) drives the loop; at its
  samples the unreduced one (rank ``none``: g of size 3961) and the cvxpy
  formulation (benchmarks/cvxpy_deepc.py, on the same reduced blocks) solve
  the same (u_ini, y_ini, reference), each warm started from its own
  previous solve; their first inputs are compared with the reduced one.
  ``reduced_linear`` is the reduced controller with ``solver="linear"``: the
  exact linear map of the bound-free QP, applied instead of OSQP.
- ``fe_step_us``: median of one ``FEPlant.step`` (measurement included).
- ``mujoco_steps_per_s``: ``mj_step`` rate of the 20-link model.
- ``episode_s``: ``mjsat run --plant P --controller deepc --duration 150`` in
  a subprocess, process start, imports and data collection included.
- ``table_s``: ``mjsat table`` (both plants) in a subprocess.
"""

from __future__ import annotations

import os

# One BLAS thread for the in-process timings: on a shared 2-core machine
# OpenBLAS's second thread made a 100 × 123 by 123 × 123 product 12× slower
# (1.1 ms against 93 µs) instead of faster.  The end-to-end subprocesses run
# with the environment as it was (SUBPROCESS_ENV).
SUBPROCESS_ENV = dict(os.environ)
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import datetime
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from mjsat import batch, experiment, metrics, mjcf  # noqa: E402
from mjsat.control import DEFAULT_PRESET, controller_options  # noqa: E402
from mjsat.control.deepc import DeePC  # noqa: E402
from mjsat.control.pd import PD  # noqa: E402
from mjsat.params import Params  # noqa: E402
from mjsat.plants.base import Disturbance  # noqa: E402
from mjsat.plants.fe import FEPlant  # noqa: E402
from mjsat.scenarios import make_scenario  # noqa: E402

TARGETS = {
    "deepc_reduced_us_max": 50.0,
    "full_over_reduced_min": 20.0,
    "cvxpy_over_reduced_min": 30.0,
    "fe_step_us_max": 10.0,
    "mujoco_20_links_steps_per_s_min": 100_000.0,
    "fe_deepc_episode_s_max": 3.0,
    "table_s_max": 60.0,
}
#: First-input agreement required of the cvxpy formulation [N·m] (the
#: solvers stop at eps 1e-7; seen: ~1e-9).
CVXPY_AGREEMENT = 1e-5
MJSAT = os.path.join(os.path.dirname(sys.executable), "mjsat")


# ------------------------------------------------------------- helpers
def load_average() -> float:
    """The 1-minute load average (other work on the machine)."""
    return os.getloadavg()[0]


def machine() -> dict:
    """Where and with what the numbers were measured."""
    import mujoco
    import osqp
    import scipy
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import cvxpy
        cvxpy_version = cvxpy.__version__
    except ImportError:
        cvxpy_version = None
    return {"date": datetime.datetime.now().isoformat(timespec="seconds"),
            "blas_threads_in_process": os.environ["OPENBLAS_NUM_THREADS"],
            "nproc": os.cpu_count(), "cpu": cpu, "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "mujoco": mujoco.__version__, "osqp": osqp.__version__, "cvxpy": cvxpy_version}


def per_call_us(fn, count: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time [µs] of ``count`` calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(count):
            fn()
        out.append((time.perf_counter() - t0) / count)
    return 1e6 * statistics.median(out)


# ------------------------------------------------------------------ FE
def fe_step_us(segments: int = 20, count: int = 2000, repeats: int = 7) -> float:
    """Median time [µs] of one FEPlant.step (measurement included)."""
    plant = FEPlant(Params(segments=segments))
    plant.reset(tip_deflection=0.1)
    return per_call_us(lambda: plant.step(0.1), count, repeats)


_FE_STEP_SNIPPET = """
import statistics, time
from mjsat.plants.fe import FEPlant
p = FEPlant(); p.reset(tip_deflection=0.1)
out = []
for _ in range(7):
    t0 = time.perf_counter()
    for _ in range(2000):
        p.step(0.1)
    out.append((time.perf_counter() - t0) / 2000)
print(1e6 * statistics.median(out))
"""


def fe_step_us_default_blas() -> float | None:
    """fe_step_us in a subprocess with the BLAS threading as the caller's
    environment leaves it (OpenBLAS default: one thread per core)."""
    proc = subprocess.run([sys.executable, "-c", _FE_STEP_SNIPPET], capture_output=True,
                          text=True, env=SUBPROCESS_ENV)
    return float(proc.stdout) if proc.returncode == 0 else None


def fe_scaling(grid, quick: bool) -> list[dict]:
    """FE step time against the number of elements."""
    rows = []
    for ne in grid:
        count = 2000 if ne <= 40 else 300
        rows.append({"elements": ne, "state_size": 3 * (2 * ne + 1),
                     "step_us": round(fe_step_us(ne, count, 3 if quick else 5), 2)})
    return rows


def fe_batch(sizes, quick: bool) -> dict:
    """Episodes/s of B noisy closed-loop 150 s PD episodes: FEBatch vs the
    one-at-a-time loop (FEPlant.step + the PD law + a Disturbance)."""
    p, duration, ref = Params(), 150.0, 0.1
    K = experiment.steps_for(duration, p.control_dt)
    pd = PD()
    rows = []
    loop_rate = None
    for B in sizes:
        noise = np.random.default_rng(B).normal(scale=[0.05, 0.01], size=(B, K, 2))
        fb = batch.FEBatch(p, B)
        fb.reset()
        t0 = time.perf_counter()
        bt = batch.simulate_fe(fb, pd, duration, reference=ref, disturbances=noise)
        tb = time.perf_counter() - t0
        if loop_rate is None:  # per-episode loop cost does not depend on B
            n_loop = 3 if quick else 10
            plant = FEPlant(p)
            t0 = time.perf_counter()
            for i in range(n_loop):
                m = plant.reset()
                for k in range(K):
                    m = plant.step(pd(m, ref), Disturbance(*noise[i % B, k]))
            loop_rate = n_loop / (time.perf_counter() - t0)
        rows.append({"episodes": B, "batch_episodes_per_s": round(B / tb, 1),
                     "loop_episodes_per_s": round(loop_rate, 1),
                     "speedup": round(B / tb / loop_rate, 1),
                     "cost_mean": float(np.mean(bt.cost()))})
    # Parameter perturbations: a stacked Φ, one batched matmul per period.
    B = sizes[-1] if quick else min(sizes[-1], 200)
    rng = np.random.default_rng(1)
    plist = [p.replace(J=p.J * f1, rho=p.rho * f2)
             for f1, f2 in rng.uniform(0.8, 1.2, size=(B, 2))]
    t0 = time.perf_counter()
    fb = batch.FEBatch(plist)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch.simulate_fe(fb, pd, duration, reference=ref)
    tb = time.perf_counter() - t0
    perturbed = {"episodes": B, "build_s": round(t_build, 3),
                 "batch_episodes_per_s": round(B / tb, 1),
                 "speedup_vs_loop": round(B / tb / loop_rate, 1)}
    return {"noise_seeds": rows, "perturbed_params": perturbed}


# -------------------------------------------------------------- MuJoCo
def _mujoco_plant(links: int):
    """A MujocoPlant with ``links`` links at the largest stable time step
    dividing the control period among 5, 2.5, 1, 0.5, 0.25, 0.1 ms."""
    from mjsat.errors import ParameterError
    from mjsat.plants.mujoco import MujocoPlant
    for dt in (0.005, 0.0025, 0.001, 0.0005, 0.00025, 0.0001):
        try:
            return MujocoPlant(Params(segments=links, mujoco_timestep=dt))
        except ParameterError:
            continue
    raise RuntimeError(f"no stable time step for {links} links")


def mujoco_rate(plant, steps: int, repeats: int) -> float:
    """Median physics steps/s of ``mj_step(m, d, steps)`` from a deflected,
    moving state."""
    import mujoco
    rates = []
    for _ in range(repeats):
        plant.reset(tip_deflection=0.05, hub_rate=0.01)
        t0 = time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def mujoco_scaling(grid, quick: bool) -> list[dict]:
    """MuJoCo steps/s against the number of links (links model)."""
    rows = []
    for links in grid:
        plant = _mujoco_plant(links)
        dt = plant.model.opt.timestep
        rate = mujoco_rate(plant, 20_000 if quick else 100_000, 3 if quick else 5)
        rows.append({"links": links, "nv": int(plant.model.nv), "timestep": dt,
                     "steps_per_s": round(rate), "realtime_factor": round(rate * dt, 1)})
    return rows


def mujoco_rollout(B: int, quick: bool) -> dict:
    """Episodes/s of B open-loop 150 s episodes (random torques held per
    control period): mujoco.rollout vs MujocoPlant.step one at a time vs a
    bare mj_step loop."""
    import mujoco
    from mjsat.plants.mujoco import MujocoPlant
    p = Params()
    K = experiment.steps_for(150.0, p.control_dt)
    nstep = mjcf.substeps(p)
    torques = np.random.default_rng(0).normal(scale=2.0, size=(B, K))
    models, X0 = batch.mujoco_initial_states(p, B)
    out = {"episodes": B, "physics_steps_per_episode": K * nstep}
    for threads in (1, 2):
        t0 = time.perf_counter()
        batch.rollout_mujoco(models[0], X0, torques, nstep, threads=threads)
        out[f"rollout_{threads}_thread_episodes_per_s"] = round(B / (time.perf_counter() - t0), 2)
    plant = MujocoPlant(p)
    n_loop = 1 if quick else 3
    t0 = time.perf_counter()
    for i in range(n_loop):
        plant.reset()
        for k in range(K):
            plant.step(torques[i, k])
    out["plant_loop_episodes_per_s"] = round(n_loop / (time.perf_counter() - t0), 2)
    m, d = plant.model, plant.data
    t0 = time.perf_counter()
    for i in range(n_loop):
        mujoco.mj_resetData(m, d)
        for k in range(K):
            d.ctrl[0] = torques[i, k]
            mujoco.mj_step(m, d, nstep)
    out["mj_step_loop_episodes_per_s"] = round(n_loop / (time.perf_counter() - t0), 2)
    return out


# --------------------------------------------------------------- DeePC
def deepc_data(samples: int, preset: str = DEFAULT_PRESET):
    """The FE plant's DeePC data (nominal, seed 0) under ``preset``'s
    sample period, and the controller options of that preset."""
    opts = dict(controller_options("deepc", preset))
    period = opts.pop("sample_period", Params().control_dt)
    scen = make_scenario("nominal")
    data = experiment.deepc_data("fe", scen, period, 0,
                                 data_options={"samples": samples})
    opts.pop("rank", None)
    return data, opts


class _Timed:
    """Wraps ``ctrl.plan``: times every call and hands its arguments to
    the shadows, each timed too."""

    def __init__(self, ctrl: DeePC, shadows: dict, limits: dict) -> None:
        self.ctrl, self.plan = ctrl, ctrl.plan
        self.shadows, self.limits = shadows, limits
        self.times = {"reduced": [], **{k: [] for k in shadows}}
        self.diffs = {k: [] for k in shadows}
        ctrl.plan = self

    def __call__(self, u_ini, y_ini, reference):
        t0 = time.perf_counter()
        planned = self.plan(u_ini, y_ini, reference)
        self.times["reduced"].append(time.perf_counter() - t0)
        for name, plan in self.shadows.items():
            if len(self.times[name]) >= self.limits[name]:
                continue
            t0 = time.perf_counter()
            other = plan(u_ini.copy(), y_ini.copy(), reference)
            self.times[name].append(time.perf_counter() - t0)
            if planned is not None and other is not None:
                self.diffs[name].append(abs(float(other[0]) - float(planned[0])))
        return planned


def deepc_solve(quick: bool, full_solves: int) -> dict:
    """The closed-loop DeePC timing on the FE plant (module docstring)."""
    data, opts = deepc_data(4000)
    t0 = time.perf_counter()
    ctrl = DeePC(data, Params().control_dt, rank="full", **opts)
    setup_reduced = time.perf_counter() - t0
    t0 = time.perf_counter()
    full = DeePC(data, Params().control_dt, rank="none", **opts)
    setup_full = time.perf_counter() - t0
    # The exact linear map of the bound-free QP (DeePC solver="linear").
    linear = DeePC(data, Params().control_dt, rank="full", solver="linear", **opts)
    shadows = {"full": full.plan, "linear": linear.plan}
    limits = {"full": full_solves, "linear": 10**9}
    cvx = None
    try:
        from cvxpy_deepc import CvxpyDeePC
        cvx = CvxpyDeePC(ctrl)
        shadows["cvxpy"] = cvx.plan
        limits["cvxpy"] = 10**9
    except ImportError:
        pass
    timed = _Timed(ctrl, shadows, limits)
    plant = FEPlant(Params())
    plant.reset()
    traj = experiment.simulate(plant, ctrl, 150.0, reference=0.1)
    med = {k: 1e6 * statistics.median(v) if v else None for k, v in timed.times.items()}
    result = {
        "deepc_solve_us": {"reduced": med["reduced"], "full": med["full"],
                           "cvxpy": med.get("cvxpy"), "reduced_linear": med["linear"]},
        "deepc_detail": {
            "preset": DEFAULT_PRESET, "options": opts, "hankel": list(ctrl.hankel_shape),
            "r_kept": int(ctrl.r_kept), "full_g_size": int(full.P.shape[0]),
            "solves": {k: len(v) for k, v in timed.times.items()},
            "setup_s": {"reduced": setup_reduced, "full": setup_full},
            "first_input_max_diff": {k: max(v) if v else None for k, v in timed.diffs.items()},
            "osqp_solve_us_reduced": 1e6 * ctrl.solve_time / max(ctrl.solves, 1),
            "solver_failures": int(ctrl.solver_failures),
            "cost": metrics.cost(traj),
        },
    }
    if cvx is not None:
        worst = result["deepc_detail"]["first_input_max_diff"]["cvxpy"]
        if not worst < CVXPY_AGREEMENT:
            raise RuntimeError(f"cvxpy's first input differs from mjsat's by {worst:g} N·m "
                               f"(> {CVXPY_AGREEMENT:g}): not the same problem")
    return result


def deepc_scaling(grid, full_max: int, quick: bool) -> list[dict]:
    """DeePC step time against the data length T, reduced and full: the
    reduced controller drives a closed loop for a few samples; the full one
    solves the same problems (skipped above ``full_max`` samples: its OSQP
    setup factorizes a dense (T − 39)-square KKT matrix, O(T³))."""
    rows = []
    dt = Params().control_dt
    for T in grid:
        data, opts = deepc_data(T)
        t0 = time.perf_counter()
        ctrl = DeePC(data, dt, rank="full", **opts)
        row = {"T": T, "hankel_columns": T - 39, "reduced_setup_s": round(time.perf_counter() - t0, 3)}
        shadows, limits = {}, {}
        if T <= full_max:
            t0 = time.perf_counter()
            full = DeePC(data, dt, rank="none", **opts)
            row["full_setup_s"] = round(time.perf_counter() - t0, 2)
            shadows["full"], limits["full"] = full.plan, 2 if quick else 4
        timed = _Timed(ctrl, shadows, limits)
        plant = FEPlant(Params())
        plant.reset()
        samples = 30 if quick else 60
        experiment.simulate(plant, ctrl, samples * ctrl.hold * dt, reference=0.1)
        row["reduced_us"] = round(1e6 * statistics.median(timed.times["reduced"]), 1)
        if "full" in timed.times:
            row["full_us"] = round(1e6 * statistics.median(timed.times["full"]), 1)
            row["full_over_reduced"] = round(row["full_us"] / row["reduced_us"], 1)
        else:
            row["full_us"] = None
        rows.append(row)
    return rows


# ---------------------------------------------------------- end to end
ONE_THREAD_ENV = {**SUBPROCESS_ENV, "OPENBLAS_NUM_THREADS": "1"}


def wall(cmd: list[str], repeats: int, env: dict | None = None) -> dict:
    """Median wall time [s] of a subprocess (output discarded), run in
    ``env`` (default: the environment run.py was started in)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env or SUBPROCESS_ENV)
        times.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            return {"s": None, "error": proc.stderr.strip().splitlines()[-1:]}
    return {"s": statistics.median(times), "runs": times}


def end_to_end(quick: bool) -> dict:
    run = [MJSAT, "run", "--controller", "deepc", "--duration", "150", "--json"]
    out = {"fe_deepc": wall(run + ["--plant", "fe"], 1 if quick else 3),
           "fe_deepc_one_blas_thread": wall(run + ["--plant", "fe"], 1 if quick else 3,
                                            ONE_THREAD_ENV),
           "mujoco_deepc": wall(run + ["--plant", "mujoco"], 1 if quick else 2),
           "import_s": wall([sys.executable, "-c", "import mjsat.cli"], 3),
           "table": wall([MJSAT, "table", "--json"], 1)}
    return out


# ----------------------------------------------------------------- main
def run_all(quick: bool) -> dict:
    load_start = load_average()
    result: dict = {"quick": quick, "machine": machine(), "load_average_start": load_start}
    t_all = time.perf_counter()
    result["fe_step_us"] = fe_step_us()
    result["fe_step_us_default_blas"] = fe_step_us_default_blas()
    result["fe_scaling"] = fe_scaling((5, 10, 20, 40, 80) if quick else (5, 10, 20, 40, 80, 160),
                                      quick)
    result["fe_batch"] = fe_batch((1, 10, 100) if quick else (1, 10, 100, 1000), quick)
    plant20 = _mujoco_plant(20)
    result["mujoco_steps_per_s"] = mujoco_rate(plant20, 50_000 if quick else 200_000, 5)
    result["mujoco_scaling"] = mujoco_scaling((5, 10, 20, 40, 80), quick)
    result["mujoco_rollout"] = mujoco_rollout(4 if quick else 16, quick)
    result.update(deepc_solve(quick, full_solves=3 if quick else 10))
    result["deepc_scaling"] = deepc_scaling(
        (1000, 2000, 4000, 8000, 16000), full_max=2000 if quick else 8000, quick=quick)
    e2e = end_to_end(quick)
    result["episode_s"] = {"fe_deepc": e2e["fe_deepc"]["s"], "mujoco_deepc": e2e["mujoco_deepc"]["s"]}
    result["table_s"] = e2e["table"]["s"]
    result["end_to_end_detail"] = e2e
    result["load_average_end"] = load_average()
    result["benchmark_s"] = time.perf_counter() - t_all
    result["targets"] = check_targets(result)
    return result


def check_targets(r: dict) -> dict:
    """Each target: the measured value, the limit and whether it is met."""
    d = r["deepc_solve_us"]
    red = d["reduced"]

    def entry(value, limit, ok):
        return {"value": value, "limit": limit, "pass": None if value is None else bool(ok)}
    t = TARGETS
    full_ratio = d["full"] / red if d["full"] else None
    cvx_ratio = d["cvxpy"] / red if d["cvxpy"] else None
    lin = d.get("reduced_linear")
    return {
        "deepc_reduced_us": entry(red, t["deepc_reduced_us_max"], red <= t["deepc_reduced_us_max"]),
        "deepc_reduced_linear_us": entry(lin, t["deepc_reduced_us_max"],
                                         lin is not None and lin <= t["deepc_reduced_us_max"]),
        "full_over_reduced": entry(full_ratio, t["full_over_reduced_min"],
                                   full_ratio and full_ratio >= t["full_over_reduced_min"]),
        "cvxpy_over_reduced": entry(cvx_ratio, t["cvxpy_over_reduced_min"],
                                    cvx_ratio and cvx_ratio >= t["cvxpy_over_reduced_min"]),
        "fe_step_us": entry(r["fe_step_us"], t["fe_step_us_max"],
                            r["fe_step_us"] <= t["fe_step_us_max"]),
        "mujoco_steps_per_s": entry(r["mujoco_steps_per_s"], t["mujoco_20_links_steps_per_s_min"],
                                    r["mujoco_steps_per_s"] >= t["mujoco_20_links_steps_per_s_min"]),
        "fe_deepc_episode_s": entry(r["episode_s"]["fe_deepc"], t["fe_deepc_episode_s_max"],
                                    (r["episode_s"]["fe_deepc"] or math.inf)
                                    <= t["fe_deepc_episode_s_max"]),
        "table_s": entry(r["table_s"], t["table_s_max"],
                         (r["table_s"] or math.inf) <= t["table_s_max"]),
    }


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_report(r: dict) -> None:
    m = r["machine"]
    print(f"mjsat benchmarks ({'quick' if r['quick'] else 'full'}), {m['date']}, "
          f"{m['nproc']} × {m['cpu']}, load {r['load_average_start']:.2f} → "
          f"{r['load_average_end']:.2f}, {r['benchmark_s']:.0f} s")
    print(f"  python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, mujoco "
          f"{m['mujoco']}, osqp {m['osqp']}, cvxpy {m['cvxpy']}")
    print("\nTargets")
    for name, e in r["targets"].items():
        mark = {True: "pass", False: "MISS", None: "n/a"}[e["pass"]]
        print(f"  {name:<22} {_fmt(e['value']):>10}   limit {_fmt(e['limit']):>8}   {mark}")
    d, dd = r["deepc_solve_us"], r["deepc_detail"]
    print(f"\nDeePC step (µs, median): reduced {_fmt(d['reduced'])}, full {_fmt(d['full'])}, "
          f"cvxpy {_fmt(d['cvxpy'])}, reduced with solver='linear' {_fmt(d['reduced_linear'])}; "
          f"solves {dd['solves']}; first-input max diff {dd['first_input_max_diff']}")
    print("\nDeePC step against T (µs)")
    print(f"  {'T':>6} {'reduced':>9} {'full':>12} {'full/red':>9} {'setup full s':>13}")
    for row in r["deepc_scaling"]:
        print(f"  {row['T']:>6} {_fmt(row['reduced_us']):>9} {_fmt(row['full_us']):>12} "
              f"{_fmt(row.get('full_over_reduced')):>9} {_fmt(row.get('full_setup_s')):>13}")
    print(f"\nFE step {r['fe_step_us']:.3g} µs with one BLAS thread, "
          f"{_fmt(r['fe_step_us_default_blas'])} µs with the default BLAS threads")
    print("FE step against elements")
    for row in r["fe_scaling"]:
        print(f"  {row['elements']:>4} elements (state {row['state_size']:>4}): {row['step_us']} µs")
    print("\nMuJoCo steps/s against links")
    for row in r["mujoco_scaling"]:
        print(f"  {row['links']:>3} links, dt {row['timestep']:g} s: {row['steps_per_s']:>9,} "
              f"steps/s ({row['realtime_factor']}× real time)")
    print("\nBatched FE (150 s noisy PD episodes)")
    for row in r["fe_batch"]["noise_seeds"]:
        print(f"  B={row['episodes']:>5}: {row['batch_episodes_per_s']:>8} episodes/s vs loop "
              f"{row['loop_episodes_per_s']} ({row['speedup']}×)")
    pp = r["fe_batch"]["perturbed_params"]
    print(f"  perturbed parameters, B={pp['episodes']}: {pp['batch_episodes_per_s']} episodes/s "
          f"({pp['speedup_vs_loop']}× the loop)")
    print("\nMuJoCo rollout (150 s open-loop episodes)")
    print("  " + ", ".join(f"{k} {v}" for k, v in r["mujoco_rollout"].items()))
    print(f"\nEnd to end (s): fe deepc {_fmt(r['episode_s']['fe_deepc'])}, mujoco deepc "
          f"{_fmt(r['episode_s']['mujoco_deepc'])}, table {_fmt(r['table_s'])}, import "
          f"{_fmt(r['end_to_end_detail']['import_s']['s'])}; fe deepc with "
          f"OPENBLAS_NUM_THREADS=1: {_fmt(r['end_to_end_detail']['fe_deepc_one_blas_thread']['s'])}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples, < 2 min")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", metavar="FILE", help="also write the JSON object to FILE")
    args = parser.parse_args(argv)
    result = run_all(args.quick)
    text = json.dumps(result, default=float)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    if args.json:
        print(text)
    else:
        print_report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
