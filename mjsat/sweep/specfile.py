"""Sweep spec files: one TOML file per study, turned into its episodes.

A spec file has up to four tables::

    [sweep]            # optional: name = "...", timeout = 600.0 (s per episode)
    [base]             # fields every episode shares, as make_spec takes them
    [grid]             # lists of values: the episodes are their Cartesian product
    [random]           # ranges [lo, hi] sampled by a seeded Latin hypercube
    samples = 3        #   (the number of samples; seed = 7 picks them)

The episodes are the random samples × the grid product, in that order (the
samples outermost, the grid in the table's order, its last key fastest).
Each is a :class:`mjsat.spec.RunSpec` with its key, and keeps the index of
the random sample it came from (its "plant sample", for pairing runs of
several controllers on the same plant).  Every table, key and value is
checked and every RunSpec is built and checked (:func:`check_spec`: what
``mjsat run`` would refuse) before anything runs: a bad file raises a
:class:`ParameterError` naming the key.  Episodes that are the same run (the
same key, e.g. a Lyapunov run in a grid over DeePC's ``data.samples``) are
run once; the first keeps its place.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import sys
import tomllib
from collections.abc import Mapping
from typing import Any

from tqdm import tqdm

from mjsat.errors import ParameterError, check_integer, check_number, check_pair, choice_error
from mjsat.spec import PARAM_FIELDS, RunSpec, canonical_json, make_spec

TABLES = ("sweep", "base", "grid", "random")
SWEEP_KEYS = ("name", "timeout")
#: Keys of [random] that are not ranges.
RANDOM_SETTINGS = ("samples", "seed")
#: Sub-tables whose keys are written ``config.NAME`` etc.
SUB_TABLES = ("config", "data", "params")
#: Refuse studies larger than this (a typo such as samples = 1e9).
MAX_EPISODES = 200_000
#: Seconds of building episodes before the progress bar shows.
PROGRESS_DELAY = 1.0


@dataclasses.dataclass(frozen=True)
class Episode:
    """One run of a study.

    Attributes:
        index: Position in the study (0-based).
        sample: Index of the random sample it came from (0 without [random]).
        point: The values [grid] and [random] gave it, by flat name.
        spec: The run.
    """

    index: int
    sample: int
    point: dict[str, Any]
    spec: RunSpec

    @property
    def key(self) -> str:
        """The run's content key."""
        return self.spec.key


@dataclasses.dataclass(frozen=True)
class Study:
    """A parsed spec file.

    Attributes:
        name: ``[sweep] name`` (default: the file's stem).
        text: The file's text, as read.
        base: The [base] fields (flat names), with command-line overrides.
        grid: The [grid] lists, by flat name.
        ranges: The [random] ranges (lo, hi), by flat name.
        episodes: The distinct runs, in study order.
        timeout: ``[sweep] timeout``: seconds one episode may run (None: the
            engine's default).  Not part of :attr:`hash`.
    """

    name: str
    text: str
    base: dict[str, Any]
    grid: dict[str, list]
    ranges: dict[str, tuple[float, float]]
    episodes: tuple[Episode, ...]
    timeout: float | None = None

    @property
    def hash(self) -> str:
        """sha256 (16 hex digits) of what the study runs: every episode's
        key, sample and point (comments and layout of the file do not count)."""
        plan = sorted([e.key, e.sample, e.point] for e in self.episodes)
        return hashlib.sha256(canonical_json(plan).encode()).hexdigest()[:16]

    @property
    def swept(self) -> tuple[str, ...]:
        """Names of the swept fields: the ranges', then the grid's."""
        return tuple(self.ranges) + tuple(self.grid)


def load(path: str, overrides: Mapping[str, Any] | None = None, progress: bool = False) -> Study:
    """The study in the TOML file ``path``; ``overrides`` are fields set on
    top of [base] (the command line's ``--param``); ``progress`` shows a
    progress bar on stderr while the episodes are built (when it is a
    terminal and that takes more than a second)."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read()
    except OSError as exc:
        raise ParameterError(f"sweep spec {path!r} cannot be read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"sweep spec {path!r} is not valid TOML: {exc}") from None
    stem = path.replace("\\", "/").rsplit("/", 1)[-1].removesuffix(".toml")
    try:
        return parse(data, text=text, default_name=stem, overrides=overrides, progress=progress)
    except ParameterError as exc:
        raise ParameterError(f"sweep spec {path!r}: {exc}") from None


def parse(
    data: Mapping[str, Any],
    text: str = "",
    default_name: str = "sweep",
    overrides: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> Study:
    """The study of a decoded spec file ``data`` (see :func:`load`)."""
    for name, value in data.items():
        if name not in TABLES:
            raise choice_error("table", name, TABLES)
        if not isinstance(value, dict):
            raise ParameterError(f"{name} must be a table [{name}], not {value!r}")
    name, timeout = _sweep_table(data.get("sweep", {}), default_name)
    base = _flatten(data.get("base", {}), "base")
    for key, value in (overrides or {}).items():
        base[_check_field("--param", key)] = value
    grid = _grid(_flatten(data.get("grid", {}), "grid"))
    ranges, samples, seed = _random(data.get("random", {}))
    _check_disjoint(base, grid, ranges)
    points = _points(grid, ranges, samples, seed)
    return Study(
        name=name,
        text=text,
        base=base,
        grid=grid,
        ranges=ranges,
        episodes=_episodes(base, points, progress),
        timeout=timeout,
    )


def _sweep_table(table: Mapping[str, Any], default: str) -> tuple[str, float | None]:
    """(name, timeout) of [sweep]."""
    for key in table:
        if key not in SWEEP_KEYS:
            raise choice_error("[sweep] key", key, SWEEP_KEYS)
    name = table.get("name", default)
    if not isinstance(name, str) or not name.strip():
        raise ParameterError(f"[sweep] name={name!r} must be a non-empty string")
    timeout = table.get("timeout")
    if timeout is not None:
        timeout = check_timeout("[sweep] timeout", timeout)
    return name, timeout


def check_timeout(where: str, value: Any) -> float:
    """``value`` as a timeout in seconds (a finite number > 0), else a
    ParameterError naming it."""
    return check_number(where, value, positive=True, unit="seconds")


def _flatten(table: Mapping[str, Any], where: str, prefix: str = "") -> dict[str, Any]:
    """TOML's nested tables (``data.samples = 400`` is {"data": {"samples":
    400}}) as flat dotted names, each checked as a make_spec field."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = prefix + key
        if isinstance(value, dict) and (name in SUB_TABLES or prefix):
            out.update(_flatten(value, where, name + "."))
        else:
            out[_check_field(f"[{where}]", name)] = value
    return out


def _check_field(where: str, name: str) -> str:
    """``name`` if make_spec takes it (sub-fields are checked when the
    specs are built), else a ParameterError naming it."""
    head, dot, tail = name.partition(".")
    if dot and head in SUB_TABLES and tail:
        return name
    own = tuple(f.name for f in dataclasses.fields(RunSpec))
    if name in own or name in PARAM_FIELDS:
        return name
    exc = choice_error("field", name, own + PARAM_FIELDS)
    raise ParameterError(f"{where} {exc}")


def _grid(table: dict[str, Any]) -> dict[str, list]:
    for name, values in table.items():
        if not isinstance(values, list):
            raise ParameterError(f"[grid] {name}={values!r} must be a list of values")
        if not values:
            raise ParameterError(f"[grid] {name} is an empty list: the grid would have no episodes")
    return table


def _random(table: Mapping[str, Any]) -> tuple[dict[str, tuple[float, float]], int, int]:
    """(ranges by flat name, number of samples, seed) of [random]."""
    settings = {k: table[k] for k in RANDOM_SETTINGS if k in table}
    flat = _flatten({k: v for k, v in table.items() if k not in RANDOM_SETTINGS}, "random")
    ranges = {
        name: check_pair(f"[random] {name}", value, strict=True) for name, value in flat.items()
    }
    if not table:
        return {}, 1, 0
    if not ranges:
        raise ParameterError("[random] has no ranges NAME = [lo, hi]")
    if "samples" not in settings:
        raise ParameterError("[random] samples (the number of random samples) is missing")
    samples = check_integer("[random] samples", settings["samples"])
    return ranges, samples, check_integer("[random] seed", settings.get("seed", 0), 0)


def _check_disjoint(
    base: Mapping[str, Any], grid: Mapping[str, Any], ranges: Mapping[str, Any]
) -> None:
    """Each field is set in one table only (else which value wins is a guess)."""
    tables = (("base", base), ("grid", grid), ("random", ranges))
    for (a, first), (b, second) in itertools.combinations(tables, 2):
        both = [name for name in first if name in second]
        if both:
            raise ParameterError(f"{both[0]} is set in both [{a}] and [{b}]")


def _points(
    grid: dict[str, list], ranges: dict[str, tuple[float, float]], samples: int, seed: int
) -> list[tuple[int, dict[str, Any]]]:
    """(sample index, point) of every episode, samples outermost."""
    size = samples * math.prod(len(v) for v in grid.values())
    if size > MAX_EPISODES:
        raise ParameterError(
            f"the study has {size} episodes; at most {MAX_EPISODES} "
            "are allowed (check [random] samples and the [grid] lists)"
        )
    draws = latin_hypercube(ranges, samples, seed) if ranges else [{}]
    combos = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    return [(i, {**draw, **combo}) for i, draw in enumerate(draws) for combo in combos]


def latin_hypercube(
    ranges: Mapping[str, tuple[float, float]], samples: int, seed: int
) -> list[dict[str, float]]:
    """``samples`` points of a Latin hypercube over ``ranges`` (one column
    per range, in their order), seeded: the same arguments give the same
    points on every machine."""
    from scipy.stats import qmc  # here: scipy.stats takes 0.5 s, only [random] needs it

    unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(samples)
    lo, hi = zip(*ranges.values(), strict=True)
    scaled = qmc.scale(unit, lo, hi)
    return [{name: float(v) for name, v in zip(ranges, row, strict=True)} for row in scaled]


def _episodes(
    base: Mapping[str, Any], points: list[tuple[int, dict[str, Any]]], progress: bool = False
) -> tuple[Episode, ...]:
    """The distinct runs of ``points`` on top of ``base``: every RunSpec is
    built and checked (:func:`check_spec`) here, so a bad value fails before
    anything runs."""
    episodes: dict[str, Episode] = {}
    bar = tqdm(
        points,
        desc="building episodes",
        unit="episode",
        file=sys.stderr,
        disable=not (progress and sys.stderr.isatty()),
        delay=PROGRESS_DELAY,
        dynamic_ncols=True,
    )
    with bar:
        for sample, point in bar:
            try:
                spec = make_spec(**{**base, **point})
                if spec.key not in episodes:
                    check_spec(spec)
            except ParameterError as exc:
                where = ", ".join(f"{k}={v!r}" for k, v in point.items())
                raise ParameterError(
                    f"episode ({where}): {exc}" if where else f"[base] {exc}"
                ) from None
            if spec.key not in episodes:
                episodes[spec.key] = Episode(len(episodes), sample, point, spec)
    return tuple(episodes.values())


def check_spec(spec: RunSpec) -> None:
    """The one check every episode of a study passes before anything runs:
    a ParameterError for what ``mjsat run`` would refuse
    (:func:`mjsat.experiment.check`, and the run's time and memory budget,
    :func:`mjsat.budget.check_budget`)."""
    from mjsat import budget, experiment  # here: they import the simulators; readers never do
    from mjsat.scenarios import Scenario

    world = Scenario.from_spec(spec)
    experiment.check(spec, world)
    budget.check_budget(spec, world)
