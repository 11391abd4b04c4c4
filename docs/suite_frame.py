"""Frames of the dm_control ``slew`` task under DeePC, side by side, as a PNG.

    MUJOCO_GL=egl python docs/suite_frame.py docs/img/suite_frame.png

Camera ``top`` (camera 0) at t = 0, 4 and 10 s; needs an OpenGL backend
(EGL or OSMesa; ``mjsat.suite`` picks one when MUJOCO_GL is unset) and the
``plot`` extra (matplotlib).
"""

from __future__ import annotations

import sys

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mjsat import suite
from mjsat.suite import policies

MOMENTS = (0.0, 4.0, 10.0)    # [s]
HEIGHT, WIDTH = 480, 640


def frames() -> list[tuple[float, float, object]]:
    """(time [s], tip deflection [m], RGB frame) at each of MOMENTS."""
    env = suite.load("flexsat", "slew")
    policy = policies.ControllerPolicy.for_environment(
        policies.make_controller("deepc", env), env)
    step, shots = env.reset(), []
    for moment in MOMENTS:
        while env.physics.time() < moment - 1e-9:
            step = env.step(policy(step))
        shots.append((env.physics.time(), env.physics.tip_deflection(),
                      env.physics.render(HEIGHT, WIDTH, camera_id=0)))
    return shots


def main(path: str) -> None:
    shots = frames()
    fig = Figure(figsize=(4.0 * len(shots), 3.3), dpi=160)
    FigureCanvasAgg(fig)
    for i, (time, deflection, image) in enumerate(shots):
        ax = fig.add_subplot(1, len(shots), i + 1)
        ax.imshow(image)
        ax.set_axis_off()
        ax.set_title(f"t = {time:.0f} s, tip deflection {deflection:+.3f} m", fontsize=9)
    fig.subplots_adjust(left=0.005, right=0.995, bottom=0.01, top=0.92, wspace=0.02)
    fig.savefig(path)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "suite_frame.png")
