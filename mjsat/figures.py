"""PNG figures of the paper's kind (its Figs. 2–9), drawn with matplotlib.

- Fig. 2 ``fig2_free_response.png``: hub and tip angle and tip deflection
  after a 5 N·m impulse at the hub, no control;
- Fig. 3 ``fig3_free_deformation.png``: the appendage's deflection y(x, t)
  in the body frame over time, as a heat map;
- Figs. 4, 6, 8 ``fig{4,6,8}_<scenario>_comparison.png``: tip angle, torque
  and tip deflection, Lyapunov vs DeePC, per scenario (nominal,
  uncertainty, noise);
- Figs. 5, 7, 9 ``fig{5,7,9}_<scenario>_deformation.png``: y(x, t) of both;
- ``overview.png``: a four-panel summary for the README.

matplotlib is the optional ``plot`` extra: it is imported only inside the
functions, and a missing matplotlib raises :class:`MissingExtraError` with a
one-line install hint.  Figures are drawn on :class:`matplotlib.figure.Figure`
objects with the Agg canvas, never through pyplot's global state, so no
display is ever needed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from mjsat import experiment
from mjsat.errors import MissingExtraError, ParameterError
from mjsat.modal import frequencies
from mjsat.params import Params
from mjsat.spec import make_spec
from mjsat.trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

INSTALL_HINT = "install the plot extra: pip install 'mjsat[plot]'"
#: The paper's free-response impulse [N·m], held for one control period.
IMPULSE = 5.0
#: Scenarios in the paper's order, with the figure numbers of their
#: (comparison, deformation) figures.
SCENARIO_FIGURES = {"nominal": (4, 5), "uncertainty": (6, 7), "noise": (8, 9)}
#: Controllers compared, with their legend names and colours.
CONTROLLERS = {"lyapunov": ("Lyapunov", "C0"), "deepc": ("DeePC", "C1")}
DPI = 120


def _matplotlib():
    """The matplotlib modules used here (Figure, Agg canvas), or a
    MissingExtraError with the install hint."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingExtraError(f"matplotlib is not installed; {INSTALL_HINT}") from None
    return Figure, FigureCanvasAgg


def _figure(width: float, height: float) -> Figure:
    Figure, FigureCanvasAgg = _matplotlib()
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)  # attach the Agg canvas: savefig renders with Agg
    return fig


def save(fig: Figure, path: str | os.PathLike) -> str:
    """Write ``fig`` as a PNG to ``path`` and return the path."""
    fig.savefig(os.fspath(path), format="png", dpi=DPI)
    return os.fspath(path)


# --- data -------------------------------------------------------------------


def body_deflection(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """(x, y): stations x [m] (n,) along the appendage and the deflection
    y(x, t) [m] (K, n) in the body frame, from the inertial beam points
    rotated back by the hub angle."""
    points = np.asarray(traj.beam_points)
    c, s = np.cos(traj.hub_angle)[:, None], np.sin(traj.hub_angle)[:, None]
    y = -s * points[:, :, 0] + c * points[:, :, 1]
    x = np.linspace(0.0, traj.params.L, points.shape[1])
    return x, y


def _label(traj: Trajectory) -> tuple[str, str]:
    """Legend name and colour of a controlled run."""
    controller = traj.settings.get("controller", "none")
    return CONTROLLERS.get(controller, (controller, "C2"))


# --- single figures ---------------------------------------------------------


def _free_axes(ax_angle, ax_deflection, traj: Trajectory) -> None:
    ax_angle.plot(traj.time, traj.hub_angle, label="hub angle θ")
    ax_angle.plot(traj.time, traj.tip_angle, label="tip angle", lw=0.8)
    ax_angle.set_ylabel("angle [rad]")
    ax_angle.legend(loc="upper left")
    ax_deflection.plot(traj.time, traj.tip_deflection, color="C3")
    ax_deflection.set_ylabel("tip deflection y(L) [m]")
    ax_deflection.set_xlabel("time [s]")
    for ax in (ax_angle, ax_deflection):
        ax.grid(alpha=0.3)


def free_response(traj: Trajectory) -> Figure:
    """Fig. 2: angles and tip deflection of an uncontrolled run."""
    fig = _figure(8, 5.5)
    ax_angle, ax_deflection = fig.subplots(2, 1, sharex=True)
    _free_axes(ax_angle, ax_deflection, traj)
    fig.suptitle(
        f"Free response to a {traj.settings.get('impulse', IMPULSE):g} N·m "
        f"impulse, no control ({traj.settings.get('plant', '?')} plant)"
    )
    return fig


def _heat_map(ax, traj: Trajectory, limit: float):
    x, y = body_deflection(traj)
    # Gouraud shading puts each value exactly at its station and time.
    image = ax.pcolormesh(
        traj.time, x, y.T, shading="gouraud", cmap="RdBu_r", vmin=-limit, vmax=limit
    )
    ax.set_xlabel("time [s]")
    return image


def deformation(trajs: Sequence[Trajectory], titles: Sequence[str], suptitle: str) -> Figure:
    """Figs. 3, 5, 7, 9: y(x, t) heat maps side by side, one colour scale."""
    if not trajs:
        raise ParameterError("deformation figure needs at least one trajectory")
    limit = max(float(np.max(np.abs(body_deflection(t)[1]))) for t in trajs) or 1.0
    fig = _figure(max(8.0, 4.5 * len(trajs) + 1.5), 4.5)
    axes = np.atleast_1d(fig.subplots(1, len(trajs), sharey=True))
    for ax, traj, title in zip(axes, trajs, titles, strict=True):
        image = _heat_map(ax, traj, limit)
        ax.set_title(title)
    axes[0].set_ylabel("position along the appendage x [m]")
    fig.colorbar(image, ax=list(axes), label="deflection y(x, t) [m]")
    fig.suptitle(suptitle)
    return fig


def comparison(trajs: Sequence[Trajectory], suptitle: str) -> Figure:
    """Figs. 4, 6, 8: tip angle (and reference), torque, tip deflection of
    the controllers overlaid."""
    if not trajs:
        raise ParameterError("comparison figure needs at least one trajectory")
    fig = _figure(8, 7.5)
    ax_angle, ax_torque, ax_deflection = fig.subplots(3, 1, sharex=True)
    for traj in trajs:
        name, color = _label(traj)
        ax_angle.plot(traj.time, traj.tip_angle, color=color, label=name)
        ax_torque.plot(traj.time, traj.torque, color=color, label=name)
        ax_deflection.plot(traj.time, traj.tip_deflection, color=color, label=name)
    ax_angle.plot(trajs[0].time, trajs[0].reference, "k--", lw=0.8, label="reference")
    ax_angle.set_ylabel("tip angle [rad]")
    ax_torque.set_ylabel("torque τ [N·m]")
    ax_deflection.set_ylabel("tip deflection y(L) [m]")
    ax_deflection.set_xlabel("time [s]")
    ax_angle.legend(loc="lower right")
    for ax in (ax_angle, ax_torque, ax_deflection):
        ax.grid(alpha=0.3)
    fig.suptitle(suptitle)
    return fig


def _shapes_axes(ax, traj: Trajectory, count: int = 8) -> None:
    """Snapshots of y(x) over the first period of the first flexible mode."""

    period = 2 * np.pi / frequencies(traj.params, 1)[0]
    x, y = body_deflection(traj)
    end = int(np.searchsorted(traj.time, traj.time[0] + period))
    for j, k in enumerate(np.linspace(0, max(end - 1, 0), count).astype(int)):
        ax.plot(x, y[k], color=f"C{j % 10}", label=f"t = {traj.time[k]:.1f} s")
    ax.set_title("appendage shapes over one period of mode 1")
    ax.set_xlabel("position along the appendage x [m]")
    ax.set_ylabel("deflection y(x) [m]")
    ax.legend(loc="upper left", fontsize="small", ncols=2)
    ax.grid(alpha=0.3)


def overview(free: Trajectory, nominal: Sequence[Trajectory] = ()) -> Figure:
    """The README picture: free response (angles, tip deflection, y(x, t))
    and, when controlled runs are given, their tip angles (else appendage
    shapes over one period of the first flexible mode)."""
    fig = _figure(12, 7)
    grid = fig.subplots(2, 2)
    _free_axes(grid[0, 0], grid[1, 0], free)
    grid[0, 0].set_title(f"free response, {free.settings.get('impulse', IMPULSE):g} N·m impulse")
    limit = float(np.max(np.abs(body_deflection(free)[1]))) or 1.0
    image = _heat_map(grid[0, 1], free, limit)
    grid[0, 1].set_ylabel("position along the appendage x [m]")
    grid[0, 1].set_title("free vibration y(x, t)")
    fig.colorbar(image, ax=grid[0, 1], label="y [m]")
    ax = grid[1, 1]
    if nominal:
        for traj in nominal:
            name, color = _label(traj)
            ax.plot(traj.time, traj.tip_angle, color=color, label=name)
        ax.plot(nominal[0].time, nominal[0].reference, "k--", lw=0.8, label="reference")
        ax.set_title("tracking 0.1 rad, nominal")
        ax.set_ylabel("tip angle [rad]")
        ax.set_xlabel("time [s]")
        ax.legend(loc="lower right")
        ax.grid(alpha=0.3)
    else:
        _shapes_axes(ax, free)
    fig.suptitle(f"mjsat: flexible spacecraft, {free.settings.get('plant', '?')} plant")
    return fig


# --- all figures ------------------------------------------------------------


def make_figures(
    directory: str | os.PathLike,
    params=None,
    *,
    plant: str = "fe",
    duration: float = 150.0,
    seed: int = 0,
) -> list[str]:
    """Simulate and write the figures into ``directory``; returns the paths.

    Args:
        params: Nominal parameters (default: the paper's).
        plant: Plant to simulate (the paper's is ``fe``).
        duration: Length of every run [s].
        seed: Seed of the runs' randomness (process noise).
    """
    _matplotlib()  # fail before minutes of simulation, not after
    directory = os.fspath(directory)
    if not os.path.isdir(directory):
        raise ParameterError(f"figures folder {directory!r} does not exist")
    paths = []
    base = make_spec(plant=plant, params=params or Params(), duration=duration, seed=seed)
    free = experiment.run(make_spec(base, impulse=IMPULSE)).trajectory
    paths.append(save(free_response(free), os.path.join(directory, "fig2_free_response.png")))
    paths.append(
        save(
            deformation([free], ["no control"], f"Deformation under no control ({plant} plant)"),
            os.path.join(directory, "fig3_free_deformation.png"),
        )
    )
    nominal: list[Trajectory] = []
    for scenario, (n_cmp, n_def) in SCENARIO_FIGURES.items():
        runs = [
            experiment.run(make_spec(base, controller=controller, scenario=scenario)).trajectory
            for controller in CONTROLLERS
        ]
        if scenario == "nominal":
            nominal = runs
        names = [_label(t)[0] for t in runs]
        paths.append(
            save(
                comparison(runs, f"{' vs '.join(names)}, {scenario} ({plant} plant)"),
                os.path.join(directory, f"fig{n_cmp}_{scenario}_comparison.png"),
            )
        )
        paths.append(
            save(
                deformation(runs, names, f"Deformation, {scenario} ({plant} plant)"),
                os.path.join(directory, f"fig{n_def}_{scenario}_deformation.png"),
            )
        )
    paths.append(save(overview(free, nominal), os.path.join(directory, "overview.png")))
    return paths
