"""``mjsat evaluate`` and ``mjsat leaderboard``: a controller and the
built-in baselines on the shipped tracks, into one results folder.

Every (track, plant, controller) is a sweep study with its own store under
``OUT/runs/TRACK@VERSION/PLANT/LABEL-HASH/`` (HASH: the study's, which
covers every episode's key, hence the controller's config and a plug-in's
version), and all of them run through one engine call: one pool of
workers, or one Ray session.  So a second controller evaluated into the
same folder reuses every baseline row, an interrupted evaluation resumes,
and ``--engine ray`` runs it unchanged.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Sequence
from typing import Any

from mjsat import __version__
from mjsat.errors import ParameterError, check_choice
from mjsat.evaluate import card as cards
from mjsat.evaluate import scoring, tracks
from mjsat.plugins import BUILTIN, resolve
from mjsat.spec import PLANTS, read_spec_file
from mjsat.sweep import driver, specfile
from mjsat.sweep.store import Store

#: The baselines every scorecard shows beside the candidate: mjsat's own controllers.
BASELINES = tuple(BUILTIN)
#: What a controller file (``mjsat evaluate FILE.json``) may set.
CONTROLLER_FIELDS = ("controller", "config", "data", "preset")


@dataclasses.dataclass(frozen=True)
class Entrant:
    """A controller to evaluate: its label and its spec fields (flat names,
    as a sweep's [base] takes them)."""

    label: str
    fields: dict[str, Any]


def entrant(argument: str, label: str | None = None) -> Entrant:
    """The controller ``argument`` names: a registered name,
    ``package.module:factory``, or a JSON file of spec fields (``controller``,
    ``config``, ``data``, ``preset``), labelled ``label`` (default: the name,
    or the file's stem)."""
    if argument.endswith(".json") or os.path.sep in argument and os.path.exists(argument):
        data = read_spec_file(argument, "controller file")
        for key in data:
            check_choice(f"controller file {argument!r}: field", key, CONTROLLER_FIELDS)
        if "controller" not in data:
            raise ParameterError(f"controller file {argument!r} names no controller")
        fields: dict[str, Any] = {"controller": data["controller"]}
        for table in ("config", "data"):
            if table in data:
                if not isinstance(data[table], dict):
                    raise ParameterError(f"controller file {argument!r}: {table} must be an object")
                fields.update({f"{table}.{k}": v for k, v in data[table].items()})
        if "preset" in data:
            fields["preset"] = data["preset"]
        default = os.path.basename(argument).removesuffix(".json")
    else:
        fields, default = {"controller": argument}, argument
    name = label or default
    if not re.fullmatch(r"[\w.:+-]{1,64}", name):
        raise ParameterError(
            f"controller label {name!r} must be 1-64 letters, digits or . : + - _ (use --label)"
        )
    return Entrant(name, fields)


def plan(
    track: tracks.Track, plants: Sequence[str], entrants: Sequence[Entrant], out: str
) -> list[tuple[Entrant, str, specfile.Study, str]]:
    """(entrant, plant, study, store folder) of every entrant on ``track``'s
    plants among ``plants``."""
    items = []
    for plant in track.plants:
        if plant not in plants:
            continue
        for who in entrants:
            study = track.study(plant, who.fields)
            slug = who.label.replace(":", "_") + "-" + study.hash[:8]
            folder = os.path.join(out, "runs", track.label, plant, slug)
            items.append((who, plant, study, folder))
    return items


def evaluate(
    controller: str | None,
    track_names: Sequence[str] = ("quick",),
    plants: Sequence[str] = PLANTS,
    out: str = "out/evaluate",
    baselines: Sequence[str] = BASELINES,
    label: str | None = None,
    extra: Sequence[str] = (),
    launch: driver.Launch | None = None,
) -> dict[str, Any]:
    """Evaluate ``controller`` (see :func:`entrant`; None: the baselines
    alone, as the leaderboard does) with ``baselines`` on the tracks, into
    folder ``out``, as ``launch`` says (:class:`mjsat.sweep.driver.Launch`),
    and write its scorecard there.

    Returns ``controller``, ``tracks``, ``plants``, ``episodes``, ``ran``,
    ``reused`` and ``failed`` (over every study, as ``sweep`` counts them),
    ``baselines`` (the same counts for the baselines' studies alone),
    ``gate`` (``passed``, ``reasons``), ``out`` and ``scorecard`` (the paths
    written).
    """
    for name in plants:
        check_choice("plant", name, PLANTS)
    chosen = [tracks.load(name) for name in dict.fromkeys(track_names)]
    candidate = entrant(controller, label) if controller is not None else None
    others = [entrant(path) for path in extra]
    pool = [Entrant(name, {"controller": name}) for name in baselines]
    everyone: list[Entrant] = []
    for who in ([candidate] if candidate else []) + others + pool:
        # one controller given twice (a built-in evaluated as it is is that baseline): one row
        if all(who.fields != e.fields for e in everyone):
            everyone.append(who)
    if len({e.label for e in everyone}) != len(everyone):
        labels = [e.label for e in everyone]
        twice = next(x for x in labels if labels.count(x) > 1)
        raise ParameterError(f"two controllers are labelled {twice!r}: give one a --label")
    items = [item for t in chosen for item in plan(t, plants, everyone, out)]
    if not items:
        raise ParameterError(
            f"no track of {', '.join(track_names)} runs on --plants {','.join(plants)}"
        )
    unique = _unique(items)
    longest_first = sorted(unique.values(), key=lambda pair: -_expected_cost(pair[0]))
    plans = [(study, folder, f"track {study.name}") for study, folder in longest_first]
    results = driver.run_studies(plans, launch)
    by_folder = {folder: r for (_, folder), r in zip(longest_first, results, strict=True)}
    card = scorecard(chosen, items, candidate)
    written = cards.write(card, out, cards.figures(card))
    return _summary(card, candidate, items, by_folder, written, plants, out)


#: Rough relative cost of a simulated second, for the order studies start in:
#: a MuJoCo step against an FE step, and a controller that collects data first.
MUJOCO_COST, DATA_COST = 5.0, 3.0


def _expected_cost(study: specfile.Study) -> float:
    """A rough cost of running ``study`` (simulated seconds, weighted), so
    that the longest studies start first: a pool of workers then ends with
    short episodes rather than one long one (longest-processing-time order)."""
    total = 0.0
    for e in study.episodes:
        weight = MUJOCO_COST if e.spec.plant == "mujoco" else 1.0
        if resolve(e.spec.controller).uses_data:
            weight *= DATA_COST
        total += weight * e.spec.duration
    return total


def _unique(items: list) -> dict[str, tuple[specfile.Study, str]]:
    """The studies to run, one per store folder (a candidate that is a
    baseline with its own config is one study)."""
    unique: dict[str, tuple[specfile.Study, str]] = {}
    for _, _, study, folder in items:
        unique.setdefault(folder, (study, folder))
    return unique


def scorecard(
    chosen: list[tracks.Track],
    items: list[tuple[Entrant, str, specfile.Study, str]],
    candidate: Entrant | None,
) -> dict[str, Any]:
    """The card (see :mod:`mjsat.evaluate.card`) of the stored rows."""
    by_track = {t.label: t for t in chosen}
    rows: list[dict[str, Any]] = []
    reasons: list[str] = []
    candidate_rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for who, plant, study, folder in items:
        track = by_track[study.name.split("/")[0]]
        stored = _stored(folder)
        is_candidate = candidate is not None and who.label == candidate.label
        row = {
            "track": track.name,
            "version": track.version,
            "track_hash": track.hash,
            "plant": plant,
            "controller": who.label,
            "role": "candidate" if is_candidate or candidate is None else "baseline",
            **scoring.score_rows(stored),
            # the candidate's paired wins against this row's controller (baselines only)
            "pairs": None,
            "win_rate_pct": None,
            "win_lo_pct": None,
            "win_hi_pct": None,
        }
        if is_candidate:
            candidate_rows[(track.label, plant)] = stored
            reasons += [f"{track.label} on {plant}: {r}" for r in scoring.gate(row)]
        elif candidate is not None:
            mine = candidate_rows.get((track.label, plant))
            if mine is not None:
                wins = scoring.paired_wins(mine, stored, track.score)
                lo, hi = wins["win_rate_ci"] or (None, None)
                row.update(
                    pairs=wins["pairs"],
                    win_rate_pct=_pct(wins["win_rate"]),
                    win_lo_pct=_pct(lo),
                    win_hi_pct=_pct(hi),
                )
        rows.append(row)
    return {
        "schema": cards.SCHEMA,
        "mjsat_version": __version__,
        "controller": candidate.label if candidate else "baselines",
        "controller_fields": candidate.fields if candidate else None,
        "rule": "mjsat.evaluate.scoring (docs/guides/scoring.md)",
        "tracks": [
            {
                "name": t.name,
                "version": t.version,
                "hash": t.hash,
                "score": t.score,
                "description": t.description,
            }
            for t in chosen
        ],
        "gate": {"passed": not reasons, "reasons": reasons},
        "rows": rows,
    }


def _stored(folder: str) -> list[dict[str, Any]]:
    """Every stored row of one study, with its diagnostics."""
    with Store(folder) as store:
        return store.rows()


def _pct(value: float | None) -> float | None:
    return None if value is None else 100.0 * value


def _summary(card, candidate, items, results, written, plants, out) -> dict[str, Any]:
    """What ``mjsat evaluate --json`` prints."""
    counts = {"episodes": 0, "ran": 0, "reused": 0, "failed": 0}
    base = dict(counts)
    seen = set()
    for who, _, _, folder in items:
        if folder in seen:
            continue
        seen.add(folder)
        result = results[folder]
        for key in counts:
            counts[key] += result[key]
            if candidate is None or who.label != candidate.label:
                base[key] += result[key]
    return {
        "controller": card["controller"],
        "tracks": [f"{t['name']}@{t['version']}" for t in card["tracks"]],
        "plants": [p for p in plants if any(item[1] == p for item in items)],
        **counts,
        "baselines": base,
        "gate": card["gate"],
        "out": out,
        "scorecard": written,
    }
