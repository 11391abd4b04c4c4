"""rerun recordings of runs, the validation and the table, with blueprints.

Every run is logged under ``/<plant>/<controller>/<scenario>`` (the
validation uses its own labels, e.g. ``/flexcomp/none/nominal``) on the
``sim_time`` timeline, with the columnar API (one ``send_columns`` call per
entity, so a 3000-step run logs in milliseconds):

- ``hub_angle``, ``tip_angle``, ``reference`` [rad], ``tip_deflection`` [m],
  ``torque`` [N·m]: scalar series;
- ``beam``: the appendage as one line strip per step, in the inertial frame;
- ``hub``: a transform rotating about z by the hub angle, carrying a box and
  an arrow along the body x axis (static);
- ``info``: parameters, settings and metrics as a static markdown document.

Every blueprint opens on the whole run: each time-series view's x axis is
fixed on the runs' span (the viewer's default follows the time cursor and
shows only a recent window), each 3D view's camera on the box the appendage
sweeps, over a GRID_SPACING grid (:class:`ViewFrame`).

Runs meant to be compared go in one recording (one ``.rrd`` file), since
rerun overlays only entities of the same recording.  Each function here
writes through its own :class:`rerun.RecordingStream`, never the global one,
and never spawns a viewer: open the file with ``rerun FILE.rrd``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import uuid
from collections.abc import Iterable, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjsat import metrics
from mjsat.errors import DataError, ParameterError
from mjsat.trajectory import Trajectory

APPLICATION_ID = "mjsat"
TIMELINE = "sim_time"
#: Scalar series logged per run: entity name → (trajectory field, legend text).
SCALARS = {
    "hub_angle": "hub angle [rad]",
    "tip_angle": "tip angle [rad]",
    "reference": "reference [rad]",
    "tip_deflection": "tip deflection [m]",
    "torque": "torque [N·m]",
}
#: Line-strip radius of the appendage in the 3D views [m].
BEAM_RADIUS = 0.03
#: Half sizes of the box drawn for the hub [m] (for looks only).
HUB_HALF_SIZES = (0.4, 0.4, 0.15)
#: Spacing of the grid drawn under the appendage in the 3D views [m].
GRID_SPACING = 1.0
#: Its colour, RGBA: darker than the viewer's default, so the scale shows.
GRID_COLOR = (110, 110, 110, 110)
#: Direction from the centre of the scene to the 3D views' camera: above it,
#: a little towards -y (the plane of motion seen almost face on, so the
#: appendage's bending shows).
EYE_DIRECTION = (0.0, -0.35, 1.0)
#: Angle off the camera's axis of the scene's farthest corners [deg]: a
#: little under half the viewer's vertical field of view (about 55-60°, as
#: measured on the web viewer), so the whole scene fits in a square view.
EYE_HALF_ANGLE = 24.0
#: One colour per run, in order (tab10), as RGB.
PALETTE = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
)
REFERENCE_COLOR = (128, 128, 128)
_PART = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclasses.dataclass(frozen=True)
class _Run:
    """A trajectory with where and how it is drawn."""

    root: str  # entity path, e.g. "/fe/deepc/nominal"
    traj: Trajectory
    label: str  # legend text, e.g. "fe/deepc"
    color: tuple[int, int, int]


def run_root(settings: dict, label: str | None = None) -> str:
    """The entity path of a run: ``/<plant>/<controller>/<scenario>``, with
    ``label`` in place of the plant when given (controller defaults to
    ``none``, scenario to ``nominal``)."""
    parts = (
        label if label is not None else settings.get("plant", "plant"),
        settings.get("controller", "none"),
        settings.get("scenario", "nominal"),
    )
    for part in parts:
        if not isinstance(part, str) or not _PART.match(part):
            raise ParameterError(
                f"entity path part {part!r} must be a non-empty name of "
                "letters, digits, '_', '-' or '.'"
            )
    return "/" + "/".join(parts)


def _check(traj: Trajectory) -> int:
    """Number of steps K of ``traj``, or a DataError if it cannot be logged."""
    K = len(traj)
    if K == 0:
        raise DataError("cannot record an empty trajectory (0 control steps)")
    for name in SCALARS:
        shape = np.shape(getattr(traj, name))
        if shape != (K,):
            raise DataError(f"trajectory field {name!r} has shape {shape}, expected ({K},)")
    shape = np.shape(traj.beam_points)
    if len(shape) != 3 or shape[0] != K or shape[2] != 3 or shape[1] < 2:
        raise DataError(f"trajectory beam_points has shape {shape}, expected ({K}, n>=2, 3)")
    return K


def _markdown(run: _Run) -> str:
    """Parameters, settings and metrics of a run as a markdown document."""

    def table(title: str, mapping: dict) -> list[str]:
        rows = [f"## {title}", "", "| name | value |", "| --- | --- |"]
        for key, value in mapping.items():
            text = f"{value:.6g}" if isinstance(value, float) else json.dumps(value)
            rows.append(f"| {key} | {text.replace('|', '/')} |")
        return rows + [""]

    lines = [f"# {run.root.strip('/')}", ""]
    lines += table("Metrics", metrics.summary(run.traj))
    lines += table("Settings", dict(run.traj.settings))
    lines += table("Parameters", run.traj.params.to_dict())
    return "\n".join(lines)


def _lighter(color: tuple[int, int, int], amount: float = 0.45) -> tuple[int, int, int]:
    """``color`` mixed with white (the hub angle next to the tip angle)."""
    r, g, b = (int(round(c + (255 - c) * amount)) for c in color)
    return r, g, b


def _log_run(rec: rr.RecordingStream, run: _Run) -> None:
    """Log one run under ``run.root`` with one send_columns call per entity."""
    traj, root = run.traj, run.root
    K = _check(traj)
    index = [rr.TimeColumn(TIMELINE, duration=np.asarray(traj.time, dtype=np.float64))]
    colors = {"hub_angle": _lighter(run.color), "reference": REFERENCE_COLOR}
    for name, legend in SCALARS.items():
        path = f"{root}/{name}"
        rec.log(
            path,
            rr.SeriesLines(colors=[colors.get(name, run.color)], names=f"{run.label} {legend}"),
            static=True,
        )
        rec.send_columns(
            path,
            indexes=index,
            columns=rr.Scalars.columns(scalars=np.asarray(getattr(traj, name), dtype=np.float64)),
        )
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        f"{root}/beam",
        rr.LineStrips3D.from_fields(radii=[BEAM_RADIUS], colors=[run.color]),
        static=True,
    )
    # A (K, n, 3) array is K strips; the default unit partition gives one
    # strip per row, i.e. per control step.
    rec.send_columns(
        f"{root}/beam",
        indexes=index,
        columns=rr.LineStrips3D.columns(strips=np.asarray(traj.beam_points, dtype=np.float32)),
    )
    half = 0.5 * np.asarray(traj.hub_angle, dtype=np.float64)
    quaternion = np.zeros((K, 4))  # (x, y, z, w): a rotation about z
    quaternion[:, 2], quaternion[:, 3] = np.sin(half), np.cos(half)
    rec.send_columns(
        f"{root}/hub", indexes=index, columns=rr.Transform3D.columns(quaternion=quaternion)
    )
    rec.log(
        f"{root}/hub/body",
        rr.Boxes3D(half_sizes=[HUB_HALF_SIZES], colors=[_lighter(run.color, 0.6)]),
        static=True,
    )
    rec.log(
        f"{root}/hub/x_axis",
        rr.Arrows3D(vectors=[(2 * HUB_HALF_SIZES[0], 0, 0)], colors=[run.color]),
        static=True,
    )
    rec.log(
        f"{root}/info",
        rr.TextDocument(_markdown(run), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def _save(path: str | os.PathLike, blueprint: rrb.Blueprint, runs: Sequence[_Run]) -> None:
    """Write ``runs`` and ``blueprint`` to ``path`` as one recording."""
    roots = [run.root for run in runs]
    duplicates = sorted({r for r in roots if roots.count(r) > 1})
    if duplicates:
        raise ParameterError(
            f"several runs share the entity paths {duplicates}; "
            "give each run a distinct plant/controller/scenario"
        )
    for run in runs:
        _check(run.traj)  # before the file is opened: no half-written file
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    try:
        rec.save(os.fspath(path), default_blueprint=blueprint)
        for run in runs:
            _log_run(rec, run)
        rec.flush()
    finally:
        rec.disconnect()


# --- blueprints -------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ViewFrame:
    """What every view opens on: the time span of the runs [s] and the box
    the appendage sweeps [m] (corners ``low``, ``high``), so no view starts
    on a recent window of the plots or a close-up of the hub."""

    start: float
    end: float
    low: tuple[float, float, float]
    high: tuple[float, float, float]


def view_frame(trajectories: Sequence[Trajectory]) -> ViewFrame:
    """The span of every run, from its first sample to one control step past
    its last (the torque is held over that step), and the box of every
    beam point at every step."""
    starts, ends, lows, highs = [], [], [], []
    for traj in trajectories:
        _check(traj)
        time = np.asarray(traj.time, dtype=np.float64)
        step = time[-1] - time[-2] if len(time) > 1 else 0.0
        starts.append(time[0])
        ends.append(time[-1] + step)
        points = np.asarray(traj.beam_points, dtype=np.float64).reshape(-1, 3)
        lows.append(points.min(axis=0))
        highs.append(points.max(axis=0))
    (x0, y0, z0), (x1, y1, z1) = np.min(lows, axis=0), np.max(highs, axis=0)
    return ViewFrame(
        float(min(starts)),
        float(max(ends)),
        (float(x0), float(y0), float(z0)),
        (float(x1), float(y1), float(z1)),
    )


def _time_axis(frame: ViewFrame) -> rrb.TimeAxis:
    """An x axis fixed on the whole run (the viewer's default follows the
    time cursor and shows only a recent window)."""
    return rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=frame.start),
            end=rrb.TimeRangeBoundary.absolute(seconds=frame.end),
        )
    )


def _plots(
    roots: Sequence[str],
    names: Iterable[str],
    title: str,
    frame: ViewFrame,
    legend: rrb.Corner2D = rrb.Corner2D.RightBottom,
) -> rrb.TimeSeriesView:
    """A time-series view overlaying ``names`` of every run in ``roots``,
    over the whole run, the legend in the ``legend`` corner (where a slew's
    curves, settled near their final value, leave room)."""
    return rrb.TimeSeriesView(
        name=title,
        origin="/",
        contents=[f"{r}/{n}" for r in roots for n in names],
        axis_x=_time_axis(frame),
        plot_legend=rrb.PlotLegend(corner=legend),
    )


def _quantity_plots(
    roots: Sequence[str], frame: ViewFrame, prefix: str = ""
) -> list[rrb.TimeSeriesView]:
    """Angle, torque and deflection plots overlaying the runs in ``roots``."""
    return [
        _plots(roots, ("tip_angle", "hub_angle", "reference"), f"{prefix}angle [rad]", frame),
        _plots(roots, ("torque",), f"{prefix}torque [N·m]", frame),
        _plots(roots, ("tip_deflection",), f"{prefix}tip deflection [m]", frame),
    ]


def _eye(frame: ViewFrame) -> rrb.EyeControls3D:
    """A camera above the box swept by the appendage and the hub, tilted
    towards it from the -y side, far enough back that the box's corners are
    about EYE_HALF_ANGLE off its axis (in the run's frame: the hub at the
    origin, z up, motion in the x-y plane)."""
    hub = np.asarray(HUB_HALF_SIZES[:2] + (0.0,))
    low = np.minimum(np.asarray(frame.low), -hub)
    high = np.maximum(np.asarray(frame.high), hub)
    center = 0.5 * (low + high)
    distance = 0.5 * float(np.linalg.norm(high - low)) / np.tan(np.radians(EYE_HALF_ANGLE))
    direction = np.asarray(EYE_DIRECTION) / np.linalg.norm(EYE_DIRECTION)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=center + distance * direction,
        look_target=center,
        eye_up=(0.0, 0.0, 1.0),
    )


def _beam_view(root: str, frame: ViewFrame, name: str | None = None) -> rrb.Spatial3DView:
    """The hub and appendage of one run, over a 1 m grid in the plane of motion."""
    return rrb.Spatial3DView(
        name=name or f"{root.strip('/')} appendage",
        origin=root,
        contents=[f"{root}/beam", f"{root}/hub/**"],
        eye_controls=_eye(frame),
        line_grid=rrb.LineGrid3D(visible=True, spacing=GRID_SPACING, color=GRID_COLOR),
    )


def run_blueprint(root: str, frame: ViewFrame) -> rrb.Blueprint:
    """Plots of one run beside its 3D view and its info document."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*_quantity_plots([root], frame)),
            rrb.Vertical(
                _beam_view(root, frame),
                rrb.TextDocumentView(name="info", origin=f"{root}/info"),
                row_shares=[2, 1],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def validate_blueprint(roots: Sequence[str], frame: ViewFrame) -> rrb.Blueprint:
    """The runs overlaid in the same plots, their 3D views side by side."""
    return rrb.Blueprint(
        rrb.Vertical(
            # Free responses fill the bottom right: the legends go top left.
            rrb.Grid(
                *(
                    _plots(roots, (name,), SCALARS[name], frame, rrb.Corner2D.LeftTop)
                    for name in ("hub_angle", "tip_deflection", "tip_angle", "torque")
                ),
                grid_columns=2,
            ),
            rrb.Horizontal(*(_beam_view(r, frame) for r in roots)),
            rrb.Horizontal(
                *(
                    rrb.TextDocumentView(name=f"{r.strip('/')} info", origin=f"{r}/info")
                    for r in roots
                )
            ),
            row_shares=[3, 2, 1],
        ),
        collapse_panels=True,
    )


def _table_cell(plant: str, controller: str, root: str, frame: ViewFrame) -> rrb.Horizontal:
    """One run of the table: its angle and torque plots beside its 3D view
    (beside, not below: a wide, flat 3D view would show the beam tiny)."""
    return rrb.Horizontal(
        rrb.Vertical(
            _plots([root], ("tip_angle", "reference"), f"{plant}/{controller} angle", frame),
            _plots([root], ("torque",), f"{plant}/{controller} torque", frame),
        ),
        _beam_view(root, frame, f"{plant}/{controller} appendage"),
        column_shares=[3, 2],
        name=f"{plant}/{controller}",
    )


def table_blueprint(runs: Sequence[tuple[str, str, str]], frame: ViewFrame) -> rrb.Blueprint:
    """One tab per scenario: a grid of plant × controller (each cell the
    run's angle and torque plots and its 3D view), and per plant the
    controllers overlaid.  ``runs`` are (plant, controller, scenario)."""
    plants = list(dict.fromkeys(p for p, _, _ in runs))
    controllers = list(dict.fromkeys(c for _, c, _ in runs))
    scenarios = list(dict.fromkeys(s for _, _, s in runs))
    tabs = []
    for scenario in scenarios:
        cells: list[rrb.Container | rrb.View] = []
        for plant in plants:
            for controller in controllers:
                root = f"/{plant}/{controller}/{scenario}"
                if (plant, controller, scenario) not in runs:
                    cells.append(
                        rrb.TextDocumentView(
                            name=f"{plant}/{controller}: no run", origin=f"{root}/info"
                        )
                    )
                    continue
                cells.append(_table_cell(plant, controller, root, frame))
        overlays = []
        for plant in plants:
            roots = [
                f"/{plant}/{c}/{scenario}" for c in controllers if (plant, c, scenario) in runs
            ]
            overlays.append(
                rrb.Vertical(
                    *_quantity_plots(roots, frame, prefix=f"{plant}: "),
                    name=f"{plant}: {' vs '.join(controllers)}",
                )
            )
        tabs.append(
            rrb.Vertical(
                rrb.Grid(*cells, grid_columns=len(controllers), name="plant × controller"),
                rrb.Horizontal(*overlays, name="overlays per plant"),
                row_shares=[3, 2],
                name=scenario,
            )
        )
    return rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=True)


# --- public entry points ----------------------------------------------------


def record_run(traj: Trajectory, path: str | os.PathLike) -> None:
    """Write one run to the rerun file ``path`` (``.rrd``) with the ``run``
    blueprint (plots and 3D view)."""
    root = run_root(traj.settings)
    run = _Run(root, traj, traj.settings.get("controller", "none"), PALETTE[0])
    _save(path, run_blueprint(root, view_frame([traj])), [run])


def record_validation(trajectories: dict[str, Trajectory], path: str | os.PathLike) -> None:
    """Write the validation runs (``{label: trajectory}``, e.g. ``fe``,
    ``mujoco``, ``flexcomp``) to ``path`` as one recording, under
    ``/<label>/<controller>/<scenario>``, with the ``validate`` blueprint:
    overlaid in the same plots, side by side in 3D."""
    if not trajectories:
        raise ParameterError("record_validation needs at least one trajectory")
    runs = [
        _Run(run_root(traj.settings, label), traj, label, PALETTE[i % len(PALETTE)])
        for i, (label, traj) in enumerate(trajectories.items())
    ]
    _save(
        path,
        validate_blueprint([run.root for run in runs], view_frame([run.traj for run in runs])),
        runs,
    )


def record_table(trajectories: list[Trajectory], path: str | os.PathLike) -> None:
    """Write the table's runs (settings with ``plant``, ``controller``,
    ``scenario``) to ``path`` as one recording with the ``table`` blueprint.

    Colours follow the controller, so a controller looks the same in every
    cell and the overlays tell the controllers apart."""
    if not trajectories:
        raise ParameterError("record_table needs at least one trajectory")
    keys = []
    for traj in trajectories:
        missing = [k for k in ("plant", "controller", "scenario") if k not in traj.settings]
        if missing:
            raise ParameterError(
                f"table trajectory settings lack {missing}: {sorted(traj.settings)}"
            )
        keys.append(tuple(traj.settings[k] for k in ("plant", "controller", "scenario")))
    controllers = list(dict.fromkeys(c for _, c, _ in keys))
    runs = [
        _Run(
            run_root(traj.settings),
            traj,
            f"{plant}/{controller}",
            PALETTE[controllers.index(controller) % len(PALETTE)],
        )
        for traj, (plant, controller, _) in zip(trajectories, keys, strict=True)
    ]
    _save(path, table_blueprint(keys, view_frame(trajectories)), runs)
