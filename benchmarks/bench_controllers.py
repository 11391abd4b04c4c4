"""Time per control step of the baselines and of the plug-in path.

Every number is the median of the controller's calls in a closed-loop
150 s FE run at the paper's settings, timed by the driver itself
(``time.perf_counter_ns`` around each call, mjsat.loop.drive's ``timings``):

- ``lqg``: every step (Kalman update + gain), nominal scenario;
- ``mpc``: every step, nominal scenario (no bound: the exact map);
- ``mpc_active``: the steps of the saturation scenario's run (±0.5 N·m)
  on which a bound was active and the bounded QP was solved (MPC's default
  solver, the exact active-set method of mjsat.control.boxqp);
- ``spc``: the steps on which SPC plans (one every ``hold`` control
  periods; in between it holds its torque, ``spc_all_steps``);
- ``plugin_overhead``: the per-call time of the built-in PD law built
  through an import-path plug-in (:func:`pd_plugin`, resolved by
  mjsat.plugins) minus that of the built-in ``pd``: what the plug-in path
  adds per call (the factory returns the controller; nothing wraps it);
  ``plugin_build_us`` is the one-off resolution and build of a cached
  plug-in; ``pd`` and ``pd_plugin`` are the two per-call times.

Keys ``controller_step_us`` (medians [µs]) and ``controller_detail``.  Run
sizes: 150 s runs, best of 3 (full); 30 s, one (quick); 10 s, one (smoke).
"""

from __future__ import annotations

import statistics
import time

import harness
import numpy as np

from mjsat import experiment, plugins
from mjsat.control.base import Controller
from mjsat.control.pd import PD
from mjsat.control.protocol import Context, controller_factory
from mjsat.plants import make_plant
from mjsat.scenarios import Scenario
from mjsat.spec import PDConfig, RunSpec, make_spec

KEYS = (
    "controller_step_us.lqg",
    "controller_step_us.mpc",
    "controller_step_us.mpc_active",
    "controller_step_us.spc",
    "controller_step_us.spc_all_steps",
    "controller_step_us.pd",
    "controller_step_us.pd_plugin",
    "controller_step_us.plugin_overhead",
    "controller_detail.plugin_build_us",
)

#: The plug-in of ``plugin_overhead``, by its import path.
PLUGIN_PATH = "bench_controllers:pd_plugin"


@controller_factory(PDConfig, uses_data=False)
def pd_plugin(context: Context, config: PDConfig) -> Controller:
    """The built-in PD law, as a plug-in of the protocol."""
    return PD.from_config(config, context.torque_limit)


class _Flags(Controller):
    """Records, per call, whether the wrapped controller's QP counter moved."""

    def __init__(self, inner, stats) -> None:
        self.inner, self.stats, self.flags = inner, stats, []
        self.name = inner.name

    def reset(self) -> None:
        self.inner.reset()

    def __call__(self, measurement, reference: float) -> float:
        before = self.stats().qp
        tau = self.inner(measurement, reference)
        self.flags.append(self.stats().qp > before)
        return tau


def step_times(spec: RunSpec, flags: str | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-call times [µs] of the controller of ``spec`` in its run, and
    (``flags="qp"``) whether each call solved a QP."""
    scenario = Scenario.from_spec(spec)
    controller, _ = experiment.build_for(spec, scenario)
    policy: Controller = controller
    if flags == "qp":
        qp = controller.qp  # type: ignore[attr-defined]
        policy = _Flags(controller, lambda: qp.stats)
    plant = make_plant(spec.plant, scenario.plant_params, scenario.torque_limit)
    plant.reset()
    timings: list[int] = []
    experiment.simulate(plant, policy, spec.duration, spec.reference, timings=timings)
    times = np.asarray(timings, dtype=float) * 1e-3
    return times, (np.array(policy.flags) if flags == "qp" else None)  # type: ignore[attr-defined]


def _median(values: np.ndarray) -> float | None:
    return float(np.median(values)) if values.size else None


def run(size: str) -> dict:
    """The module's keys (module docstring) at run size ``size``."""
    repeats = harness.pick(size, 1, 1, 3)
    duration = harness.pick(size, 10.0, 30.0, 150.0)
    out: dict = {}
    detail: dict = {}

    def best(name: str, spec: RunSpec, select=None, flags=None) -> None:
        medians, counts = [], []
        for _ in range(repeats):
            times, f = step_times(spec, flags)
            chosen = times if select is None else times[select(times, f)]
            medians.append(_median(chosen))
            counts.append(int(chosen.size))
        values = [m for m in medians if m is not None]
        out[name] = min(values) if values else None
        detail[name] = {"medians": medians, "calls": counts[0], "scenario": spec.scenario}

    base = make_spec(plant="fe", duration=duration)
    best("lqg", make_spec(base, controller="lqg"))
    best("mpc", make_spec(base, controller="mpc"))
    best(
        "mpc_active",
        make_spec(base, controller="mpc", scenario="saturation"),
        select=lambda t, f: f,
        flags="qp",
    )
    spc_spec = make_spec(base, controller="spc")
    hold = experiment.run(spc_spec).diagnostics["hold"]
    best("spc", spc_spec, select=lambda t, f: np.arange(t.size) % hold == 0)
    best("spc_all_steps", spc_spec)
    detail["spc"]["hold"] = hold

    pd_times, plug_times = [], []
    plugins.resolve(PLUGIN_PATH)
    for _ in range(repeats):
        pd_times.append(_median(step_times(make_spec(base, controller="pd"))[0]))
        plug_times.append(_median(step_times(make_spec(base, controller=PLUGIN_PATH))[0]))
    out["pd"] = min(pd_times)
    out["pd_plugin"] = min(plug_times)
    out["plugin_overhead"] = out["pd_plugin"] - out["pd"]
    spec = make_spec(base, controller=PLUGIN_PATH)
    builds = []
    for _ in range(200):
        t0 = time.perf_counter()
        experiment.build_for(spec)
        builds.append(time.perf_counter() - t0)
    detail["plugin_build_us"] = 1e6 * statistics.median(builds)
    return {"controller_step_us": out, "controller_detail": detail}


T = harness.Target
#: The targets of these keys (for benchmarks/run.py's TARGETS).
TARGETS = [
    T("lqg_step_us", ("controller_step_us", "lqg"), 10.0, what="LQG step (median)"),
    T("mpc_step_us", ("controller_step_us", "mpc"), 20.0, what="MPC step, no active bound"),
    T(
        "mpc_active_step_us",
        ("controller_step_us", "mpc_active"),
        200.0,
        what="MPC step, active bounds",
    ),
    T("spc_step_us", ("controller_step_us", "spc"), 20.0, what="SPC planning step (median)"),
    T(
        "plugin_overhead_us",
        ("controller_step_us", "plugin_overhead"),
        2.0,
        what="plug-in path over a built-in, per call",
    ),
]


def report(r: dict) -> list[str]:
    s, d = r["controller_step_us"], r["controller_detail"]
    lines = ["Controllers: time per control step (median µs, FE 150 s runs)"]
    for name in ("lqg", "mpc", "mpc_active", "spc", "spc_all_steps", "pd", "pd_plugin"):
        lines.append(f"  {name:<16} {harness.fmt(s[name]):>8}")
    lines.append(f"  plugin_overhead  {harness.fmt(s['plugin_overhead']):>8}")
    lines.append(f"  plugin build     {harness.fmt(d['plugin_build_us']):>8} µs (once per run)")
    return lines
