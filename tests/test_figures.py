"""mjsat.figures: PNGs with the expected content, and a missing matplotlib.

The controlled runs (Lyapunov, DeePC) are replaced by hand-made
trajectories, so these tests check the figures, not the controllers.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.image import imread  # noqa: E402

from mjsat import cli, experiment, figures  # noqa: E402
from mjsat.errors import MjsatError, ParameterError  # noqa: E402
from mjsat.params import Params  # noqa: E402
from mjsat.spec import make_spec  # noqa: E402
from mjsat.trajectory import Trajectory  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    """(width, height) from the PNG header, after checking the signature."""
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def synthetic(
    controller="lyapunov", scenario="nominal", K=200, n=11, tau=3.0, amplitude=0.004
) -> Trajectory:
    """A made-up tracking run: θ(t) = r (1 − e^(−t/τ)), y(x, t) = a(t) x²/L²
    with a(t) = A e^(−t/τ) sin t, beam points rotated into the inertial frame."""
    params = Params()
    t = params.control_dt * np.arange(K)
    theta = 0.1 * (1 - np.exp(-t / tau))
    a = amplitude * np.exp(-t / tau) * np.sin(t)
    x = np.linspace(0, params.L, n)
    y = a[:, None] * (x / params.L) ** 2
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    points = np.stack([c * x - s * y, s * x + c * y, np.zeros_like(y)], axis=-1)
    return Trajectory(
        time=t,
        hub_angle=theta,
        hub_rate=np.gradient(theta, t),
        tip_deflection=a,
        tip_angle=theta + np.arctan2(a, params.L),
        root_curvature=2 * a / params.L**2,
        root_curvature_rate=np.zeros(K),
        torque=50 * np.exp(-t / tau),
        reference=np.full(K, 0.1),
        beam_points=points,
        params=params,
        settings={"plant": "fe", "controller": controller, "scenario": scenario, "impulse": 0.0},
    )


def test_body_deflection_undoes_the_hub_rotation():
    traj = synthetic()
    x, y = figures.body_deflection(traj)
    np.testing.assert_allclose(x, np.linspace(0, 5, 11))
    expected = traj.tip_deflection[:, None] * (x / 5.0) ** 2
    np.testing.assert_allclose(y, expected, atol=1e-15)


def test_body_deflection_of_the_fe_plant_matches_its_tip_deflection():
    traj = experiment.run(make_spec(plant="fe", duration=10.0, impulse=5.0)).trajectory
    x, y = figures.body_deflection(traj)
    assert np.max(np.abs(traj.tip_deflection)) > 1e-3  # it does vibrate
    np.testing.assert_allclose(y[:, -1], traj.tip_deflection, atol=1e-9)
    np.testing.assert_allclose(y[:, 0], 0.0, atol=1e-12)  # clamped root


def test_free_response_figure_plots_the_trajectory(tmp_path):
    traj = synthetic(controller="none")
    fig = figures.free_response(traj)
    assert len(fig.axes) == 2
    hub, tip = fig.axes[0].lines
    np.testing.assert_array_equal(hub.get_ydata(), traj.hub_angle)
    np.testing.assert_array_equal(tip.get_ydata(), traj.tip_angle)
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), traj.tip_deflection)
    path = figures.save(fig, tmp_path / "free.png")
    assert png_size(path) == (8 * figures.DPI, int(5.5 * figures.DPI))
    assert imread(path).std() > 0.05  # not a blank image


def test_comparison_figure_overlays_both_controllers(tmp_path):
    runs = [synthetic("lyapunov", tau=3.0), synthetic("deepc", tau=1.5)]
    fig = figures.comparison(runs, "nominal")
    angle, torque, deflection = fig.axes
    assert [line.get_label() for line in angle.lines] == ["Lyapunov", "DeePC", "reference"]
    for ax, field in ((angle, "tip_angle"), (torque, "torque"), (deflection, "tip_deflection")):
        for line, traj in zip(ax.lines, runs, strict=False):
            np.testing.assert_array_equal(line.get_ydata(), getattr(traj, field))
    assert angle.lines[0].get_color() != angle.lines[1].get_color()
    path = figures.save(fig, tmp_path / "cmp.png")
    assert png_size(path) == (8 * figures.DPI, int(7.5 * figures.DPI))


def test_deformation_figure_shares_one_colour_scale(tmp_path):
    runs = [synthetic("lyapunov", amplitude=0.004), synthetic("deepc", amplitude=0.001)]
    fig = figures.deformation(runs, ["Lyapunov", "DeePC"], "nominal")
    assert len(fig.axes) == 3  # two maps + colour bar
    meshes = [ax.collections[0] for ax in fig.axes[:2]]
    for mesh, traj in zip(meshes, runs, strict=True):
        np.testing.assert_allclose(
            mesh.get_array().reshape(11, -1), figures.body_deflection(traj)[1].T
        )
    limit = np.max(np.abs(runs[0].tip_deflection))  # the larger one, at the tip
    for mesh in meshes:
        assert mesh.get_clim() == pytest.approx((-limit, limit), rel=1e-12)
    with pytest.raises(ParameterError, match="at least one"):
        figures.deformation([], [], "x")


def test_overview_has_four_panels_with_or_without_controllers():
    free = synthetic(controller="none")
    without = figures.overview(free)
    with_runs = figures.overview(free, [synthetic("lyapunov"), synthetic("deepc")])
    for fig in (without, with_runs):
        assert len(fig.axes) == 5  # 4 panels + colour bar
    labels = [line.get_label() for line in with_runs.axes[3].lines]
    assert labels == ["Lyapunov", "DeePC", "reference"]


@pytest.fixture
def stub_controllers(monkeypatch):
    """experiment.run with hand-made Lyapunov and DeePC runs (short FE
    free response otherwise), recording the calls."""
    calls = []
    real_run = experiment.run

    def run(spec):
        calls.append(spec.to_dict())
        if spec.controller == "none":
            return real_run(make_spec(spec, duration=5.0))
        return SimpleNamespace(trajectory=synthetic(spec.controller, spec.scenario))

    monkeypatch.setattr(experiment, "run", run)
    return calls


def test_make_figures_writes_the_paper_figures(tmp_path, stub_controllers):
    paths = figures.make_figures(tmp_path, duration=10.0)
    names = [os.path.basename(p) for p in paths]
    assert names == [
        "fig2_free_response.png",
        "fig3_free_deformation.png",
        "fig4_nominal_comparison.png",
        "fig5_nominal_deformation.png",
        "fig6_uncertainty_comparison.png",
        "fig7_uncertainty_deformation.png",
        "fig8_noise_comparison.png",
        "fig9_noise_deformation.png",
        "overview.png",
    ]
    for path in paths:
        width, height = png_size(path)
        assert width >= 600 and height >= 500
    assert png_size(tmp_path / "overview.png") == (12 * figures.DPI, 7 * figures.DPI)
    free = stub_controllers[0]
    assert free["controller"] == "none" and free["impulse"] == figures.IMPULSE == 5.0
    assert {(c["controller"], c["scenario"]) for c in stub_controllers[1:]} == {
        (c, s) for c in ("lyapunov", "deepc") for s in ("nominal", "uncertainty", "noise")
    }


def test_make_figures_bad_input(tmp_path):
    with pytest.raises(ParameterError, match="unknown plant 'nope'"):
        figures.make_figures(tmp_path, plant="nope", duration=1.0)
    with pytest.raises(ParameterError, match="does not exist"):
        figures.make_figures(tmp_path / "missing", duration=1.0)


@pytest.fixture
def no_matplotlib(monkeypatch):
    """Make every ``import matplotlib…`` fail, as without the extra."""
    for name in list(sys.modules):
        if name == "matplotlib" or name.startswith("matplotlib."):
            monkeypatch.setitem(sys.modules, name, None)
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)


def test_missing_matplotlib_gives_the_install_hint(tmp_path, no_matplotlib):
    with pytest.raises(MjsatError) as info:
        figures.make_figures(tmp_path)
    message = str(info.value)
    assert "\n" not in message and message.endswith(figures.INSTALL_HINT)
    assert "pip install 'mjsat[plot]'" in message
    assert os.listdir(tmp_path) == []


def test_cli_without_matplotlib_prints_one_line(tmp_path, no_matplotlib, capsys):
    assert cli.main(["figures", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and "pip install 'mjsat[plot]'" in err


def test_cli_without_matplotlib_in_a_fresh_interpreter(tmp_path):
    """No module-level matplotlib import anywhere on the way."""
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from mjsat import cli; sys.exit(cli.main(['figures', sys.argv[1]]))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        f"mjsat figures: error: matplotlib is not installed; {figures.INSTALL_HINT}"
    ]
