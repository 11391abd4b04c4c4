"""Sweep throughput: the local engine on 1 and 2 workers, Ray against local,
and the driver's own cost per episode.

    python benchmarks/sweep_speed.py [--episodes N] [--duration D] [--trivial M] [--repeats R]
                                     [--smoke]

prints one JSON object, everything under the key ``sweep``:

- ``local_1``, ``local_2``, ``ray_2``: N FE Lyapunov episodes of D seconds
  (distinct plants from a Latin hypercube over EI and J); ``episodes_per_s``
  is the steady rate, (N - 1) / (time of the last row - time of the first),
  so that starting the workers is left out; ``wall_s`` is the whole sweep,
  and for Ray ``startup_s`` is ``ray.init`` alone.  Each engine runs R times,
  interleaved; the best run is reported, with every rate beside it.
- ``speedup_2_vs_1`` (target >= 1.8) and ``ray_vs_local`` (target >= 0.9).
- ``driver``: M trivially short episodes (one control step).
  ``store_ms_per_episode`` is the driver alone (an engine that returns
  ready-made rows: the store's transaction, the progress bookkeeping; target
  <= 5 ms); ``local_ms_per_episode`` the local engine with 2 workers on those
  episodes (scheduling, pickling, the store), next to ``compute_ms``, the
  mean time a worker spent in one, and ``local_overhead_ms``, the
  difference (per episode, 2 workers: local_ms - compute_ms / 2);
  ``spec_ms_per_episode`` building the
  RunSpecs from the file; ``max_rss_mb`` the driver's peak memory.
- ``load_average_start``, ``load_average_end``: the machine is shared;
  ``machine``, ``duration_s``, ``targets``, ``smoke``.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import tempfile
import time

import harness  # first: one BLAS thread in this process too, this checkout's mjsat

from mjsat.sweep import driver, specfile
from mjsat.sweep.local import LocalEngine
from mjsat.sweep.rayengine import RayEngine
from mjsat.sweep.store import Store

KEYS = (
    "sweep.local_1.episodes_per_s",
    "sweep.local_1.wall_s",
    "sweep.local_2.episodes_per_s",
    "sweep.local_2.wall_s",
    "sweep.ray_2.episodes_per_s",
    "sweep.ray_2.wall_s",
    "sweep.ray_2.startup_s",
    "sweep.speedup_2_vs_1",
    "sweep.ray_vs_local",
    "sweep.driver.store_ms_per_episode",
    "sweep.driver.local_ms_per_episode",
    "sweep.driver.compute_ms",
    "sweep.driver.local_overhead_ms",
    "sweep.driver.spec_ms_per_episode",
    "sweep.driver.max_rss_mb",
    "sweep.load_average_start",
    "sweep.load_average_end",
    "sweep.machine",
    "sweep.duration_s",
    "sweep.targets",
    "sweep.smoke",
)

STUDY = """
[base]
plant = "fe"
controller = "{controller}"
duration = {duration}
[random]
samples = {samples}
seed = 11
EI = [80.0, 200.0]
J = [300.0, 600.0]
"""


class Timed:
    """An engine that records when each row arrives."""

    def __init__(self, engine) -> None:
        self.engine, self.name, self.times = engine, engine.name, []

    def run(self, tasks):
        for row in self.engine.run(tasks):
            self.times.append(time.perf_counter())
            yield row


class Instant:
    """An engine that returns ready-made rows at once: the driver alone."""

    name = "instant"

    def run(self, tasks):
        for key, _ in tasks:
            yield {
                "key": key,
                "status": "ok",
                "message": None,
                "metrics": {"cost": 1.0, "settling_time": 2.0, "max_torque": 3.0},
                "diagnostics": {"wall_time": 0.0},
                "wall_time": 0.0,
                "worker": "x:0",
            }


def spec_file(folder: str, name: str, **fields) -> str:
    path = os.path.join(folder, f"{name}.toml")
    with open(path, "w") as handle:
        handle.write(STUDY.format(**fields))
    return path


def timed_sweep(engine, spec: str, out: str) -> dict:
    timed = Timed(engine)
    start = time.perf_counter()
    result = driver.run_sweep(spec, out, launch=driver.Launch(timed, progress=False))
    wall = time.perf_counter() - start
    n = len(timed.times)
    rate = (n - 1) / (timed.times[-1] - timed.times[0])
    assert result["ran"] == n and result["failed"] == 0, result["failed"]
    return {"episodes": n, "episodes_per_s": rate, "wall_s": wall}


def throughput(folder: str, episodes: int, duration: float, repeats: int) -> dict:
    """Each engine ``repeats`` times, interleaved (the machine's load drifts);
    the best rate of each, and every rate."""
    spec = spec_file(folder, "fe", controller="lyapunov", duration=duration, samples=episodes)
    engines = {
        "local_1": lambda: LocalEngine(1),
        "local_2": lambda: LocalEngine(2),
        "ray_2": lambda: RayEngine(2),
    }
    runs: dict[str, list[dict]] = {name: [] for name in engines}
    for repeat in range(repeats):
        for name, make in engines.items():
            engine = make()
            run = timed_sweep(engine, spec, os.path.join(folder, f"{name}_{repeat}"))
            if name.startswith("ray"):
                run["startup_s"] = engine.startup
            runs[name].append(run)
    out: dict = {}
    for name, results in runs.items():
        best = max(results, key=lambda r: r["episodes_per_s"])
        out[name] = {**best, "all_episodes_per_s": [r["episodes_per_s"] for r in results]}
    out["speedup_2_vs_1"] = out["local_2"]["episodes_per_s"] / out["local_1"]["episodes_per_s"]
    out["ray_vs_local"] = out["ray_2"]["episodes_per_s"] / out["local_2"]["episodes_per_s"]
    return out


def overhead(folder: str, episodes: int) -> dict:
    spec = spec_file(folder, "trivial", controller="none", duration=0.05, samples=episodes)
    start = time.perf_counter()
    specfile.load(spec)
    build = (time.perf_counter() - start) / episodes
    instant = Timed(Instant())
    driver.run_sweep(
        spec, os.path.join(folder, "instant"), launch=driver.Launch(instant, progress=False)
    )
    store = (instant.times[-1] - instant.times[0]) / (len(instant.times) - 1)
    local = timed_sweep(LocalEngine(2), spec, os.path.join(folder, "trivial"))
    with Store(os.path.join(folder, "trivial")) as db:
        rows = db.rows()
    compute = sum(r["wall_time"] for r in rows) / len(rows)
    per_episode = 1.0 / local["episodes_per_s"]
    return {
        "episodes": episodes,
        "spec_ms_per_episode": 1e3 * build,
        "store_ms_per_episode": 1e3 * store,
        "local_ms_per_episode": 1e3 * per_episode,
        "compute_ms": 1e3 * compute,
        "local_overhead_ms": 1e3 * (per_episode - compute / 2),
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main(argv: list[str] | None = None) -> None:
    parser = harness.SizedParser(description=__doc__.split("\n\n")[0])
    parser.add_size("--episodes", 200, 4, "FE episodes per engine")
    parser.add_size("--duration", 150.0, 5.0, "episode length [s]")
    parser.add_size("--trivial", 1000, 10, "one-step episodes")
    parser.add_size("--repeats", 2, 1, "runs of each engine")
    args = parser.parse_args(argv)
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as folder:
        result = {
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
            "load_average_start": load_start,
            "duration_s": args.duration,
            **throughput(folder, args.episodes, args.duration, args.repeats),
            "driver": overhead(folder, args.trivial),
            "load_average_end": os.getloadavg(),
            "smoke": args.smoke,
        }
    result["targets"] = {"speedup_2_vs_1": 1.8, "ray_vs_local": 0.9, "store_ms_per_episode": 5.0}
    json.dump({"sweep": result}, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
