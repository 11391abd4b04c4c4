"""A top view of the spacecraft drawn in NumPy, without OpenGL.

The FE plant has no MuJoCo model to render, so its Gymnasium environments
draw their frames here: the appendage's points (``beam_points``) as a
polyline and the hub as a disc, on black, framed as the MJCF's ``top``
camera frames the MuJoCo plant (a pinhole at (L/2, 0, 2.2 L) looking down
the hub axis with MuJoCo's default vertical field of view of 45°; for points
in the plane z = 0 that projection is the affine map used here).  Colours
are the MJCF's, unlit.
"""

from __future__ import annotations

import math

import numpy as np

from mjsat.errors import ParameterError

#: Vertical field of view of the ``top`` camera [deg] (MuJoCo's default).
FOVY = 45.0
#: Height of the ``top`` camera above the hub, in units of L [-].
CAMERA_HEIGHT = 2.2
#: Hub disc radius [m] and appendage half-width [m] (the MJCF's hub and links).
HUB_RADIUS = 0.25
BEAM_RADIUS = 0.03
#: Smallest drawn half-width of the appendage [px], so that it stays visible.
MIN_BEAM_PIXELS = 1.0
HUB_RGB = (153, 153, 178)
BEAM_RGB = (204, 128, 51)


def check_size(width: int, height: int) -> tuple[int, int]:
    """``(width, height)`` as ints >= 1, or a ParameterError naming them."""
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ParameterError(f"{name}={value!r} must be an integer >= 1 (pixels)")
    return int(width), int(height)


def top_view(points: np.ndarray, length: float, width: int = 320,
             height: int = 240) -> np.ndarray:
    """An RGB frame of the appendage seen from the ``top`` camera.

    Args:
        points: (n, 3) inertial positions [m] along the appendage, root
            first (``beam_points``); z is ignored.
        length: Appendage length L [m] (it fixes the camera).
        width, height: Frame size [px].

    Returns:
        (height, width, 3) uint8 array.
    """
    width, height = check_size(width, height)
    scale = (height / 2.0) / (CAMERA_HEIGHT * length * math.tan(math.radians(FOVY) / 2.0))
    u = width / 2.0 + scale * (points[:, 0] - length / 2.0)   # [px], rightwards
    v = height / 2.0 - scale * points[:, 1]                   # [px], downwards
    # Pixel centres, as (height, width) grids.
    py, px = np.mgrid[0:height, 0:width] + 0.5
    frame = np.zeros((height, width, 3), dtype=np.uint8)
    half = max(MIN_BEAM_PIXELS, scale * BEAM_RADIUS)
    frame[_segment_distance(px, py, u, v) <= half] = BEAM_RGB
    hub = (px - u[0]) ** 2 + (py - v[0]) ** 2 <= (scale * HUB_RADIUS) ** 2
    frame[hub] = HUB_RGB
    return frame


def _segment_distance(px: np.ndarray, py: np.ndarray, u: np.ndarray,
                      v: np.ndarray) -> np.ndarray:
    """Distance [px] from every pixel centre to the polyline (u, v)."""
    best = np.full(px.shape, np.inf)
    for k in range(len(u) - 1):
        du, dv = u[k + 1] - u[k], v[k + 1] - v[k]
        span = du * du + dv * dv
        t = 0.0 if span == 0.0 else np.clip(((px - u[k]) * du + (py - v[k]) * dv) / span,
                                             0.0, 1.0)
        np.minimum(best, np.hypot(px - (u[k] + t * du), py - (v[k] + t * dv)), out=best)
    return best
