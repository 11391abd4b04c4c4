"""A top view of the spacecraft drawn in NumPy, without OpenGL.

The FE plant has no MuJoCo model to render, so its Gymnasium environments
draw their frames here, framed as the MJCF's ``top`` camera frames the MuJoCo
plant (a pinhole at (L/2, 0, 1.1 L) looking down the hub axis with MuJoCo's
default vertical field of view of 45°; for points in a plane z = const that
projection is an affine map) and with the same scenery (:mod:`mjsat.mjcf`):
the floor's squares, the reference direction and its tip marker, the hub's
axis, then the appendage's points (``beam_points``) as a polyline and the
hub as a disc.  Colours are those of the MuJoCo frame, unlit.
"""

from __future__ import annotations

import math

import numpy as np

from mjsat.errors import check_integer

#: Vertical field of view of the ``top`` camera [deg] (MuJoCo's default).
FOVY = 45.0
#: Height of the ``top`` camera above the hub, in units of L [-].
CAMERA_HEIGHT = 1.1
#: Hub disc radius [m] and appendage half-width [m] (the MJCF's hub and links).
HUB_RADIUS = 0.25
BEAM_RADIUS = 0.03
#: Half-widths [m] and height [m] of the MJCF's reference line and tip
#: marker, and the half-width of its hub axis.
REFERENCE_RADIUS, REFERENCE_TIP_RADIUS, REFERENCE_Z = 0.015, 0.07, -0.06
AXIS_RADIUS = 0.01
#: Smallest drawn half-width of a line [px], so that it stays visible.
MIN_BEAM_PIXELS = 1.0
HUB_RGB = (130, 215, 245)
BEAM_RGB = (245, 215, 140)
REFERENCE_RGB = (130, 240, 150)
AXIS_RGB = (225, 235, 245)
#: The floor's dark and light squares (as MuJoCo lights them at the centre).
FLOOR_RGB = ((40, 82, 123), (86, 128, 172))


def check_size(width: int, height: int) -> tuple[int, int]:
    """``(width, height)`` as ints >= 1, or a ParameterError naming them."""
    for name, value in (("width", width), ("height", height)):
        check_integer(name, value, 1, "pixels")
    return int(width), int(height)


def top_view(
    points: np.ndarray,
    length: float,
    width: int = 320,
    height: int = 240,
    reference: float | None = None,
    hub_angle: float | None = None,
) -> np.ndarray:
    """An RGB frame of the appendage seen from the ``top`` camera.

    Args:
        points: (n, 3) inertial positions [m] along the appendage, root
            first (``beam_points``); z is ignored.
        length: Appendage length L [m] (it fixes the camera).
        width, height: Frame size [px].
        reference: The reference tip angle [rad] to draw, or None.
        hub_angle: The hub angle [rad], to draw the hub's axis, or None.

    Returns:
        (height, width, 3) uint8 array.
    """
    # The MJCF's scenery sizes; mjsat.mjcf imports MuJoCo, which an FE
    # environment needs only once it draws a frame.
    from mjsat.mjcf import REFERENCE_LENGTH

    width, height = check_size(width, height)
    py, px = np.mgrid[0:height, 0:width] + 0.5  # pixel centres [px]
    frame = _floor(px, py, length, width, height)

    def draw(xy: np.ndarray, z: float, radius: float, rgb: tuple[int, int, int]) -> float:
        scale, u, v = _project(xy, z, length, width, height)
        half = max(MIN_BEAM_PIXELS, scale * radius)
        frame[_segment_distance(px, py, u, v) <= half] = rgb
        return scale

    if reference is not None:
        ray = np.array([[0.0, 0.0], [math.cos(reference), math.sin(reference)]])
        draw(REFERENCE_LENGTH * length * ray, REFERENCE_Z, REFERENCE_RADIUS, REFERENCE_RGB)
        draw(length * ray[1:], REFERENCE_Z, REFERENCE_TIP_RADIUS, REFERENCE_RGB)
    if hub_angle is not None:
        axis = np.array([[0.0, 0.0], [math.cos(hub_angle), math.sin(hub_angle)]])
        draw(length * axis, 0.0, AXIS_RADIUS, AXIS_RGB)
    draw(points[:, :2], 0.0, BEAM_RADIUS, BEAM_RGB)
    draw(points[:1, :2], 0.0, HUB_RADIUS, HUB_RGB)
    return frame


def _project(
    xy: np.ndarray, z: float, length: float, width: int, height: int
) -> tuple[float, np.ndarray, np.ndarray]:
    """(scale [px/m], u, v [px]) of the points ``xy`` [m] of the plane at
    height ``z`` [m] in the ``top`` camera's frame."""
    depth = CAMERA_HEIGHT * length - z
    scale = (height / 2.0) / (depth * math.tan(math.radians(FOVY) / 2.0))
    u = width / 2.0 + scale * (xy[:, 0] - length / 2.0)  # rightwards
    v = height / 2.0 - scale * xy[:, 1]  # downwards
    return scale, u, v


def _floor(px: np.ndarray, py: np.ndarray, length: float, width: int, height: int) -> np.ndarray:
    """The floor's squares (edges at multiples of FLOOR_SQUARE) behind every
    pixel, as a (height, width, 3) uint8 frame."""
    from mjsat.mjcf import FLOOR_DEPTH, FLOOR_SQUARE  # as in top_view

    scale, _, _ = _project(np.zeros((0, 2)), -FLOOR_DEPTH, length, width, height)
    x = length / 2.0 + (px - width / 2.0) / scale
    y = (height / 2.0 - py) / scale
    odd = (np.floor(x / FLOOR_SQUARE) + np.floor(y / FLOOR_SQUARE)) % 2 == 1
    return np.where(
        odd[..., None],
        np.array(FLOOR_RGB[0], dtype=np.uint8),
        np.array(FLOOR_RGB[1], dtype=np.uint8),
    )


def _segment_distance(px: np.ndarray, py: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Distance [px] from every pixel centre to the polyline (u, v) (to the
    point, for one point)."""
    best = np.hypot(px - u[0], py - v[0])
    for k in range(len(u) - 1):
        du, dv = u[k + 1] - u[k], v[k + 1] - v[k]
        span = du * du + dv * dv
        t = 0.0 if span == 0.0 else np.clip(((px - u[k]) * du + (py - v[k]) * dv) / span, 0.0, 1.0)
        np.minimum(best, np.hypot(px - (u[k] + t * du), py - (v[k] + t * dv)), out=best)
    return best
