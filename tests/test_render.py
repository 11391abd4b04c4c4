"""Rendered frames of the flexsat suite: the scenery shows the scale, the
reference and the deflection, and leaves the dynamics alone.

The pixel checks project known world points through the camera matrix
(dm_control's ``Camera.matrix``) and read the colour there, so they test
what the frame shows, not how the model is written.  Skipped when no
OpenGL backend (EGL or OSMesa) can render.
"""

from __future__ import annotations

import os
import subprocess
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # no display: never GLFW

import mujoco
import numpy as np
import pytest
from dm_control.mujoco import engine

from mjsat import mjcf
from mjsat.params import Params
from mjsat.suite import flexsat

HEIGHT, WIDTH = 480, 640  # dm_control's 4:3


def slew(reference: float):
    """A reset slew environment with the given reference [rad]."""
    env = flexsat.make_environment(flexsat.Slew(reference=reference), None, 1.0, None)
    env.reset()
    return env


#: Renders one tiny frame: exits 0 if this machine's OpenGL backend works.
_PROBE = "from dm_control import mujoco; mujoco.Physics.from_xml_string('<mujoco/>').render(8, 8)"


@pytest.fixture(scope="module")
def renders():
    """Skip the module unless a frame can be rendered.  Probed in a child
    process: a GL backend that fails to start (say MUJOCO_GL=osmesa without
    the library) leaves dm_control's render thread unable to exit."""
    try:
        probe = subprocess.run(
            [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120
        )
    except subprocess.TimeoutExpired:
        pytest.skip("no OpenGL rendering here (the probe did not finish in 120 s)")
    if probe.returncode != 0:
        # the error, not the noise of dm_control's render thread shutting down
        lines = [
            line
            for line in probe.stderr.splitlines()
            if "Error" in line and "cannot schedule" not in line
        ] or ["no message"]
        pytest.skip(
            f"no OpenGL rendering here (MUJOCO_GL={os.environ['MUJOCO_GL']}: {lines[-1][:200]})"
        )
    frame = slew(0.1).physics.render(HEIGHT, WIDTH, camera_id=0)
    assert frame.shape == (HEIGHT, WIDTH, 3)
    return True


def pixel(physics, frame, point) -> np.ndarray:
    """The RGB colour (ints) of ``frame`` where the world ``point`` [m] projects
    through camera 0."""
    matrix = engine.Camera(physics, HEIGHT, WIDTH, camera_id=0).matrix
    x, y, w = matrix @ np.append(point, 1.0)
    col, row = int(round(x / w)), int(round(y / w))
    assert 0 <= row < HEIGHT and 0 <= col < WIDTH, f"{point} is off the frame"
    return frame[row, col].astype(int)


def test_floor_fills_the_frame_in_1_m_squares(renders):
    env = slew(0.1)
    frame = env.physics.render(HEIGHT, WIDTH, camera_id=0)
    black = np.all(frame < 15, axis=-1)
    assert black.mean() < 0.01  # no black background any more
    z = -mjcf.FLOOR_DEPTH
    # Off the beam and the reference (y = 1.5 m): the centres of squares
    # k = 0..4 alternate dark/light, and both quarters of one square match.
    centres = [pixel(env.physics, frame, (k + 0.5, 1.5, z)).sum() for k in range(5)]
    steps = np.diff(centres)
    assert np.all(np.abs(steps) > 20) and np.all(steps[:-1] * steps[1:] < 0), centres
    for k in range(5):
        a = pixel(env.physics, frame, (k + 0.25, 1.5, z)).sum()
        b = pixel(env.physics, frame, (k + 0.75, 1.5, z)).sum()
        assert abs(a - b) < 0.5 * abs(steps).min(), (k, a, b)


def test_reference_is_drawn_at_the_tasks_angle(renders):
    """The reference marker (green) sits at distance L along the reference
    direction: there for +0.1 rad, floor (blue) there for −0.1 rad."""
    up, down = slew(0.1), slew(-0.1)
    frame_up = up.physics.render(HEIGHT, WIDTH, camera_id=0)
    frame_down = down.physics.render(HEIGHT, WIDTH, camera_id=0)
    assert not np.array_equal(frame_up, frame_down)
    L = Params().L
    target = (L * np.cos(0.1), L * np.sin(0.1), -0.06)
    r, g, b = pixel(up.physics, frame_up, target)
    assert g > r + 30 and g > b, (r, g, b)
    r, g, b = pixel(down.physics, frame_down, target)
    assert b > g > r, (r, g, b)
    # and the mirrored point for −0.1
    r, g, b = pixel(down.physics, frame_down, (target[0], -target[1], target[2]))
    assert g > r + 30 and g > b, (r, g, b)


def test_tip_deflection_shows_at_the_default_camera(renders):
    """A 0.25 m tip deflection: the beam (orange) is at the deflected tip,
    not at the undeflected one."""
    env = slew(0.0)
    with env.physics.reset_context():
        env.physics.reset_state(tip_deflection=0.25)
    frame = env.physics.render(HEIGHT, WIDTH, camera_id=0)
    L = Params().L
    tip = env.physics.named.data.site_xpos["tip"]
    assert tip[1] == pytest.approx(0.25, abs=1e-3)
    r, g, b = pixel(env.physics, frame, tip - (0.05, 0.0, 0.0))
    assert r > g > b and r > 150, (r, g, b)
    r, g, b = pixel(env.physics, frame, (L - 0.05, 0.0, 0.0))
    assert not (r > g > b and r > 150), (r, g, b)


@pytest.mark.parametrize("kind", ("links", "flexcomp"))
def test_scenery_leaves_the_dynamics_bit_for_bit(kind):
    """The model with and without the scenery: same degrees of freedom and
    masses, and 200 steps under a varying torque give identical states; the
    scenery's geoms neither collide nor weigh anything."""
    params = Params(mujoco_model=kind)
    models = [mjcf.build_spec(params, scenery=s).compile() for s in (False, True)]
    plain, scenic = models
    assert (plain.nq, plain.nv, plain.nu) == (scenic.nq, scenic.nv, scenic.nu)
    assert scenic.nmocap == 1 and plain.nmocap == 0
    assert np.sum(scenic.body_mass) == np.sum(plain.body_mass)
    added = {scenic.geom(i).name for i in range(scenic.ngeom)} - {
        plain.geom(i).name for i in range(plain.ngeom)
    }
    assert added == {"floor", "hub_axis", "reference", "reference_tip"}
    for name in added:
        geom = scenic.geom(name)
        assert geom.contype[0] == 0 and geom.conaffinity[0] == 0
    states = []
    for model in models:
        data = mujoco.MjData(model)
        for k in range(200):
            data.ctrl[0] = np.sin(0.1 * k)
            mujoco.mj_step(model, data)
        states.append((data.qpos.copy(), data.qvel.copy()))
    np.testing.assert_array_equal(states[0][0], states[1][0])
    np.testing.assert_array_equal(states[0][1], states[1][1])


def test_each_episode_turns_the_marker_to_its_reference():
    """The marker follows the task's reference each episode (track draws a
    new one), survives ``copy``, and the FE physics accepts the call."""
    from mjsat import suite

    env = suite.load("flexsat", "track", task_kwargs={"random": 3, "time_limit": 1.0})
    angles = []
    for _ in range(3):
        env.reset()
        x, _, _, z = env.physics.named.data.mocap_quat[mjcf.REFERENCE_BODY]
        assert 2 * np.arctan2(z, x) == pytest.approx(env.task.reference, abs=1e-12)
        angles.append(env.task.reference)
        twin = env.physics.copy()
        np.testing.assert_array_equal(twin.data.mocap_quat, env.physics.data.mocap_quat)
    assert len(set(angles)) == 3
    fe = suite.load(
        "flexsat",
        "track",
        task_kwargs={"random": 3, "time_limit": 1.0},
        environment_kwargs={"plant": "fe"},
    )
    fe.reset()
    assert fe.task.reference == angles[0]
