"""Tracks: named, versioned, frozen sets of episodes shipped with mjsat.

A track is a sweep spec file (:mod:`mjsat.sweep.specfile`) in
``mjsat/tracks/NAME.toml`` with one more table, ``[track]``, and optionally
a list of episodes, ``[[episode]]``::

    [track]
    name = "limits"          # the file's stem
    version = 1              # a new version for every change of what runs
    description = "..."
    plants = ["fe", "mujoco"]
    samples = { mujoco = 20 } # optional: a plant runs the first N random samples
    score = "tracking"       # or "vibration": which metric ranks (mjsat.evaluate.scoring)

    [base] ...  [grid] ...  [random] ...   # as in a sweep file, without plant or controller

    [[episode]]              # optional: explicit points, each on top of [base]
    scenario = "saturation"

The episodes of a track on one plant are, for each ``[[episode]]`` point
(or the one empty point), the sweep episodes of [base] with the point, the
plant and the controller set on top (random samples outermost).  Every
result carries the track's name, version and :attr:`Track.hash`, the hash
of what the file runs; ``tests/data/tracks.json`` records the hash of every
shipped version, so that a changed track without a new version fails the
tests.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import tomllib
from collections.abc import Mapping
from typing import Any

from mjsat.errors import ParameterError, check_choice, check_integer, choice_error
from mjsat.spec import PLANTS, canonical_json
from mjsat.sweep import specfile

#: The shipped tracks, cheapest first.
TRACKS = ("quick", "paper", "limits", "vibration", "robustness")
#: What ranks a track's controllers: the paper's cost, or the residual
#: vibration (:mod:`mjsat.evaluate.scoring`).
SCORES = ("tracking", "vibration")
TRACK_KEYS = ("name", "version", "description", "plants", "samples", "score")
#: Fields a track leaves to the evaluation (the plant comes from ``plants``).
RESERVED = ("plant", "controller", "config", "data", "preset")


@dataclasses.dataclass(frozen=True)
class Track:
    """A parsed track file.

    Attributes:
        name: The track's name.
        version: Its version (an integer >= 1).
        description: One line.
        plants: The plants it runs on.
        samples: Per plant, how many of the random samples it runs (all if
            absent).
        score: ``tracking`` or ``vibration`` (:data:`SCORES`).
        data: The file's tables, without ``[track]``.
        text: The file's text.
    """

    name: str
    version: int
    description: str
    plants: tuple[str, ...]
    samples: dict[str, int]
    score: str
    data: dict[str, Any]
    text: str

    @property
    def hash(self) -> str:
        """sha256 (16 hex digits) of what the track runs: its tables and
        settings as canonical JSON (comments and layout do not count)."""
        payload = {"data": self.data, "plants": self.plants, "samples": self.samples}
        return hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:16]

    @property
    def label(self) -> str:
        """``name@version``, as results name the track."""
        return f"{self.name}@{self.version}"

    def study(self, plant: str, fields: Mapping[str, Any]) -> specfile.Study:
        """The episodes of this track on ``plant`` for the controller
        ``fields`` (flat names: ``controller``, ``config.NAME``, ``data.NAME``,
        ``preset``), as a sweep study."""
        check_choice(f"plant of track {self.name!r}", plant, self.plants)
        points = self.data.get("episode", [{}])
        episodes: dict[str, specfile.Episode] = {}
        base_table = self.data.get("base", {})
        limit = self.samples.get(plant)
        for number, point in enumerate(points):
            tables = {k: v for k, v in self.data.items() if k != "episode"}
            tables["base"] = {**base_table, **point, "plant": plant}
            try:
                part = specfile.parse(
                    tables, text=self.text, default_name=self.name, overrides=fields
                )
            except ParameterError as exc:
                where = f" [[episode]] {number + 1}" if "episode" in self.data else ""
                raise ParameterError(f"track {self.name!r}{where}: {exc}") from None
            for e in part.episodes:
                if (limit is None or e.sample < limit) and e.key not in episodes:
                    point_of = {**point, **e.point}
                    episodes[e.key] = dataclasses.replace(e, index=len(episodes), point=point_of)
        return specfile.Study(
            name=f"{self.label}/{plant}",
            text=self.text,
            base={**base_table, **dict(fields), "plant": plant},
            grid=dict(self.data.get("grid", {})),
            ranges={},
            episodes=tuple(episodes.values()),
        )


def load(name: str) -> Track:
    """The shipped track ``name`` (:data:`TRACKS`)."""
    check_choice("track", name, TRACKS)
    resource = importlib.resources.files("mjsat") / "tracks" / f"{name}.toml"
    return parse(resource.read_text(encoding="utf-8"), name)


def parse(text: str, stem: str) -> Track:
    """The track in TOML ``text`` (from a file named ``stem``.toml); a
    ParameterError names what is wrong."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"track {stem!r} is not valid TOML: {exc}") from None
    head = data.pop("track", None)
    if not isinstance(head, dict):
        raise ParameterError(f"track {stem!r} has no [track] table")
    for key in head:
        if key not in TRACK_KEYS:
            raise choice_error(f"track {stem!r}: [track] key", key, TRACK_KEYS)
    name, version = head.get("name"), head.get("version")
    if name != stem:
        raise ParameterError(f"track {stem!r}: [track] name={name!r} must be the file's stem")
    version = check_integer(f"track {stem!r}: [track] version", version)
    plants = tuple(head.get("plants", PLANTS))
    for plant in plants:
        check_choice(f"track {stem!r}: plant", plant, PLANTS)
    samples = dict(head.get("samples", {}))
    for plant, count in samples.items():
        check_choice(f"track {stem!r}: samples plant", plant, plants)
        check_integer(f"track {stem!r}: samples.{plant}", count)
    score = head.get("score", "tracking")
    check_choice(f"track {stem!r}: score", score, SCORES)
    _check_reserved(stem, data)
    return Track(
        name=name,
        version=version,
        description=str(head.get("description", "")),
        plants=plants,
        samples=samples,
        score=score,
        data=data,
        text=text,
    )


def _check_reserved(stem: str, data: Mapping[str, Any]) -> None:
    """A track sets no controller and no plant: the evaluation does."""
    tables = [data.get("base", {}), data.get("grid", {}), data.get("random", {})]
    tables += list(data.get("episode", []))
    for table in tables:
        for key in table:
            if key in RESERVED:
                raise ParameterError(
                    f"track {stem!r} sets {key!r}: the evaluation sets it "
                    "(the plant from [track] plants)"
                )
